"""The Measurement tab in the main window (a dock, hidden until Window ▸ Measurement),
and in a window of its own (:func:`run_standalone`).

The main window needs one line, ``install_measurement_tab(self)``: the tab finds the
window's notifier, menu and scene tree itself, and closes with the window.
"""

from __future__ import annotations

from PySide6.QtCore import QEvent, QObject, Qt
from PySide6.QtWidgets import QDockWidget

from app.qt.qt_measurement import QtMeasurementTab


class _CloseWatcher(QObject):
    """Closes the tab when its main window closes (the window knows nothing of the tab)."""

    def __init__(self, window, tab):
        super().__init__(window)
        self.tab = tab
        window.installEventFilter(self)

    def eventFilter(self, obj, event):
        if event.type() == QEvent.Close and self.tab is not None:
            if not self.tab.confirm_close():       # a run is under way and the operator stays
                event.ignore()
                return True
            self.tab.close_tab()
            self.tab = None
        return False


def install_measurement_tab(window, **kwargs) -> QtMeasurementTab:
    """Dock a Measurement tab in ``window`` (hidden; Window ▸ Measurement shows it); new
    materials join the scene tree's material combos."""
    tab = QtMeasurementTab(window, notifier=getattr(window, "notifier", None), **kwargs)
    dock = QDockWidget("Measurement", window)
    dock.setObjectName("Measurement")
    dock.setWidget(tab)
    window.addDockWidget(Qt.BottomDockWidgetArea, dock)
    dock.hide()
    for action in window.menuBar().actions():
        if action.menu() is not None and action.text().replace("&", "") == "Window":
            action.menu().addAction(dock.toggleViewAction())
    tree = getattr(window, "scene_tree", None)
    if tree is not None:
        tab.material_added.connect(lambda path: _offer_material(tree, path))
    window.measurement_dock = dock
    _CloseWatcher(window, tab)
    return tab


def _offer_material(tree, path: str) -> None:
    if path not in tree.extra_materials:
        tree.extra_materials.append(path)
    tree._sync()  # QtSceneTree has no public refresh; its combos list extra_materials


def run_standalone(argv=None) -> int:
    """The Measurement tab in a window of its own (no CAD viewport)."""
    import sys

    from PySide6.QtWidgets import QApplication

    app = QApplication.instance() or QApplication(list(argv or sys.argv[:1]))
    tab = QtMeasurementTab()
    tab.setWindowTitle("SpectraCAD — Measurement")
    tab.resize(1280, 720)
    tab.show()
    return app.exec()
