"""The main window: composes the viewport, the docks, the status bar and the action table.

It holds no rendering logic (that is :class:`app.qt.qt_session.Session`); menus and
shortcuts are data (:data:`ACTIONS`). Settings (recent files, window geometry) persist
in a QSettings INI file whose path tests inject.
"""

from __future__ import annotations

from operator import attrgetter
from pathlib import Path

import numpy as np
from PySide6.QtCore import QSettings, Qt, QTimer
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import (
    QDockWidget,
    QFileDialog,
    QMainWindow,
    QMessageBox,
    QScrollArea,
    QVBoxLayout,
    QWidget,
)

import cad
from app.qt import exports, qt_export, qt_help
from app.qt.qt_booth import QtBooth
from app.qt.qt_compare import install_compare
from app.qt.qt_display_calibration import install_display_calibration
from app.qt.qt_display_panel import QtDisplayPanel
from app.qt.qt_environment import ENV_FILTER, QtEnvironment
from app.qt.qt_floor import QtFloor
from app.qt.qt_library import install_library
from app.qt.qt_lights import QtLights
from app.qt.qt_measurement_dock import install_measurement_tab
from app.qt.qt_notifier import QtNotifier
from app.qt.qt_output_window import QtOutputWindow
from app.qt.qt_probe import QtProbe
from app.qt.qt_quality import QtQuality, QualityRunner
from app.qt.qt_scene_tree import QtSceneTree
from app.qt.qt_session import CAD_SUFFIXES, SCRIPT_SUFFIXES, Session
from app.qt.qt_session_files import SESSION_FILTER, SUFFIX, close_session_tools, install_session_tools
from app.qt.qt_spectral_panel import QtSpectralPanel
from app.qt.qt_status import QtStatus
from app.viewport.light_gizmo import set_light_direction
from app.viewport.viewport import Viewport
from cad.views import fit_bounds

MAX_RECENT = 8
OPEN_FILTER = ("CAD files and sessions (*.step *.stp *.iges *.igs *.brep *.brp *.scsession);;"
               f"cadquery scripts (*.py);;{SESSION_FILTER};;All files (*)")

#: standard views on Alt+digit (Ctrl+digit is taken by camera bookmarks), in the order of the menu
VIEW_SHORTCUTS = {"iso": "Alt+0", "front": "Alt+1", "back": "Alt+2", "left": "Alt+3", "right": "Alt+4",
                  "top": "Alt+5", "bottom": "Alt+6"}

#: (menu, label, shortcut, method name (a dotted path from the window), argument)
ACTIONS = (
    ("&File", "&Open…", QKeySequence.Open, "open_dialog", None),
    ("&File", "&Save session", QKeySequence.Save, "session_files.save", None),
    ("&File", "Save session &as…", QKeySequence.SaveAs, "session_files.save_as", None),
    *(("&File/&Export", label, None, "export_dialog", kind)
      for kind, (label, *_rest) in exports.EXPORTERS.items()),
    ("&File", "&Quit", QKeySequence.Quit, "close", None),
    ("&Edit", "&Undo", "Ctrl+Z", "history.undo", None),
    ("&Edit", "&Redo", "Ctrl+Shift+Z", "history.redo", None),
    *(("&View", f"{name.capitalize()} view", VIEW_SHORTCUTS[name], "standard_view", name)
      for name in cad.VIEW_NAMES),
    ("&View", "&Fit", "F", "fit_view", None),
    ("&View/&Bookmarks", "&Add current view…", "Ctrl+B", "bookmarks.add", None),
    ("&Window", "&Output window", "Ctrl+Shift+O", "show_output", None),
    ("&Help", "&Keyboard shortcuts", "Ctrl+/", "show_shortcuts", None),
    ("&Help", "&Documentation", QKeySequence.HelpContents, "open_documentation", None),
    ("&Help", "&About SpectraCAD", None, "show_about", None),
)


class QtMainWindow(QMainWindow):
    """SpectraCAD's window; :func:`app.qt.application.make_main_window` builds it."""

    def __init__(self, *, settings_path=None, synchronous: bool = False, dialogs: bool = True,
                 confirm_script=None):
        super().__init__()
        self.setWindowTitle("SpectraCAD")
        self.setAcceptDrops(True)
        self.qsettings = (QSettings(str(settings_path), QSettings.IniFormat) if settings_path
                          else QSettings("SpectraCAD", "SpectraCAD"))
        self.viewport = Viewport(self)
        self.setCentralWidget(self.viewport)
        self.notifier = QtNotifier(self, dialogs=dialogs)
        self.session = Session(self.viewport, self.notifier, synchronous=synchronous,
                               confirm_script=confirm_script or self._confirm_script, parent=self)
        self.session.confirm_partial = self._confirm_partial
        state = self.session.state
        self.scene_tree = QtSceneTree(state.scene)
        self.lights_panel = QtLights(state.lights, bounds=self.session.scene_bounds)
        self.booth_panel = QtBooth(state.lights, state.render_quality, self.session.apply_booth,
                                   auto_model=state.quality)
        self.floor_panel = QtFloor(state.scene)
        self.environment_panel = QtEnvironment(
            state.lights, self.session.choose_environment,
            lambda: self._choose_file("open", "Environment map", "", ENV_FILTER),
            groups_of=self.session.environment_groups)
        self.session.environment_groups_known.connect(self.environment_panel.refresh)
        self.spectral_panel = QtSpectralPanel(state.spectral, lights=state.lights)
        self.probe_panel = QtProbe(state.probe)
        self.display_panel = QtDisplayPanel(state.display)
        self.quality_panel = QtQuality(state.quality)
        self.quality_runner = QualityRunner(state, self.session.worker, self.notifier, parent=self)
        for panel in (self.spectral_panel, self.scene_tree, self.display_panel):
            panel.check_import = self.session.check_import  # imported files are read in the worker first
        self.status = QtStatus(self)
        self.setStatusBar(self.status)
        self.export_runner = qt_export.ExportRunner(self.session, self, say=self.status.show_busy)
        self.output_window = None
        self._diagram_frame = None
        self._diagram_timer = QTimer(self, singleShot=True, interval=0)
        self._diagram_timer.timeout.connect(self._update_diagram)
        self._docks = [self._dock("Scene", self.scene_tree, Qt.LeftDockWidgetArea),
                       self._dock("Lights", _stacked(self.booth_panel, self.floor_panel,
                                                 self.environment_panel, self.lights_panel),
                                  Qt.LeftDockWidgetArea),
                       self._dock("Spectral", self.spectral_panel, Qt.RightDockWidgetArea),
                       self._dock("Probe", self.probe_panel, Qt.RightDockWidgetArea),
                       self._dock("Display", self.display_panel, Qt.RightDockWidgetArea),
                       self._dock("Quality", self.quality_panel, Qt.LeftDockWidgetArea)]
        self.tabifyDockWidget(self._docks[1], self._docks[5])  # Lights over Quality: room for both
        self._docks[1].raise_()
        self.tabifyDockWidget(self._docks[2], self._docks[3])
        self.tabifyDockWidget(self._docks[3], self._docks[4])
        self._docks[2].raise_()
        self.resizeDocks(self._docks[:1] + self._docks[2:3], [220, 330], Qt.Horizontal)
        # the left column: the Lights dock (Quality behind it) holds a box per light, it gets the most height
        self.resizeDocks(self._docks[:2], [170, 580], Qt.Vertical)
        self.actions_by_name: dict = {}
        self._build_menus()
        self._connect()
        install_session_tools(self)  # after _connect: a session's title and recent entry win
        # View ▸ Compare (Ctrl+K) and its dock; before the measurement tab, whose close check
        # (a run under way) then vetoes a close before compare mode lets go of the window
        self.compare = install_compare(self)
        install_library(self)  # the Library dock, material drops, Ctrl+click picking, CAD colours
        self.measurement_tab = install_measurement_tab(self)
        self.measurement_tab.material_added.connect(self.library_panel.add_file)  # measured: listed
        install_display_calibration(self)
        qt_help.finish_menus(self)  # last: Help after the menus other modules add
        self.restoreGeometry(self.qsettings.value("geometry", b""))

    # ------------------------------------------------------------------ composition
    def dock(self, title: str) -> QDockWidget:
        """The dock titled ``title`` ("Scene", "Lights", "Spectral", "Probe", "Display", "Quality")."""
        return next(d for d in self._docks if d.objectName() == title)

    def _dock(self, title: str, widget, area) -> QDockWidget:
        dock = QDockWidget(title, self)
        dock.setObjectName(title)
        scroll = QScrollArea()
        scroll.setWidget(widget)
        scroll.setWidgetResizable(True)
        dock.setWidget(scroll)
        self.addDockWidget(area, dock)
        return dock

    def _build_menus(self) -> None:
        menus: dict = {}
        for path, label, shortcut, method, arg in ACTIONS:
            menu = self._menu(menus, path)
            action = QAction(label, self)
            if shortcut:
                action.setShortcut(QKeySequence(shortcut))
            handler = attrgetter(method)  # looked up when triggered: the session tools come later
            action.triggered.connect(lambda _c=False, h=handler, a=arg: h(self)(a) if a is not None
                                     else h(self)())
            menu.addAction(action)
            self.actions_by_name[(method, arg)] = action
        self.recent_menu = self._menu(menus, "&File").addMenu("Open &recent")
        self.menus = menus
        self._fill_recent()

    def _menu(self, menus: dict, path: str):
        if path not in menus:
            parent, _, name = path.rpartition("/")
            menus[path] = (self._menu(menus, parent) if parent else self.menuBar()).addMenu(name)
        return menus[path]

    def _connect(self) -> None:
        s = self.session
        s.frame_shown.connect(self._frame_shown)
        s.spectral_info.connect(self.spectral_panel.show_info)
        s.scene_loaded.connect(self._scene_loaded)
        s.state.quality.events.changes.connect(s.submit)  # chosen settings: render with them
        s.exported.connect(lambda kind, paths: self.status.show_busy(
            "exported " + ", ".join(str(p) for p in paths)))
        s.render_failed.connect(lambda text: self.status.showMessage(f"Render failed: {text}", 20_000))
        self.viewport.clicked.connect(self._probe_click)
        self._docks[4].visibilityChanged.connect(lambda shown: shown and self._diagram_timer.start())
        self.viewport.light_moved.connect(self._light_moved)

    # ------------------------------------------------------------------ slots
    def _frame_shown(self, request, frame) -> None:
        self.status.show_frame(frame, self.session.last_latency_ms if request.scale == 1.0 else None)
        if request.scale == 1.0:
            # after the frame's own slots: the diagram is a side view, never in the way of the image
            self._diagram_frame = frame
            self._diagram_timer.start()
            if self.output_window is not None and self.output_window.isVisible():
                from app.core import stages

                self.output_window.show_frame(frame, stages.display_profile(request.settings.display.profile))

    def _update_diagram(self) -> None:
        # the panel draws only when on screen; raising its tab (visibilityChanged) comes back here
        if self._diagram_frame is not None:
            self.display_panel.show_frame(self._diagram_frame)

    def _probe_click(self, x: int, y: int) -> None:
        self.session.probe(x, y)
        self._docks[3].raise_()

    def _light_moved(self, index: int, vector) -> None:
        set_light_direction(self.session.state.lights, index, vector)

    def _scene_loaded(self, path: str) -> None:
        self.setWindowTitle(f"SpectraCAD — {Path(path).name}")
        self.add_recent(path)

    def add_recent(self, path: str) -> None:
        recent = [path] + [p for p in self.recent_files() if p != path]
        self.qsettings.setValue("recent", recent[:MAX_RECENT])
        self._fill_recent()

    # ------------------------------------------------------------------ actions
    def open_file(self, path) -> bool:
        """Open a CAD file or a session (``.scsession``)."""
        return self.session_files.open(path)

    def open_dialog(self) -> None:
        path = self._choose_file("open", "Open CAD file or session", "", OPEN_FILTER)
        if path:
            self.open_file(path)

    def _choose_file(self, mode: str, caption: str, name: str, filt: str) -> str:
        """The file chooser (``mode`` "open" or "save"); "" when cancelled. Tests replace it."""
        ask = QFileDialog.getOpenFileName if mode == "open" else QFileDialog.getSaveFileName
        return ask(self, caption, name, filt)[0]

    def export(self, kind: str, path, size=None):
        """Export ``kind`` to ``path`` (PNG/EXR: at ``size`` px) with a progress dialog; its Progress."""
        return self.export_runner.start(kind, path, size)

    def export_dialog(self, kind: str) -> None:
        qt_export.export_dialog(self, kind)

    def ask_export_size(self, default):
        """The export-size dialog ((width, height) or None); tests replace it."""
        return qt_export.ask_export_size(self, default)

    def standard_view(self, name: str) -> None:
        scene = next(iter(self.session._scenes.values()), None)
        if scene is not None:
            self.viewport.set_camera(cad.standard_view(scene.bounds, name, *self.viewport.pixel_size()))

    def fit_view(self) -> None:
        """Frame the whole part again, looking the way the view looks now (after a pan or zoom)."""
        bounds = self.session.scene_bounds()
        if bounds is not None:
            spec = self.viewport.camera_spec()
            direction = np.subtract(spec.target, spec.eye)
            self.viewport.set_camera(fit_bounds(bounds, direction, spec.up, *self.viewport.pixel_size(),
                                                fov_deg=spec.fov_deg))

    def show_shortcuts(self) -> None:
        qt_help.show_shortcuts(self)

    def open_documentation(self) -> None:
        qt_help.open_documentation(self.notifier)

    def show_about(self) -> None:
        qt_help.show_about(self)

    def show_output(self) -> None:
        if self.output_window is None:
            self.output_window = QtOutputWindow(self)
        self.output_window.show()
        if self.session.frame is not None:
            from app.core import stages

            self.output_window.show_frame(self.session.frame,
                                          stages.display_profile(self.session.request.settings.display.profile))

    def recent_files(self) -> list[str]:
        value = self.qsettings.value("recent", [])
        return [value] if isinstance(value, str) else list(value or [])

    def _fill_recent(self) -> None:
        self.recent_menu.clear()
        for path in self.recent_files():
            action = self.recent_menu.addAction(path, lambda p=path: self.open_file(p))
            action.setStatusTip(f"Open {path} again")

    def _confirm_script(self, path: str) -> bool:
        return self._ask("Run a cadquery script?",
                         f"{Path(path).name} is a Python script: opening it runs its code with your "
                         "rights.\nOpen it only if you trust where it comes from. Run it?")

    def _confirm_partial(self, path: str, reason: str) -> bool:
        if not self.notifier.dialogs:  # a window without dialogs (scripted, tests) never asks
            return False
        return self._ask("Open a damaged file?",
                         f"{Path(path).name} looks truncated or damaged:\n{reason}\n\nOpen what it "
                         "holds? Parts may be missing or incomplete (a warning says so when it opens).")

    def _ask(self, title: str, text: str) -> bool:
        """A modal yes/no question; tests replace it."""
        return QMessageBox.question(self, title, text) == QMessageBox.Yes

    # ------------------------------------------------------------------ drag and drop
    def dragEnterEvent(self, event):
        if event.mimeData().hasUrls():
            event.acceptProposedAction()

    def dropEvent(self, event):
        for url in event.mimeData().urls():
            if Path(url.toLocalFile()).suffix.lower() in CAD_SUFFIXES + SCRIPT_SUFFIXES + (SUFFIX,):
                self.open_file(url.toLocalFile())
                break

    # ------------------------------------------------------------------ close
    def closeEvent(self, event):
        self.qsettings.setValue("geometry", self.saveGeometry())
        self.qsettings.sync()
        self._diagram_timer.stop()
        self._diagram_frame = None
        self.quality_runner.close()
        close_session_tools(self)
        for task in self.export_runner.running:
            task.progress.cancel()
        self.session.state.quality.events.changes.disconnect(self.session.submit)
        self.session.environment_groups_known.disconnect(self.environment_panel.refresh)
        self.session.close()
        for panel in (self.scene_tree, self.lights_panel, self.booth_panel, self.floor_panel,
                      self.environment_panel, self.spectral_panel, self.probe_panel, self.display_panel,
                      self.quality_panel):
            panel.disconnect_model()
        if self.output_window is not None:
            self.output_window.close()
        qt_help.close_dialogs(self)
        self.notifier.close()
        self.viewport.close_viewport()
        super().closeEvent(event)


def _stacked(*widgets) -> QWidget:
    """One dock body holding ``widgets`` top to bottom."""
    body = QWidget()
    box = QVBoxLayout(body)
    box.setContentsMargins(0, 0, 0, 0)
    for w in widgets:
        box.addWidget(w)
    return body
