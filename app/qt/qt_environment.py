"""Environment controls: a lat-long map as light, its rotation about +z and its intensity.

Binds to :class:`app.core.state.LightModel`. The map combo offers None, the maps bundled in
``resources/environments`` and "Other file…" (a file chooser); a map is handed to
``on_file`` (:meth:`app.qt.qt_session.Session.choose_environment` reads it in the worker and,
if it is a readable lat-long map, adds or replaces the environment light, keeping the other
lights; a bad file goes to the notifier and the lights stay). None removes the environment,
unless it is the only light (the rule of the lights' Remove buttons: None is then disabled).
The Lights dock's light boxes below (:mod:`app.qt.qt_lights`) show every light but the
environment: this box owns it.

The rotation (−180..180° about +z, applied on the slider's release) moves the light: a ray
cast. The intensity sets the factor of the environment's light groups (``group_scale``): a
relight, no ray casting (:mod:`app.core.environments` says why that is exact). The groups
are the file's components (``groups_of(spec)``: an RGB map's ``env:R|G|B``, a spectral EXR's
``env:S0`` .. once the session has read it; :meth:`refresh` shows them when it has).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QSlider,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from app.core.environments import (
    bundled_environments,
    environment_intensity,
    environment_of,
    scaled_groups,
    with_environment,
)
from app.core.light_edits import can_remove
from app.qt.signals import signals_blocked

NONE, OTHER = "None", "Other file…"
INTENSITY_TIP = "Factor on the map's radiance (its light groups' scale: a relight)"
NONE_TIP = "The only light cannot be removed: add another light first"
ENV_FILTER = "Environment maps (*.exr *.hdr);;All files (*)"
#: the intensity box's largest factor
MAX_INTENSITY = 1000.0


def wrapped_degrees(angle: float) -> int:
    """``angle`` (degrees) as a whole number in [-180, 180)."""
    return int(round((float(angle) + 180.0) % 360.0 - 180.0))


def _same_file(a, b) -> bool:
    return a is not None and b is not None and Path(a).resolve() == Path(b).resolve()


class QtEnvironment(QWidget):
    """The "Environment" group box: map combo, rotation slider with its degree box, intensity box.

    ``on_file(path | None)``: what choosing a map does; ``choose_file()``: the file chooser of
    "Other file…" ("" when cancelled; tests replace it); ``groups_of(spec)``: the light groups
    of an environment spec (default ``spec.groups``).
    """

    def __init__(self, model, on_file, choose_file, parent=None, *, groups_of=None):
        super().__init__(parent)
        self.model, self.on_file, self.choose_file = model, on_file, choose_file
        self.groups_of = groups_of or (lambda spec: spec.groups)
        self.map = QComboBox()
        self.map.addItem(NONE, None)
        for name, path in bundled_environments().items():
            self.map.addItem(name, str(path))
            self.map.setItemData(self.map.count() - 1, str(path), Qt.ToolTipRole)
        self.map.addItem(OTHER, OTHER)
        self._has_custom = False
        self.map.setToolTip("A lat-long HDR map lighting the part from every direction (light "
                            "groups env:R, env:G, env:B; a spectral EXR's env:S0 ..)")
        self.map.setSizeAdjustPolicy(QComboBox.AdjustToMinimumContentsLengthWithIcon)
        self.rotation = QSlider(Qt.Horizontal)
        self.rotation_box = QSpinBox(suffix="°", keyboardTracking=False)
        for w in (self.rotation, self.rotation_box):
            w.setRange(-180, 180)
            w.setToolTip("Rotation of the map about +z (moves the light: a ray cast)")
        self.intensity = QDoubleSpinBox(minimum=0.0, maximum=MAX_INTENSITY, singleStep=0.1, decimals=2,
                                        keyboardTracking=False)
        self._layout()
        self.map.activated.connect(self._on_map_activated)
        self.rotation.valueChanged.connect(self._on_rotation_slider)
        self.rotation.sliderReleased.connect(self._commit_rotation)
        self.rotation_box.valueChanged.connect(self.set_rotation)
        self.intensity.valueChanged.connect(self.set_intensity)
        model.events.sources.connect(self._sync)
        model.events.group_scale.connect(self._sync)
        self._sync()

    def _layout(self) -> None:
        self.box = QGroupBox("Environment")
        outer = QVBoxLayout(self)
        outer.addWidget(self.box)
        margins = outer.contentsMargins()  # flush left and right, as the light boxes below it
        outer.setContentsMargins(0, margins.top(), 0, margins.bottom())
        form = QFormLayout(self.box)
        form.addRow("Map", self.map)
        row = QHBoxLayout()
        row.addWidget(self.rotation, 1)
        row.addWidget(self.rotation_box)
        form.addRow("Rotation", row)
        form.addRow("Intensity", self.intensity)

    # ------------------------------------------------------------------ slots: one model value
    def choose(self, text: str) -> None:
        """What picking the item ``text`` in the map combo does (tests, scripting)."""
        i = self.map.findText(text)
        if i < 0:
            raise ValueError(f"no environment item {text!r}; items: {self.items()}")
        self.map.setCurrentIndex(i)
        self._on_map_activated(i)

    def items(self) -> list[str]:
        return [self.map.itemText(i) for i in range(self.map.count())]

    def _on_map_activated(self, i: int) -> None:
        path = self.map.itemData(i)
        if path == OTHER:
            path = self.choose_file() or ""
            if not path:  # cancelled
                self._sync()
                return
        self._sync()  # the combo shows the model's map until the session has read the new one
        self.on_file(path)

    def _on_rotation_slider(self, value: int) -> None:
        with signals_blocked(self.rotation_box):
            self.rotation_box.setValue(value)
        if not self.rotation.isSliderDown():
            self._commit_rotation()

    def set_rotation(self, degrees: float) -> None:
        """What entering a rotation (or releasing the slider there) does."""
        with signals_blocked(self.rotation, self.rotation_box):
            self.rotation.setValue(wrapped_degrees(degrees))
            self.rotation_box.setValue(wrapped_degrees(degrees))
        self._commit_rotation()

    def _commit_rotation(self) -> None:
        spec = environment_of(self.model.sources)
        value = float(self.rotation.value())
        if spec is not None and spec.rotation_deg != value:
            self.model.sources = with_environment(self.model.sources, replace(spec, rotation_deg=value))

    def set_intensity(self, value: float) -> None:
        """What entering an intensity does: the environment's groups' factor (a relight)."""
        m = self.model
        spec = environment_of(m.sources)
        if spec is None:
            return
        if not spec.intensity > 0:  # a saved view's environment at 0: no factor brightens it
            spec = replace(spec, intensity=1.0)
            m.sources = with_environment(m.sources, spec)
        m.group_scale = scaled_groups(spec, m.group_scale, float(value), self.groups_of(spec))

    # ------------------------------------------------------------------ from the model
    def _map_index(self, spec) -> int:
        if spec is None:
            return 0
        for i in range(1, self.map.count() - 1):
            if _same_file(self.map.itemData(i), spec.file):
                return i
        custom = self.map.count() - 1  # a file of the user's: one item before "Other file…"
        if self._has_custom:
            custom -= 1
            self.map.setItemText(custom, Path(spec.file).name)
            self.map.setItemData(custom, spec.file)
        else:
            self.map.insertItem(custom, Path(spec.file).name, spec.file)
            self._has_custom = True
        self.map.setItemData(custom, spec.file, Qt.ToolTipRole)
        return custom

    def refresh(self) -> None:
        """Show the model again (the session has read an environment's light groups)."""
        self._sync()

    def _sync(self, *_) -> None:
        sources = self.model.sources
        spec = environment_of(sources)
        groups = self.groups_of(spec) if spec is not None else ()
        with signals_blocked(self.map, self.rotation, self.rotation_box, self.intensity):
            self.map.setCurrentIndex(self._map_index(spec))
            if spec is not None:
                self.rotation.setValue(wrapped_degrees(spec.rotation_deg or 0.0))
                self.rotation_box.setValue(self.rotation.value())
                self.intensity.setValue(environment_intensity(spec, self.model.group_scale, groups))
        for w in (self.rotation, self.rotation_box, self.intensity):
            w.setEnabled(spec is not None)
        self.intensity.setToolTip(INTENSITY_TIP + (f": {', '.join(groups)}" if groups else ""))
        removable = spec is None or can_remove(sources)  # None removes it: never the only light
        self.map.model().item(0).setEnabled(removable)
        self.map.setItemData(0, None if removable else NONE_TIP, Qt.ToolTipRole)

    def disconnect_model(self) -> None:
        self.model.events.sources.disconnect(self._sync)
        self.model.events.group_scale.disconnect(self._sync)
