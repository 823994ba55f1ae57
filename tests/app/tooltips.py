"""Which controls of a window lack a tooltip (a helper of test_gui_basics)."""

from __future__ import annotations

from PySide6.QtWidgets import (
    QAbstractButton,
    QAbstractSpinBox,
    QComboBox,
    QDockWidget,
    QLineEdit,
    QSlider,
    QTabBar,
    QWidget,
)

#: widgets with an action or input role: each must say what it does
CONTROLS = (QAbstractButton, QComboBox, QSlider, QAbstractSpinBox, QLineEdit)
#: Qt's own parts of composite widgets (dock title buttons, a line edit's clear button, ...)
QT_INTERNALS = ("QDockWidgetTitleButton", "QLineEditIconButton", "QToolBarExtension",
                "QMenuBarExtension", "QTabBarButton", "QtPrivate", "QCalendarWidget")


def _internal(widget) -> bool:
    parent = widget.parentWidget()
    return (type(widget).__name__ in QT_INTERNALS or widget.metaObject().className() in QT_INTERNALS
            or widget.objectName().startswith("qt_")
            or isinstance(parent, QTabBar)  # its scroll arrows
            or (isinstance(widget, QLineEdit) and isinstance(parent, (QComboBox, QAbstractSpinBox))))


def _described(widget) -> bool:
    return bool(widget.toolTip().strip() or widget.statusTip().strip())


def controls_without_tips(window) -> list[str]:
    """'Class text (parent chain)' of every control of ``window``'s own widgets and docks
    without a tooltip or status tip."""
    out = []
    for w in window.findChildren(QWidget):
        top = w.window()  # the window or a floating dock; dialogs are windows of their own
        if not isinstance(w, CONTROLS) or _internal(w) or not (top is window or isinstance(top, QDockWidget)):
            continue
        if not _described(w):
            out.append(f"{type(w).__name__} {_label(w)!r} in {_chain(w)}")
    return out


def actions_without_tips(window) -> list[str]:
    """Menu actions (every menu, walked) without a status tip."""
    out = []

    def walk(menu, path):
        for a in menu.actions():
            if a.isSeparator():
                continue
            if a.menu() is not None:
                walk(a.menu(), f"{path} ▸ {a.text()}")
            elif not a.statusTip().strip():
                out.append(f"{path} ▸ {a.text()}")

    for top in window.menuBar().actions():
        if top.menu() is not None:
            walk(top.menu(), top.text())
    return out


def _label(w) -> str:
    for name in ("text", "currentText", "placeholderText"):
        if hasattr(w, name):
            text = getattr(w, name)()
            if text:
                return text
    return w.objectName()


def _chain(w) -> str:
    names = []
    p = w.parentWidget()
    while p is not None and len(names) < 4:
        names.append(type(p).__name__ if not p.objectName() else f"{type(p).__name__}:{p.objectName()}")
        p = p.parentWidget()
    return " < ".join(names)
