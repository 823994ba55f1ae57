"""File ▸ Save Session / Save Session As / Open of ``.scsession`` files, autosave and crash recovery.

A session file (:mod:`app.core.session_file`) is the window's whole review: the render
settings set by hand (auto quality's changes are chosen again), the auto-quality mode and
target and the camera bookmarks. Opening one loads its CAD file with its settings, then
sets the bookmarks and quality and starts a new undo history.

Autosave: ``autosave_s`` seconds (QSettings, default :data:`AUTOSAVE_S`) after a change
(a model, a camera move, a bookmark) the session is written to the recovery file, beside
the window's QSettings file (the user's config folder, a test's temporary folder). A
clean exit removes it and notes the time;
:meth:`QtSessionFiles.offer_recovery` (called on start) offers to restore a recovery file
newer than the last clean exit, which a crash leaves behind.
"""

from __future__ import annotations

import time
from pathlib import Path

from PySide6.QtCore import QObject, QTimer

from app.core import session_file as sf

#: seconds after a change before the autosave
AUTOSAVE_S = 30.0
SUFFIX = sf.SUFFIX
RECOVERY_NAME = "recovery" + SUFFIX
SESSION_FILTER = f"SpectraCAD sessions (*{sf.SUFFIX})"


def is_session(path) -> bool:
    return Path(str(path)).suffix.lower() == sf.SUFFIX


class QtSessionFiles(QObject):
    """Session files of ``window`` (a QtMainWindow: its session, notifier, QSettings, history,
    ``_choose_file`` and ``_ask``, ``add_recent``); see the module docstring."""

    def __init__(self, window, history):
        super().__init__(window)
        self.window, self.history = window, history
        self.session, self.state = window.session, window.session.state
        self.path: Path | None = None  # the session file Save writes to
        self.recovery_path = Path(window.qsettings.fileName()).absolute().parent / RECOVERY_NAME
        self._opening: tuple[Path | None, sf.SessionDoc] | None = None
        autosave_s = float(window.qsettings.value("autosave_s", AUTOSAVE_S))  # the user's choice
        self._timer = QTimer(self, singleShot=True, interval=int(autosave_s * 1000))
        self._timer.timeout.connect(self.autosave)
        st = self.state
        self._sources = [(m.events, self._changed) for m in st.render_models]
        self._sources += [(st.quality.events.mode, self._changed),
                          (st.quality.events.target_de, self._changed),
                          (st.bookmarks.events.marks, self._changed),
                          (self.session.viewport.camera_rested, self._changed),
                          (self.session.scene_loaded, self._loaded)]
        for signal, slot in self._sources:
            signal.connect(slot)

    # ------------------------------------------------------------------ the document
    def document(self) -> sf.SessionDoc:
        q = self.state.quality
        return sf.SessionDoc(self.state.base_settings(), q.mode, q.target_de, self.state.bookmarks.marks)

    def _has_part(self) -> bool:
        return bool(self.state.scene.part)

    # ------------------------------------------------------------------ save
    def save(self) -> bool:
        """Save to the current session file (asked for the first time); False if cancelled."""
        return self.write(self.path) if self.path is not None else self.save_as()

    def save_as(self) -> bool:
        if not self._has_part():
            self.window.notifier.error("Save session", "nothing to save: open a CAD file first")
            return False
        name = str(self.path or Path(self.state.scene.part).with_suffix(sf.SUFFIX).name)
        path = self.window._choose_file("save", "Save session", name, SESSION_FILTER)
        if not path:
            return False
        return self.write(path if is_session(path) else path + sf.SUFFIX)

    def write(self, path) -> bool:
        """Write the session to ``path``; it becomes the file Save writes to."""
        try:
            self.path = sf.save_session(self.document(), path)
        except OSError as exc:
            self.window.notifier.error("Save session", exc)
            return False
        self.window.add_recent(str(self.path))
        self.window.setWindowTitle(f"SpectraCAD — {self.path.name}")
        return True

    # ------------------------------------------------------------------ open
    def open(self, path, *, keep_path: bool = True) -> bool:
        """Open session ``path`` (a CAD file: that file alone): False (the notifier says why) if
        it is invalid or its part is missing; missing material files are warned about and
        replaced by the default."""
        self._opening = None  # a session whose part failed to load is forgotten
        if not is_session(path):
            return self.session.open_file(path)
        try:
            doc, missing = sf.load_session(path)
        except sf.SessionError as exc:
            self.window.notifier.error(f"Open {Path(path).name}", str(exc))
            return False
        part = doc.settings.scene.part
        if not part or not Path(part).is_file():
            self.window.notifier.error(f"Open {Path(path).name}", "\n".join(missing) or
                                       f"{path}: settings.scene.part: no CAD file")
            return False
        if missing:
            self.window.notifier.notify("warning", f"Opened {Path(path).name} without", "\n".join(missing))
        self._opening = (Path(path).absolute() if keep_path else None, doc)
        if not self.session.open_file(part, settings=doc.settings):
            self._opening = None
            return False
        return True

    def _loaded(self, cad_path: str) -> None:
        """The part is open: set what the settings do not hold, then a new history starts."""
        opening, self._opening = self._opening, None
        if opening is None or opening[1].settings.scene.part != cad_path:
            self.path = None  # a CAD file opened on its own
            return
        self.path, doc = opening
        self.state.quality.target_de, self.state.quality.mode = doc.target_de, doc.quality_mode
        self.state.bookmarks.marks = doc.bookmarks
        self.history.reset()
        if self.path is not None:
            self.window.add_recent(str(self.path))
            self.window.setWindowTitle(f"SpectraCAD — {self.path.name}")

    # ------------------------------------------------------------------ autosave, recovery
    def _changed(self, *_) -> None:
        if not self._timer.isActive():  # every autosave_s while changes go on, not only after them
            self._timer.start()

    def autosave(self) -> Path | None:
        """Write the recovery file now (nothing before a part is open)."""
        self._timer.stop()
        if not self._has_part():
            return None
        try:
            return sf.save_session(self.document(), self.recovery_path)
        except OSError as exc:
            self.window.notifier.error("Autosave", exc)
            return None

    def recovery_available(self) -> bool:
        """A recovery file newer than the last clean exit exists (a crash left it)."""
        if not self.recovery_path.is_file():
            return False
        clean_exit = float(self.window.qsettings.value("clean_exit", 0.0) or 0.0)
        return self.recovery_path.stat().st_mtime > clean_exit

    def offer_recovery(self) -> bool:
        """Ask whether to restore the recovery file, and open it if so; True if restoring."""
        if not self.recovery_available():
            return False
        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(self.recovery_path.stat().st_mtime))
        if not self.window._ask("Restore the last session?",
                                f"SpectraCAD did not close cleanly; a session was saved at {when}.\n"
                                "Restore it?"):
            return False
        return self.open(self.recovery_path, keep_path=False)  # Save asks for a name

    def close(self) -> None:
        """A clean exit: no recovery file, and the time noted."""
        self._timer.stop()
        for signal, slot in self._sources:
            signal.disconnect(slot)
        self.recovery_path.unlink(missing_ok=True)
        self.window.qsettings.setValue("clean_exit", time.time())


def install_session_tools(window) -> None:
    """Give ``window`` its undo history, bookmarks and session files (``window.history``,
    ``window.bookmarks``, ``window.session_files``), bound to the Edit and View ▸ Bookmarks
    entries of its action table; after its own slots, so a session's title and recent entry win."""
    from app.qt.qt_bookmarks import QtBookmarks
    from app.qt.qt_history import QtHistory

    window.history = QtHistory(window.session, parent=window)
    window.bookmarks = QtBookmarks(window.session, parent=window)
    window.session_files = QtSessionFiles(window, window.history)
    actions = window.actions_by_name
    window.history.bind(actions[("history.undo", None)], actions[("history.redo", None)])
    window.bookmarks.attach(window.menus["&View/&Bookmarks"])


def close_session_tools(window) -> None:
    window.session_files.close()
    window.bookmarks.close()
    window.history.close()
