"""Errors and warnings reach the user here: a non-modal dialog, and the app keeps running.

Every worker error and every load warning goes through :meth:`QtNotifier.notify`, the
one choke point; ``messages`` keeps them (level, title, text) for the log and for tests.
"""

from __future__ import annotations

import logging

from PySide6.QtCore import QObject, Signal
from PySide6.QtWidgets import QMessageBox

from app.core.messages import user_text

log = logging.getLogger(__name__)

_ICONS = {"error": QMessageBox.Critical, "warning": QMessageBox.Warning, "info": QMessageBox.Information}


class QtNotifier(QObject):
    """Show messages without blocking the event loop (``show``, never ``exec``)."""

    notified = Signal(str, str, str)  # level, title, text

    def __init__(self, parent_widget=None, *, dialogs: bool = True):
        super().__init__(parent_widget)
        self._parent = parent_widget
        self.dialogs = dialogs
        self.messages: list[tuple[str, str, str]] = []
        self._box: QMessageBox | None = None

    @property
    def box(self) -> QMessageBox | None:
        """The message box of the last dialog shown (one, reused), or None before the first."""
        return self._box

    def notify(self, level: str, title: str, text: str) -> None:
        self.messages.append((level, title, text))
        getattr(log, "error" if level == "error" else "warning")("%s: %s", title, text)
        if self.dialogs:
            self._show(level, title, text)
        self.notified.emit(level, title, text)

    def error(self, title: str, exc: BaseException | str) -> None:
        """Show ``exc`` in the user's words (:func:`app.core.messages.user_text`); the log gets
        its class and traceback."""
        if not isinstance(exc, str):
            log.debug("%s: %s", title, type(exc).__name__, exc_info=exc)
        self.notify("error", title, user_text(exc))

    def _show(self, level: str, title: str, text: str) -> None:
        if self._box is None:
            self._box = QMessageBox(self._parent)
            self._box.setModal(False)
        self._box.setIcon(_ICONS.get(level, QMessageBox.Information))
        self._box.setWindowTitle(f"SpectraCAD — {title}")
        self._box.setText(text)
        self._box.show()

    def close(self) -> None:
        if self._box is not None:
            self._box.close()
            self._box.deleteLater()
            self._box = None
