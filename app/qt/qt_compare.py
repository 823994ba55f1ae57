"""Compare mode (View ▸ Compare, Ctrl+K): the view against a side B, and the ΔE00 between them.

Side A is the view, edited with the usual panels; side B starts as a copy of it when the
mode is entered (:func:`app.core.compare.copied_side`) and has its own illuminant,
material and display profile in the Compare dock ("same as A" follows the view). Both
sides share the camera, size, lights and quality. The viewport shows A left of a split
and B right of it, both side by side at half size, one side, or the ΔE00 map; the dock
shows the statistics, the colour bar and pixel probes (a click: the same pixel on both
sides, or two pixels, each of the side under the click; in the map, first A then B).

:class:`QtCompare` binds to :class:`app.core.compare.CompareModel` (its slots set one model
value); :class:`~app.qt.compare_controller.CompareController` renders the comparison in the
render worker after each finished frame of the view and whenever side B changes (newest
wins), and shows it. The main window needs one line, ``install_compare(self)``.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QEvent, QObject, Qt
from PySide6.QtGui import QAction, QImage, QKeySequence, QPixmap
from PySide6.QtWidgets import (
    QComboBox,
    QDockWidget,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSlider,
    QVBoxLayout,
    QWidget,
)

import spectral
from app.core import compare, compare_export
from app.qt.compare_controller import CompareController
from app.qt.forms import data_combo, form_rows
from app.qt.signals import signals_blocked

SHORTCUT = "Ctrl+K"
SHOW_LABELS = {"split": "Split: A | B", "side": "Side by side", "A": "Side A", "B": "Side B",
               "dE": "ΔE00 map"}
WHITE_LABELS = {"A": "A's white (one adapted observer)", "each": "each side's own white"}
PROBE_LABELS = {"same": "same pixel, A vs B", "pair": "two pixels (the side under each click)"}
SAME_AS_A = "same as A (follows the view)"
COPIED = "as copied from A (per part)"
BAR_SIZE = (220, 12)


def stats_text(stats: dict | None) -> str:
    """One line of the comparison's statistics (``stats``: :func:`app.core.compare.statistics`
    and the comparison's ``basis``)."""
    if stats is None:
        return "no comparison yet"
    if not stats["pixels"]:
        return "no pixel shows the part on both sides"
    basis = stats.get("basis", "scene")
    return (f"ΔE00 over {stats['pixels']} part pixels ({basis}): mean {stats['mean']:.3f} · "
            f"p95 {stats['p95']:.3f} · max {stats['max']:.3f}")


def probe_text(probe: dict | None) -> str:
    """The last pixel probe (:func:`app.core.compare.pixel_probe`) as one line."""
    if probe is None:
        return "Click the viewport to probe."
    first, second = probe["first"], probe["second"]
    where = f"{first['side']} ({first['x']}, {first['y']})"
    if second is None:
        return f"{where} picked; click a second pixel"
    where += f" vs {second['side']} ({second['x']}, {second['y']})"
    if probe["delta_E"] is None:
        return f"{where}: background (no colour to compare)"
    return f"{where}: ΔE00 {probe['delta_E']:.3f}"


def _pixmap(rgb8: np.ndarray) -> QPixmap:
    h, w = rgb8.shape[:2]
    data = np.ascontiguousarray(rgb8)
    return QPixmap.fromImage(QImage(data.data, w, h, 3 * w, QImage.Format_RGB888).copy())


class QtCompare(QWidget):
    """Side B's illuminant, material and display; what to show; statistics, colour bar, probes."""

    def __init__(self, model, parent=None):
        super().__init__(parent)
        self.model = model
        self.illuminant = data_combo([(SAME_AS_A, None)] + [(n, n) for n in spectral.illuminant_names()])
        self.material = data_combo([(SAME_AS_A, None)] + [(n, n) for n in spectral.material_names()])
        self.display = data_combo([(SAME_AS_A, None)] + [(n, n) for n in spectral.display_profile_names()])
        self.white = data_combo((v, k) for k, v in WHITE_LABELS.items())
        self.show_combo = data_combo((v, k) for k, v in SHOW_LABELS.items())
        self.split = QSlider(Qt.Horizontal, minimum=0, maximum=100)
        self.probe_mode = data_combo((v, k) for k, v in PROBE_LABELS.items())
        self.copy_button = QPushButton("Copy A to B")
        self.export_button = QPushButton("Export…")
        for widget, tip in ((self.illuminant, "Side B's illuminant (same as A: follows A's)"),
                            (self.material, "Side B's material for every part (same as A: A's)"),
                            (self.display, "Side B's display profile (same as A: A's)"),
                            (self.white, "The white the eye adapts to: A's for both sides, or "
                                         "each side's own"),
                            (self.show_combo, "What the view shows: a split, side by side, one side, "
                                              "or the ΔE00 map"),
                            (self.split, "Where the split between A and B sits"),
                            (self.probe_mode, "What a click compares: the same pixel in A and B, "
                                              "or two pixels, one per side"),
                            (self.copy_button, "Make B's settings the same as A's"),
                            (self.export_button, "Save the comparison (images and statistics)")):
            widget.setToolTip(tip)
        self.stats_label = QLabel(wordWrap=True)
        self.bar = QLabel()
        self.bar.setPixmap(_pixmap(compare_export.colour_bar(*BAR_SIZE)))
        self.bar_max = QLabel()
        self.probe_label = QLabel(wordWrap=True)
        self._layout()
        self.illuminant.activated.connect(lambda i: self._set_b(illuminant=self.illuminant.itemData(i)))
        self.material.activated.connect(self._material_chosen)
        self.display.activated.connect(lambda i: self._set_b(display=self.display.itemData(i)))
        self.white.activated.connect(lambda i: setattr(model, "white", self.white.itemData(i)))
        self.show_combo.activated.connect(lambda i: setattr(model, "show", self.show_combo.itemData(i)))
        self.split.valueChanged.connect(lambda v: setattr(model, "split", v / 100.0))
        self.probe_mode.activated.connect(lambda i: setattr(model, "probe_mode", self.probe_mode.itemData(i)))
        model.events.connect(self._sync)
        self._sync()

    def _layout(self) -> None:
        """Three columns (side B, the view, the results): a low dock under the viewport."""
        side_b = form_rows((("B illuminant", self.illuminant), ("B material", self.material),
                            ("B display", self.display)))
        view = form_rows((("Lab white", self.white), ("Show", self.show_combo),
                          ("Split", self.split), ("Probe", self.probe_mode)))
        bar = QHBoxLayout()
        for widget in (QLabel("0"), self.bar, self.bar_max):
            bar.addWidget(widget)
        bar.addStretch(1)
        buttons = QHBoxLayout()
        buttons.addWidget(self.copy_button)
        buttons.addWidget(self.export_button)
        results = QVBoxLayout()
        results.addWidget(self.stats_label)
        results.addLayout(bar)
        results.addWidget(self.probe_label)
        results.addLayout(buttons)
        results.addStretch(1)
        box = QHBoxLayout(self)
        for column in (side_b, view, results):
            box.addLayout(column, 1)

    # ------------------------------------------------------------------ slots
    def _set_b(self, **changes) -> None:
        self.model.b = dict(compare.Sides(b=self.model.b).with_b(**changes).b)

    def _material_chosen(self, i: int) -> None:
        name = self.material.itemData(i)
        if name == COPIED:
            return  # the copy is what B has: nothing to change
        # one material on every part (the copied per-part map goes), or none: follow A
        self._set_b(material=name, material_map=None)

    def choose(self, combo: QComboBox, data) -> None:
        """What picking the item with ``data`` in ``combo`` does (tests, scripting)."""
        i = combo.findData(data)
        if i < 0:
            raise ValueError(f"{data!r} is not a choice of this combo")
        combo.setCurrentIndex(i)
        combo.activated.emit(i)

    # ------------------------------------------------------------------ from the model
    def _sync(self, *_) -> None:
        m, b = self.model, self.model.b
        combos = (self.illuminant, self.material, self.display, self.white, self.show_combo, self.probe_mode)
        with signals_blocked(*combos, self.split):
            self._select(self.illuminant, b.get("illuminant"))
            self._select_material(b)
            self._select(self.display, b.get("display"))
            for combo, value in ((self.white, m.white), (self.show_combo, m.show),
                                 (self.probe_mode, m.probe_mode)):
                combo.setCurrentIndex(combo.findData(value))
            self.split.setValue(round(m.split * 100))
        self.split.setEnabled(m.show == "split")
        self.stats_label.setText(("rendering the comparison… " if m.busy else "") +
                                 stats_text(m.stats))
        self.bar_max.setText(f"{compare_export.scale_max(m.stats or {}):g}")
        self.probe_label.setText(probe_text(m.probe))

    @staticmethod
    def _select(combo: QComboBox, value) -> None:
        i = combo.findData(value)
        if i < 0:  # a value set elsewhere (a file, a script): show it as it is
            combo.addItem(str(value), value)
            i = combo.count() - 1
        combo.setCurrentIndex(i)

    def _select_material(self, b: dict) -> None:
        if b.get("material_map"):
            self._select(self.material, COPIED)
            return
        copied = self.material.findData(COPIED)
        if copied >= 0:  # B no longer has the copy: the item would choose nothing
            self.material.removeItem(copied)
        self._select(self.material, b.get("material"))

    def disconnect_model(self) -> None:
        self.model.events.disconnect(self._sync)


class _CloseWatcher(QObject):
    """Disconnects the controller and panel when the main window closes (before its session)."""

    def __init__(self, window, controller, panel):
        super().__init__(window)
        self.controller, self.panel = controller, panel
        window.installEventFilter(self)

    def eventFilter(self, obj, event):
        if event.type() == QEvent.Close and self.controller is not None:
            self.controller.close()
            self.panel.disconnect_model()
            self.controller = self.panel = None
        return False


def install_compare(window) -> CompareController:
    """Add View ▸ Compare (checkable, :data:`SHORTCUT`) and the Compare dock (shown while the
    mode is on) to ``window`` (a :class:`app.qt.qt_main_window.QtMainWindow`)."""
    model = compare.CompareModel()
    panel = QtCompare(model)
    controller = CompareController(model, window.session, window.viewport, window._choose_file, parent=window)
    panel.copy_button.clicked.connect(
        lambda: setattr(model, "b", compare.copied_side(window.session.state.to_settings())))
    panel.export_button.clicked.connect(controller.export_dialog)
    dock = QDockWidget("Compare", window)
    dock.setObjectName("Compare")
    dock.setWidget(panel)
    window.addDockWidget(Qt.BottomDockWidgetArea, dock)
    dock.hide()
    action = QAction("&Compare", window, checkable=True)
    action.setShortcut(QKeySequence(SHORTCUT))
    action.setStatusTip("Compare the view with a second setting (B: another illuminant, material "
                        "or display)")
    action.toggled.connect(lambda on: setattr(model, "active", on))
    model.events.active.connect(lambda on: (action.setChecked(on), dock.setVisible(on)))
    _view_menu(window).addAction(action)
    window.compare_panel, window.compare_dock, window.compare_action = panel, dock, action
    _CloseWatcher(window, controller, panel)
    return controller


def _view_menu(window):
    for action in window.menuBar().actions():
        if action.menu() is not None and action.text().replace("&", "") == "View":
            return action.menu()
    return window.menuBar().addMenu("&View")
