"""One light's box in the Lights dock: its kind, group, position, shape and intensity.

The box shows one :class:`app.core.settings.LightSpec` (:meth:`QtLightEditor.show`, inside
signal blockers) and reports a user's edit as the whole new spec, once per action
(``edited``): spin boxes on Enter, focus-out or a step (no keyboard tracking), sliders
on release, the group on a pick or Enter. Only the edited field changes; the others keep
the model's full precision, whatever the boxes round them to. The dock
(:class:`app.qt.qt_lights.QtLights`) sets the model. Environments have no box of this
kind: the Environment box (:mod:`app.qt.qt_environment`) edits them.
"""

from __future__ import annotations

from dataclasses import replace

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QAbstractSpinBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QSlider,
    QToolButton,
)

from app.core import light_edits as E
from app.qt.signals import signals_blocked

KIND_TITLES = {"directional": "directional light", "point": "point light", "rect": "rect area light",
               "sphere": "sphere area light"}
#: the intensity's meaning and unit, per kind (LightSpec.intensity)
INTENSITY_LABELS = {"directional": "Irradiance (W/m², relative)", "point": "Intensity at 1 m",
                    "rect": "Radiance", "sphere": "Radiance"}
INTENSITY_TIPS = {
    "directional": "Irradiance at normal incidence; 1 renders a white at Y = 100 × exposure",
    "point": "Intensity: the irradiance it gives at 1 m (falls off as 1/r², r in metres)",
    "rect": "Radiance of the panel (relative units: a patch of A m² is intensity L·A)",
    "sphere": "Radiance of the sphere's surface (relative units: a patch of A m² is intensity L·A)"}
POSITIONED = ("point", "rect", "sphere")
MAX_MM, MAX_INTENSITY = 1e5, 1e6
#: smallest widths of a spin box alone in its row and of one of two or three in a row (px)
SPIN_PX, COMPACT_PX = 64, 54
#: characters of a group name the group combo shows at least
GROUP_CHARS = 4


def spin(low: float, high: float, decimals: int, suffix: str = "", tip: str = "", *,
         compact: bool = False) -> QDoubleSpinBox:
    """A spin box that reports a value once per edit (Enter, focus-out, a step), not per keystroke.

    Its width does not follow its range (Qt sizes a spin box for its longest value), so the
    dock stays narrow; ``compact`` ones (two or three to a row) step by wheel or arrow keys.
    """
    box = QDoubleSpinBox(minimum=low, maximum=high, decimals=decimals, suffix=suffix)
    box.setKeyboardTracking(False)
    box.setStepType(QAbstractSpinBox.AdaptiveDecimalStepType)
    box.setToolTip(tip)
    if compact:
        box.setButtonSymbols(QAbstractSpinBox.NoButtons)
    box.setMinimumWidth(COMPACT_PX if compact else SPIN_PX)
    return box


def _row(*widgets) -> QHBoxLayout:
    row = QHBoxLayout()
    row.setSpacing(2)
    for w in widgets:
        row.addWidget(w, 1)
    return row


class QtLightEditor(QGroupBox):
    """The controls of light ``index`` of kind ``kind``; see the module docstring."""

    edited = Signal(object)  # the new LightSpec
    remove_clicked = Signal()

    def __init__(self, index: int, kind: str, parent=None):
        super().__init__(f"Light {index + 1}: {KIND_TITLES.get(kind, kind)}", parent)
        self.kind, self.spec = kind, None
        self.form = QFormLayout(self)
        self.form.setRowWrapPolicy(QFormLayout.WrapLongRows)
        self.group = QComboBox(editable=True, toolTip="Light group: the group's illuminant is the "
                               "light's spectrum; type a new name for a group of its own")
        self.group.setInsertPolicy(QComboBox.NoInsert)
        self.group.setSizeAdjustPolicy(QComboBox.AdjustToMinimumContentsLengthWithIcon)
        self.group.setMinimumContentsLength(GROUP_CHARS)
        self.remove_button = QToolButton(text="✕", toolTip="Remove this light")
        self.azimuth, self.elevation = QSlider(Qt.Horizontal), QSlider(Qt.Horizontal)
        self.azimuth.setToolTip("Azimuth (°): the compass direction the light comes from")
        self.elevation.setToolTip("Elevation (°): the light's height above the horizon; 90 is "
                                  "straight down")
        self.position = tuple(spin(-MAX_MM, MAX_MM, 1, tip=f"{c} of the light (mm)", compact=True)
                              for c in "xyz")
        self.width = spin(0.1, MAX_MM, 1, tip="Width: length of the edge u (mm)", compact=True)
        self.height = spin(0.1, MAX_MM, 1, tip="Height: length of the edge v (mm)", compact=True)
        self.facing = (spin(-180.0, 180.0, 1, tip="Facing azimuth (°): where its light comes from, "
                            "as for a directional light", compact=True),
                       spin(-90.0, 90.0, 1, tip="Facing elevation (°): 90 shines straight down",
                            compact=True))
        self.facing[0].setWrapping(True)
        self.radius = spin(0.01, MAX_MM, 2, " mm", "Radius of the sphere")
        self.intensity = spin(0.0, MAX_INTENSITY, 4, tip=INTENSITY_TIPS.get(kind, ""))
        self._layout()
        self._connect()

    def _layout(self) -> None:
        f, kind = self.form, self.kind
        head = QHBoxLayout()
        head.addWidget(self.group, 1)
        head.addWidget(self.remove_button)
        f.addRow("Group", head)
        if kind == "directional":
            self.azimuth.setRange(-180, 180)
            self.elevation.setRange(-89, 89)
            f.addRow("Azimuth", self.azimuth)
            f.addRow("Elevation", self.elevation)
        # rows of several boxes and long labels: the label above, the boxes the box's width
        if kind in POSITIONED:
            self._above("Centre (mm)" if kind != "point" else "Position (mm)", _row(*self.position))
        if kind == "rect":
            self._above("Width, height (mm)", _row(self.width, self.height))
            self._above("Facing: azimuth, elevation (°)", _row(*self.facing))
        if kind == "sphere":
            f.addRow("Radius", self.radius)
        self._above(INTENSITY_LABELS.get(kind, "Intensity"), _row(self.intensity))
        for w in (*self.widgets(), self.remove_button):
            if w.parent() is None:
                w.setParent(self)  # unused ones too: they go with the box
                w.hide()

    def _above(self, label: str, row) -> None:
        self.form.addRow(QLabel(label, self))
        self.form.addRow(row)

    def widgets(self) -> tuple:
        return (self.group, self.azimuth, self.elevation, *self.position, self.width, self.height,
                *self.facing, self.radius, self.intensity)

    def _connect(self) -> None:
        self.remove_button.clicked.connect(self.remove_clicked)
        self.group.activated.connect(lambda _i: self._set_group())
        self.group.lineEdit().editingFinished.connect(self._set_group)
        for slider in (self.azimuth, self.elevation):
            slider.sliderReleased.connect(self._set_direction)
            slider.valueChanged.connect(lambda _v, s=slider: s.isSliderDown() or self._set_direction())
        for k, box in enumerate(self.position):
            box.valueChanged.connect(lambda value, k=k: self._set_position(k, value))
        self.width.valueChanged.connect(lambda value: self._emit(E.with_rect_size(self.spec, width=value)))
        self.height.valueChanged.connect(lambda value: self._emit(E.with_rect_size(self.spec, height=value)))
        for box in self.facing:
            box.valueChanged.connect(lambda _v: self._emit(
                E.with_rect_facing(self.spec, self.facing[0].value(), self.facing[1].value())))
        self.radius.valueChanged.connect(lambda value: self._set("radius", value))
        self.intensity.valueChanged.connect(lambda value: self._set("intensity", value))

    # ------------------------------------------------------------------ widget -> dock
    def _emit(self, spec) -> None:
        if spec != self.spec:
            self.edited.emit(spec)

    def _set(self, name: str, value: float) -> None:
        self._emit(replace(self.spec, **{name: float(value)}))

    def _set_group(self) -> None:
        self._emit(replace(self.spec, group=self.group.currentText().strip()))

    def _set_direction(self) -> None:
        self._emit(replace(self.spec, vector=E.light_vector(self.azimuth.value(), self.elevation.value())))

    def _set_position(self, k: int, value: float) -> None:
        vector = list(self.spec.vector)
        vector[k] = float(value)
        self._emit(replace(self.spec, vector=tuple(vector)))

    # ------------------------------------------------------------------ model -> widgets
    def show_spec(self, spec, groups, removable: bool) -> None:
        """Show ``spec`` (its kind is this box's), the groups to choose from, whether it may go."""
        self.spec = spec
        with signals_blocked(*self.widgets()):
            if [self.group.itemText(i) for i in range(self.group.count())] != list(groups):
                self.group.clear()
                self.group.addItems(list(groups))
            self.group.setCurrentText(spec.group)
            if spec.kind == "directional":
                az, el = E.light_angles(spec.vector)
                self.azimuth.setValue(int(round(az)))
                self.elevation.setValue(int(round(el)))
            if spec.kind in POSITIONED:
                for box, value in zip(self.position, spec.vector, strict=True):
                    box.setValue(value)
            if spec.kind == "rect":
                width, height, az, el = E.rect_shape(spec.u, spec.v)
                for box, value in zip((self.width, self.height, *self.facing), (width, height, az, el),
                                      strict=True):
                    box.setValue(value)
            if spec.kind == "sphere":
                self.radius.setValue(spec.radius)
            self.intensity.setValue(spec.intensity)
        self.remove_button.setEnabled(removable)
        self.remove_button.setToolTip("Remove this light" if removable else
                                      "The only light cannot be removed: add another first")
