"""Camera bookmarks: View ▸ Bookmarks adds the current view, lists the bookmarks to go to
(Ctrl+1..9) and deletes them.

The bookmarks live in ``state.bookmarks`` (:class:`app.core.bookmarks.BookmarkModel`): the
session file saves them and the undo history records their edits; this class only sets the
model from the menu and rebuilds the menu from the model. Going to one renders exactly
that camera (a camera move, not an undo step).
"""

from __future__ import annotations

from PySide6.QtCore import QObject
from PySide6.QtGui import QKeySequence
from PySide6.QtWidgets import QInputDialog, QLineEdit

from app.core import bookmarks as bm

#: bookmarks with a shortcut (Ctrl+1 .. Ctrl+9)
SHORTCUTS = 9


class QtBookmarks(QObject):
    """The bookmarks of one window, listed in a menu after the menu's own actions (Add …).

    Parameters
    ----------
    session : app.qt.qt_session.Session (its state, its viewport's camera, ``set_camera``).
    ask_name : callable(default name) -> name, "" when cancelled; default a text dialog.
    """

    def __init__(self, session, ask_name=None, parent=None):
        super().__init__(parent)
        self.session, self.model = session, session.state.bookmarks
        self.ask_name = ask_name or self._dialog
        self.menu = None
        self._fixed: list = []
        self._delete_menu = None
        self.model.events.marks.connect(self._rebuild)

    @property
    def bookmarks(self) -> tuple:
        return self.model.marks

    def attach(self, menu) -> None:
        """List the bookmarks in ``menu``, after the actions it has now (kept on rebuilds)."""
        self.menu, self._fixed = menu, list(menu.actions())
        self._rebuild()

    def add(self, name: str | None = None):
        """Bookmark the current camera under ``name`` (asked when None); None if cancelled."""
        if name is None:
            name = self.ask_name(bm.free_name(self.bookmarks))
        if not name or not name.strip():
            return None
        self.model.marks = bm.added(self.bookmarks, name.strip(), self.session.viewport.camera_spec())
        return next(m for m in self.bookmarks if m.name == name.strip())

    def go_to(self, index: int) -> None:
        """Render bookmark ``index``'s camera."""
        self.session.set_camera(self.bookmarks[index].camera)

    def delete(self, index: int) -> None:
        self.model.marks = bm.removed(self.bookmarks, index)

    def _dialog(self, default: str) -> str:
        parent = self.menu.parentWidget() if self.menu is not None else None
        text, ok = QInputDialog.getText(parent, "Add bookmark", "Name of the current view:",
                                        QLineEdit.Normal, default)
        return text if ok else ""

    def _rebuild(self, *_) -> None:
        if self.menu is None:
            return
        for action in self.menu.actions():
            if action not in self._fixed:
                self.menu.removeAction(action)
                if action.menu() is None:  # the Delete submenu's own action goes with it
                    action.deleteLater()
        if self._delete_menu is not None:
            self._delete_menu.deleteLater()
            self._delete_menu = None
        if not self.bookmarks:
            return
        self.menu.addSeparator()
        for i, mark in enumerate(self.bookmarks):
            action = self.menu.addAction(mark.name, lambda i=i: self.go_to(i))
            if i < SHORTCUTS:
                action.setShortcut(QKeySequence(f"Ctrl+{i + 1}"))
        self._delete_menu = self.menu.addMenu("&Delete")
        for i, mark in enumerate(self.bookmarks):
            self._delete_menu.addAction(mark.name, lambda i=i: self.delete(i))

    def close(self) -> None:
        self.model.events.marks.disconnect(self._rebuild)
