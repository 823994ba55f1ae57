"""The Help menu: keyboard shortcuts, the documentation, About SpectraCAD.

The shortcuts dialog lists the window's actions as they are (every menu, walked at the
time it opens), so an action another part of the app adds appears with its shortcut and
nothing is written twice. The documentation opens through :class:`QDesktopServices`
(which the desktop hands to the user's viewer; tests install a URL handler for ``file``).
"""

from __future__ import annotations

from html import escape

from PySide6.QtCore import QUrl
from PySide6.QtGui import QAction, QDesktopServices, QKeySequence
from PySide6.QtWidgets import (
    QDialog,
    QDialogButtonBox,
    QDockWidget,
    QHeaderView,
    QLineEdit,
    QMessageBox,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
)

from app.core import about

#: what the mouse does in the viewport (not actions, so not in any menu)
MOUSE = (("Viewport", "Orbit", "left drag"), ("Viewport", "Pan", "Shift + left drag, or middle drag"),
         ("Viewport", "Zoom", "wheel, or right drag"), ("Viewport", "Probe a pixel", "left click"))


#: what each action of the ACTIONS table does (status bar and tooltip), by method name
ACTION_TIPS = {
    "open_dialog": "Open a CAD file (STEP, IGES, BREP) or a cadquery script",
    "export_dialog": "Save the current view: {label}",
    "close": "Close SpectraCAD",
    "session_files.save": "Save the session (part, materials, lights, view) to its file",
    "session_files.save_as": "Save the session to a new file",
    "history.undo": "Undo the last change",
    "history.redo": "Redo the change just undone",
    "bookmarks.add": "Remember this view under a name (Ctrl+1..9 go back to the first nine)",
    "standard_view": "Look at the whole part from {arg}",
    "fit_view": "Frame the whole part again, keeping the direction you look from",
    "show_output": "Show the image in a window of its own, for a second display or a projector",
    "show_shortcuts": "List every action and its keyboard shortcut",
    "open_documentation": "Open SpectraCAD's documentation (README and docs/) in your viewer",
    "show_about": "SpectraCAD's version, and the bundled data with their licences",
}


def finish_menus(window) -> None:
    """After every module has added its menus: Help goes last, every action gets a status tip."""
    bar = window.menuBar()
    for action in bar.actions():
        if _plain(action.text()) == "Help":
            bar.removeAction(action)
            bar.addAction(action)
    describe_actions(window)


def describe_actions(window) -> None:
    """Give every menu action of ``window`` a status tip: the ACTIONS table's from
    :data:`ACTION_TIPS`, a dock's toggle ("Show or hide the Lights panel")."""
    for (method, arg), action in window.actions_by_name.items():
        tip = ACTION_TIPS.get(method)
        if tip:
            side = "above a corner (isometric)" if arg == "iso" else f"the {arg}"
            text = tip.format(arg=side, label=_plain(action.text()))
            action.setStatusTip(text)
            action.setToolTip(text)
    for dock in window.findChildren(QDockWidget):
        toggle = dock.toggleViewAction()
        if not toggle.statusTip():
            toggle.setStatusTip(f"Show or hide the {dock.windowTitle()} panel")


def action_rows(window) -> list[tuple[str, str, str]]:
    """(menu path, action, shortcut) for every action in ``window``'s menus, in menu order."""
    rows: list[tuple[str, str, str]] = []
    for top in window.menuBar().actions():
        if top.menu() is not None:
            _walk(top.menu(), _plain(top.text()), rows)
    return rows


def _walk(menu, path: str, rows: list) -> None:
    for action in menu.actions():
        if action.isSeparator() or not action.text():
            continue
        if action.menu() is not None:
            _walk(action.menu(), f"{path} ▸ {_plain(action.text())}", rows)
        else:
            rows.append((path, _plain(action.text()), shortcut_text(action)))


def shortcut_text(action: QAction) -> str:
    """The action's shortcuts as the user types them ("Ctrl+O"), "" when it has none."""
    return ", ".join(k.toString(QKeySequence.NativeText) for k in action.shortcuts() if not k.isEmpty())


def _plain(text: str) -> str:
    return text.replace("&&", "\0").replace("&", "").replace("\0", "&").rstrip("…").strip()


class QtShortcutsDialog(QDialog):
    """A filterable table of every action and its shortcut, plus the viewport's mouse gestures."""

    def __init__(self, window):
        super().__init__(window)
        self.setWindowTitle("SpectraCAD — Keyboard shortcuts")
        self.filter = QLineEdit(placeholderText="Type to filter…")
        self.filter.setToolTip("Show only the actions whose menu, name or shortcut contains this text")
        self.filter.setClearButtonEnabled(True)
        self.table = QTableWidget(0, 3)
        self.table.setHorizontalHeaderLabels(["Menu", "Action", "Shortcut"])
        self.table.verticalHeader().hide()
        self.table.setEditTriggers(QTableWidget.NoEditTriggers)
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeToContents)
        self.table.horizontalHeader().setStretchLastSection(True)
        buttons = QDialogButtonBox(QDialogButtonBox.Close)
        buttons.rejected.connect(self.reject)
        box = QVBoxLayout(self)
        for w in (self.filter, self.table, buttons):
            box.addWidget(w)
        self.rows = action_rows(window) + list(MOUSE)
        self._fill()
        self.filter.textChanged.connect(self._apply_filter)
        self.resize(560, 520)

    def _fill(self) -> None:
        self.table.setRowCount(len(self.rows))
        for r, row in enumerate(self.rows):
            for c, text in enumerate(row):
                self.table.setItem(r, c, QTableWidgetItem(text))

    def _apply_filter(self, text: str) -> None:
        needle = text.casefold()
        for r, row in enumerate(self.rows):
            self.table.setRowHidden(r, bool(needle) and not any(needle in t.casefold() for t in row))


def show_shortcuts(window) -> QtShortcutsDialog:
    """Open (non-modal, one per window) the shortcuts dialog, refreshed from the actions."""
    old = getattr(window, "shortcuts_dialog", None)
    if old is not None:
        old.close()
        old.deleteLater()
    window.shortcuts_dialog = QtShortcutsDialog(window)
    window.shortcuts_dialog.show()
    return window.shortcuts_dialog


def about_html() -> str:
    """The About text: version, what the program is, the bundled data and its licences."""
    rows = "".join(f"<tr><td>{escape(d.name)}</td><td>{escape(d.licence)}</td></tr>"
                   for d in about.bundled_data())
    return (f"<h3>SpectraCAD {escape(about.version())}</h3>"
            "<p>CAD parts in the colour and gloss of measured materials, under any light.</p>"
            f"<p>Bundled data and their licences:</p><table cellspacing='4'>{rows}</table>")


def show_about(window) -> QMessageBox:
    box = getattr(window, "about_box", None)
    if box is None:
        box = window.about_box = QMessageBox(QMessageBox.Information, "About SpectraCAD", "",
                                             QMessageBox.Close, window)
        box.setModal(False)
    box.setText(about_html())
    box.show()
    return box


def open_documentation(notifier, root=about.ROOT) -> bool:
    """Open the README (docs/ sits beside it) in the desktop's viewer; False, said, if absent."""
    path = about.documentation_path(root)
    if path is None:
        notifier.notify("warning", "Documentation",
                        f"The documentation (README.md) is not installed here ({root}).")
        return False
    if not QDesktopServices.openUrl(QUrl.fromLocalFile(str(path))):
        notifier.notify("warning", "Documentation", f"No program on this desktop opens {path}.")
        return False
    return True


def close_dialogs(window) -> None:
    """Close the Help dialogs ``window`` opened (its close)."""
    for name in ("shortcuts_dialog", "about_box"):
        dialog = getattr(window, name, None)
        if dialog is not None:
            dialog.close()
