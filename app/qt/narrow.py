"""Controls that fit a narrow dock: a combo box as wide as a few characters, its popup as
wide as its longest entry.

A :class:`QComboBox` asks for the width of its longest item (a 30-character lamp name, a
material file path), which forces the dock to scroll sideways at 1280×800; here the box
asks for ``chars`` characters and elides, while the popup list shows every entry whole.
"""

from __future__ import annotations

from PySide6.QtCore import QEvent, QObject
from PySide6.QtWidgets import QComboBox

#: default width of a narrowed combo box, in characters
COMBO_CHARS = 10
#: room for the popup's scroll bar and frame (px)
POPUP_MARGIN = 28


class _PopupWidth(QObject):
    """Widens the popup to its longest entry each time it opens (the entries may change)."""

    def eventFilter(self, view, event):
        if event.type() == QEvent.Show:
            width = view.sizeHintForColumn(0) + POPUP_MARGIN
            view.setMinimumWidth(width)
            _keep_on_screen(view.window(), width)
        return False


def _keep_on_screen(popup, width: int) -> None:
    """Widen the popup (Qt placed it combo-wide) and keep it inside the screen: the docks sit
    at the screen's right edge."""
    geometry = popup.geometry()
    geometry.setWidth(max(geometry.width(), width))
    screen = popup.screen().availableGeometry()
    if geometry.right() > screen.right():
        geometry.moveRight(screen.right())
    popup.setGeometry(geometry)


def narrow_combo(combo: QComboBox, chars: int = COMBO_CHARS) -> QComboBox:
    """Make ``combo`` ask for ``chars`` characters of width and open a popup wide enough."""
    combo.setSizeAdjustPolicy(QComboBox.AdjustToMinimumContentsLengthWithIcon)
    combo.setMinimumContentsLength(chars)
    watcher = _PopupWidth(combo)
    combo.view().installEventFilter(watcher)
    return combo
