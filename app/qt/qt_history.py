"""Undo/redo of the model changes: :class:`app.core.history.History` behind a QUndoStack.

Every change of the models set by hand (scene, lights, spectral, display, render quality,
the auto-quality mode and target, the camera bookmarks) is recorded once the event loop is back (so one action
that sets several models, a booth say, is one step); the camera, auto quality's changes and
the changes undo/redo make themselves are never recorded. Opening a file starts a new history.
"""

from __future__ import annotations

from PySide6.QtCore import QObject, QTimer
from PySide6.QtGui import QUndoCommand, QUndoStack

from app.core.history import LIMIT, History, snapshot


class _Step(QUndoCommand):
    """One step of the history; the stack calls redo() on push, when the change is already made."""

    def __init__(self, owner: QtHistory, text: str):
        super().__init__(text)
        self._owner, self._done = owner, True

    def undo(self):
        self._owner.apply(self._owner.history.undo())
        self._done = False

    def redo(self):
        if not self._done:
            self._owner.apply(self._owner.history.redo())
            self._done = True


class QtHistory(QObject):
    """The window's undo stack over ``session.state`` (see the module docstring)."""

    def __init__(self, session, parent=None):
        super().__init__(parent)
        self.session, self.state = session, session.state
        self.history = History(self.snapshot())
        self.stack = QUndoStack(self)
        self.stack.setUndoLimit(LIMIT)
        self._applying = False
        self._pending = QTimer(self, singleShot=True, interval=0)
        self._pending.timeout.connect(self.flush)
        st = self.state
        self._sources = [(m.events, self._changed)
                         for m in (st.scene, st.lights, st.spectral, st.display, st.render_quality)]
        self._sources += [(st.quality.events.mode, self._changed),
                          (st.quality.events.target_de, self._changed),
                          (st.bookmarks.events.marks, self._changed),
                          (session.scene_loaded, self.reset)]
        for signal, slot in self._sources:
            signal.connect(slot)

    def snapshot(self):
        q = self.state.quality
        return snapshot(self.state.base_settings(), q.mode, q.target_de, self.state.bookmarks.marks)

    def _changed(self, *_) -> None:
        if not self._applying:
            self._pending.start()

    def flush(self) -> None:
        """Record the models' pending change now (undo and redo call it first)."""
        self._pending.stop()
        if self.history.record(self.snapshot()) == "new":
            self.stack.push(_Step(self, self.history.undo_text))

    def undo(self) -> None:
        self.flush()
        self.stack.undo()

    def redo(self) -> None:
        self.flush()
        self.stack.redo()

    def apply(self, snap) -> None:
        """Set the models to ``snap`` (the camera stays) without recording it."""
        self._applying = True
        try:
            self.session.apply_settings(snap.settings.with_(view=self.state.base_settings().view))
            self.state.quality.mode, self.state.quality.target_de = snap.quality_mode, snap.target_de
            self.state.bookmarks.marks = snap.bookmarks
        finally:
            self._applying = False

    def bind(self, undo_action, redo_action) -> None:
        """Keep Edit ▸ Undo / Redo enabled and labelled after the step they would undo / redo."""
        for action, can, text, word in (
                (undo_action, self.stack.canUndoChanged, self.stack.undoTextChanged, "&Undo"),
                (redo_action, self.stack.canRedoChanged, self.stack.redoTextChanged, "&Redo")):
            can.connect(action.setEnabled)
            text.connect(lambda t, a=action, w=word: a.setText(f"{w} {t}".strip()))
            action.setEnabled(False)

    def reset(self, *_) -> None:
        """A new origin (a file was opened): no step to undo or redo."""
        self._pending.stop()
        self.history.reset(self.snapshot())
        self.stack.clear()

    def close(self) -> None:
        self._pending.stop()
        for signal, slot in self._sources:
            signal.disconnect(slot)
        st = self.stack  # the window's actions go first when it is deleted: no label updates then
        for signal in (st.canUndoChanged, st.canRedoChanged, st.undoTextChanged, st.redoTextChanged):
            signal.disconnect()
