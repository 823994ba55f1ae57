"""Material library dock: swatches of every known material, dragged onto parts.

Lists :class:`app.core.material_library.MaterialLibrary` (built-in materials and the files
the user added) with a sphere swatch rendered by our own stages under the current
illuminant and display (:mod:`app.core.swatches`), the name (a file's stem; the path in
the tooltip), source, grid, bands and warnings (a lobe the grid does not resolve). Cards
(entry + swatch) are computed in a background thread of their own, so neither the GUI nor
the render waits for them; a card for an older illuminant or display is dropped.

A row dragged onto a part's row of the scene tree or onto a part in the viewport
assigns that part's material. :func:`install_library` also wires the rest of issue 13 in
the main window: Ctrl+click in the viewport selects the part in the scene tree (a plain
click still probes), and a CAD file's parts open in the library materials their
material names or colours match (:mod:`app.core.cad_materials`).
"""

from __future__ import annotations

import logging
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from PySide6.QtCore import QByteArray, QEvent, QMimeData, QObject, QSize, Qt, QTimer, Signal
from PySide6.QtGui import QColor, QIcon, QImage, QPixmap
from PySide6.QtWidgets import (
    QAbstractItemView,
    QDockWidget,
    QFileDialog,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from app.core import cad_materials
from app.core.material_library import ADAPTIVE, FILE_SOURCES, MaterialLibrary, load_file
from app.core.swatches import SwatchSpec

log = logging.getLogger(__name__)
#: the drag's data: the material's pipeline name, UTF-8
MIME = "application/x-spectracad-material"
ICON_PX = 48
WARNING_COLOUR = QColor(190, 110, 0)
FILE_FILTER = "Material files (" + " ".join("*" + s for s in FILE_SOURCES) + ")"


def material_mime(name: str) -> QMimeData:
    """The drag data of library material ``name``."""
    mime = QMimeData()
    mime.setData(MIME, QByteArray(name.encode()))
    return mime


def dropped_material(mime) -> str | None:
    """The material name a drag carries, or None (not one of ours)."""
    if mime is None or not mime.hasFormat(MIME):
        return None
    return bytes(mime.data(MIME)).decode() or None


def swatch_icon(image) -> QIcon:
    """A (H, W, 3) uint8 image as an icon (copied: Qt keeps no pointer into numpy)."""
    h, w = image.shape[:2]
    qimage = QImage(image.tobytes(), w, h, 3 * w, QImage.Format_RGB888).copy()
    return QIcon(QPixmap.fromImage(qimage))


class CardJobs(QObject):
    """One background thread for library cards and file imports; results come back queued."""

    card_ready = Signal(str, object, object, object)  # name, spec, entry, swatch
    card_failed = Signal(str, object, object)  # name, spec, exception
    call_done = Signal(object, object, object)  # callback, result, exception

    def __init__(self, library: MaterialLibrary, *, synchronous: bool = False, parent=None):
        super().__init__(parent)
        self.library = library
        self.synchronous = synchronous
        self._pool = None if synchronous else ThreadPoolExecutor(1, "library", initializer=_nice)
        self._pending: list = []
        self._closed = False
        self.call_done.connect(self._deliver)

    def cards(self, names, spec: SwatchSpec) -> None:
        """Compute the cards of ``names`` under ``spec``; pending cards of older requests are cancelled."""
        if self._closed:
            return
        for future in self._pending:
            future.cancel()
        self._pending = [self._run(self._card, name, spec) for name in names]

    def call(self, fn, on_done, on_error) -> None:
        """``fn()`` in the thread; ``on_done(result)`` or ``on_error(exc)`` on the GUI thread."""
        self._run(self._call, fn, (on_done, on_error))

    def _run(self, fn, *args):
        if self._pool is None:
            fn(*args)
            return None
        return self._pool.submit(fn, *args)

    def _card(self, name: str, spec: SwatchSpec) -> None:
        try:
            entry, swatch = self.library.card(name, spec)
        except Exception as exc:  # a broken material file: its row says why
            self.card_failed.emit(name, spec, exc)
            return
        self.card_ready.emit(name, spec, entry, swatch)

    def _call(self, fn, callback) -> None:
        try:
            result = fn()
        except Exception as exc:  # delivered to the caller's error slot
            self.call_done.emit(callback, None, exc)
            return
        self.call_done.emit(callback, result, None)

    def _deliver(self, callback, result, exc) -> None:
        on_done, on_error = callback
        on_done(result) if exc is None else on_error(exc)

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> None:
        self._closed = True
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)


def _nice() -> None:
    from app.qt.qt_worker import lower_thread_priority

    lower_thread_priority()


class LibraryList(QListWidget):
    """The rows; dragging one carries its material name (:data:`MIME`)."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setIconSize(QSize(ICON_PX, ICON_PX))
        self.setDragEnabled(True)
        self.setDragDropMode(QAbstractItemView.DragOnly)
        self.setWordWrap(True)
        self.setSpacing(2)

    def mimeData(self, items):
        return material_mime(items[0].data(Qt.UserRole)) if items else None

    def item_of(self, name: str) -> QListWidgetItem | None:
        rows = (self.item(i) for i in range(self.count()))
        return next((item for item in rows if item.data(Qt.UserRole) == name), None)


class QtLibrary(QWidget):
    """The library panel; binds to the spectral and display models (the swatches' spec)."""

    cards_shown = Signal()  # every row has its card for the current spec

    def __init__(self, library: MaterialLibrary, state, *, notifier=None, synchronous=False,
                 pick_file=None, parent=None):
        super().__init__(parent)
        self.library, self.state, self.notifier = library, state, notifier
        self.pick_file = pick_file or self._dialog
        self.jobs = CardJobs(library, synchronous=synchronous, parent=self)
        self.jobs.card_ready.connect(self._card_ready)
        self.jobs.card_failed.connect(self._card_failed)
        self.list = LibraryList()
        self.list.setToolTip("Materials with a swatch under the current light: drag one onto a "
                             "part in the scene tree or the viewport")
        self.add_button = QPushButton("Add material file…")
        self.add_button.setToolTip("Add a measured material (.h5), an RGL .bsdf or an MDL .mbsdf "
                                   "to the library; drag it onto a part to assign it")
        self.add_button.clicked.connect(self.add_dialog)
        self.assignment = QLabel("")
        self.assignment.setWordWrap(True)
        self.assignment.setTextInteractionFlags(Qt.TextSelectableByMouse)
        box = QVBoxLayout(self)
        box.addWidget(self.list, 1)
        box.addWidget(self.add_button)
        box.addWidget(self.assignment)
        self.spec = None
        self.choices: list = []  # the last CAD file's first materials (cad_materials.Choice)
        self.shown: dict[str, tuple] = {}  # name -> (entry, swatch) under self.spec
        self._spec_timer = QTimer(self, singleShot=True, interval=0)
        self._spec_timer.timeout.connect(self.refresh)
        self._models = (state.spectral.events, state.display.events)
        for events in self._models:
            events.connect(self._changed)
        library.changed.connect(self._changed)
        self.refresh()

    # ------------------------------------------------------------------ rows
    def _changed(self, *_) -> None:
        self._spec_timer.start()  # one refresh for a burst of model changes

    def refresh(self, *_) -> None:
        """Rows for the library's names; cards (re)computed for those not shown under the current spec."""
        spec = SwatchSpec.of(self.state.to_settings(), size=ICON_PX)
        if spec != self.spec:
            self.spec, self.shown = spec, {}
        names = self.library.names()
        for name in names:
            if self.list.item_of(name) is None:
                item = QListWidgetItem(self.library.display_name(name))
                item.setData(Qt.UserRole, name)
                item.setToolTip(name)
                self.list.addItem(item)
        missing = [n for n in names if n not in self.shown]
        if missing:
            self.jobs.cards(missing, spec)
        else:
            self.cards_shown.emit()

    def _card_ready(self, name: str, spec, entry, swatch) -> None:
        item = self.list.item_of(name)
        if spec != self.spec or item is None:
            return  # stale: the illuminant or display changed since
        self.shown[name] = (entry, swatch)
        lines = [entry.display_name, f"{entry.source} · {_step(entry)} · {entry.n_bands} bands"]
        lines += ["⚠ " + w.split(" (")[0] for w in entry.warnings]
        item.setText("\n".join(lines))
        item.setToolTip(entry.tooltip() + f"\nSwatch patch: {swatch.hex} under {spec.illuminant}")
        item.setIcon(swatch_icon(swatch.image))
        if entry.warnings:
            item.setForeground(WARNING_COLOUR)
        if all(self.list.item(i).data(Qt.UserRole) in self.shown for i in range(self.list.count())):
            self.cards_shown.emit()

    def _card_failed(self, name: str, spec, exc) -> None:
        item = self.list.item_of(name)
        if item is not None and spec == self.spec:
            item.setText(f"{self.library.display_name(name)}\n⚠ could not be read")
            item.setToolTip(f"{name}\n{type(exc).__name__}: {exc}")
            item.setForeground(WARNING_COLOUR)

    # ------------------------------------------------------------------ files
    def add_dialog(self) -> None:
        path = self.pick_file()
        if path:
            self.add_file(path)

    def add_file(self, path) -> None:
        """Read a material file in the background (an import takes seconds), then list it."""
        path = str(path)
        if path in self.library.names() or self.jobs.closed:
            return
        self.jobs.call(lambda: load_file(path), lambda material: self.library.add_loaded(path, material),
                       lambda exc: self._error(f"Material file {Path(path).name}", exc))

    def _error(self, title: str, exc) -> None:
        if self.notifier is not None:
            self.notifier.error(title, exc)
        else:
            log.error("%s: %s", title, exc)

    def _dialog(self) -> str | None:
        path, _ = QFileDialog.getOpenFileName(self, "Add material file", str(Path.home()), FILE_FILTER)
        return path or None

    # ------------------------------------------------------------------ CAD colours
    def first_materials(self, scene) -> tuple[dict, list[str]]:
        """Worker job (the session's load): part -> library material, and one line per part.

        A material that cannot be read must not stop the CAD file from opening: then the
        parts keep the render's material and the one line says why.
        """
        try:
            choices = cad_materials.first_choices(scene.parts, self.library)
        except Exception as exc:  # a broken library file: the file opens all the same
            log.warning("CAD colours not matched: %s", exc)
            return {}, [f"CAD colours not matched: {type(exc).__name__}: {exc}"]
        self.choices = choices  # read on the GUI thread once the load's result is delivered
        return cad_materials.material_map(choices), [c.line() for c in choices]

    def show_assignment(self, lines) -> None:
        self.assignment.setText("First materials from the CAD file:\n" + "\n".join(lines) if lines else "")

    def disconnect_model(self) -> None:
        for events in self._models:
            events.disconnect(self._changed)
        self.library.changed.disconnect(self._changed)
        self._spec_timer.stop()
        self.jobs.close()


def _step(entry) -> str:
    if entry.grid.startswith(ADAPTIVE):
        return "adaptive grid"
    return "analytic" if entry.grid_step_deg is None else f"grid {entry.grid_step_deg:g}°"


class WindowHooks(QObject):
    """Main-window events the library handles: material drops on the viewport, the close."""

    def __init__(self, window, panel: QtLibrary):
        super().__init__(window)
        self.window, self.panel = window, panel
        window.installEventFilter(self)

    def eventFilter(self, obj, event):
        kind = event.type()
        if kind == QEvent.Close and self.panel is not None:
            self.panel.disconnect_model()
            self.panel = None
        elif kind in (QEvent.DragEnter, QEvent.DragMove, QEvent.Drop):
            name = dropped_material(event.mimeData())
            if name is None:
                return False  # files: the window's own drop handling
            part = self._part_under(event.position().toPoint())
            if kind != QEvent.Drop or part is None:
                event.setAccepted(kind == QEvent.DragEnter or part is not None)
                return True
            self.assign(part, name)
            event.acceptProposedAction()
            return True
        return False

    def _part_under(self, window_pos) -> str | None:
        viewport = self.window.viewport
        pos = viewport.mapFrom(self.window, window_pos)
        if not viewport.rect().contains(pos):
            return None
        ratio = viewport.plotter.interactor.devicePixelRatioF()
        return viewport.part_at(int(pos.x() * ratio), int(pos.y() * ratio))

    def assign(self, part: str, name: str) -> None:
        self.window.session.state.scene.set_material(part, name)
        self.window.status.showMessage(f"part {part} ← '{self.panel.library.display_name(name)}'", 5000)

    def pick(self, x: int, y: int) -> None:
        """Ctrl+click: select the part under viewport pixel (x, y) in the scene tree."""
        part = self.window.viewport.part_at(x, y)
        if part is not None:
            self.window.scene_tree.select_part(part)
            self.window.dock("Scene").raise_()
        self.window.status.showMessage(f"picked part {part}" if part else "no part there", 5000)


def _show_assignment(window, panel: QtLibrary) -> None:
    lines = window.session.first_material_lines
    panel.show_assignment(lines)
    tree = window.scene_tree
    for choice in panel.choices if lines else ():
        if choice.part in tree.model.parts:  # the part's row says why it wears its material
            tree.topLevelItem(list(tree.model.parts).index(choice.part)).setToolTip(0, choice.line())
            tree._combos[choice.part].setToolTip(choice.line())
    if lines:
        window.status.showMessage(f"{len(lines)} parts in library materials matching their CAD colours "
                                  "or names (see the Library dock)", 8000)


def install_library(window) -> QtLibrary:
    """Dock the library in ``window`` (tabbed with Lights, under the scene tree) and wire it.

    The main window needs this one line (before any other close watcher: the panel closes
    when the window's Close event reaches it); the panel finds the session, scene tree,
    viewport and status bar itself.
    """
    session = window.session
    library = MaterialLibrary()
    # cards in their own thread even in a synchronous window: a window waits for no swatch
    panel = QtLibrary(library, session.state, notifier=window.notifier)
    dock = QDockWidget("Library", window)
    dock.setObjectName("Library")
    dock.setWidget(panel)
    window.addDockWidget(Qt.LeftDockWidgetArea, dock)
    window.tabifyDockWidget(window.dock("Lights"), dock)
    window.dock("Lights").raise_()
    window._docks.append(dock)
    window.scene_tree.material_names = library.names
    library.changed.connect(window.scene_tree._sync)
    session.first_materials = panel.first_materials
    session.scene_loaded.connect(lambda _path: _show_assignment(window, panel))
    hooks = WindowHooks(window, panel)
    window.viewport.part_clicked.connect(hooks.pick)
    window.library_panel, window.library_hooks = panel, hooks
    return panel
