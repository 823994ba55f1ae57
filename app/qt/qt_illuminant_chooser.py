"""The illuminant chooser: a combo box grouped by family, with a type-to-search completer.

The ~110 registry names (``spectral.illuminant_names()``) were one flat popup. Here the
popup lists them under bold, unselectable family headers
(:func:`app.core.illuminant_families.illuminant_families`), and typing in the box pops up
every name or family containing the typed text ("led", "fluor", "D6"). It stays a plain
editable :class:`QComboBox`: ``activated``, ``findText`` and ``currentText`` mean what
they mean on any combo, and a name or SPD path typed in full is accepted on Enter.
"""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QFont, QStandardItem, QStandardItemModel
from PySide6.QtWidgets import QComboBox, QCompleter

import spectral
from app.core.illuminant_families import illuminant_families
from spectral.core.specs import IlluminantSpec

#: item data role: the text the completer searches (name and family)
SEARCH_ROLE = Qt.UserRole + 1


class _NameCompleter(QCompleter):
    """Searches name and family, but puts only the name into the box."""

    def pathFromIndex(self, index) -> str:  # noqa: N802 (Qt's name)
        return index.data(Qt.DisplayRole)


class QtIlluminantChooser(QComboBox):
    """Illuminants by family; :attr:`chosen` carries the name or path the user picked."""

    chosen = Signal(str)

    def __init__(self, parent=None, names=None):
        super().__init__(parent)
        self.names = list(names if names is not None else spectral.illuminant_names())
        self.imported: list[str] = []
        self.setEditable(True)
        self.setInsertPolicy(QComboBox.NoInsert)
        self.setMaxVisibleItems(24)
        self.setToolTip("The illuminant: pick from the list (grouped by family) or type to search "
                        "names and families; a file path or blackbody:<K> / D:<K> also works")
        self.lineEdit().setPlaceholderText("type to search…")
        self.search = _NameCompleter(self)
        self.search.setCaseSensitivity(Qt.CaseInsensitive)
        self.search.setFilterMode(Qt.MatchContains)
        self.search.setCompletionRole(SEARCH_ROLE)
        self.search.setMaxVisibleItems(16)
        self.setCompleter(self.search)
        self.search.popup()  # made now, with the window: Qt would make it on first use
        self._fill()
        self.activated.connect(self._activated)
        self.search.activated[str].connect(self.chosen.emit)
        self.lineEdit().editingFinished.connect(self._typed)

    # ------------------------------------------------------------------ contents
    def families(self) -> dict[str, list[str]]:
        return illuminant_families(self.names, self.imported)

    def _fill(self) -> None:
        model, flat = QStandardItemModel(self), QStandardItemModel(self)
        bold = QFont(self.font())
        bold.setBold(True)
        for family, members in self.families().items():
            header = QStandardItem(family)
            header.setFlags(Qt.NoItemFlags)  # a heading: not selectable, skipped by the keys
            header.setFont(bold)
            model.appendRow(header)
            for name in members:
                item = QStandardItem(name)
                item.setData(name, Qt.UserRole)
                item.setToolTip(family)
                model.appendRow(item)
                found = QStandardItem(name)
                found.setData(f"{name} — {family}", SEARCH_ROLE)
                flat.appendRow(found)
        text = self.currentText()
        self.setModel(model)
        self.search.setModel(flat)
        self.setEditText(text)

    def show_spec(self, spec: str) -> None:
        """Show ``spec`` (the model's illuminant); an SPD file joins the imported family."""
        if spec not in self.names and spec not in self.imported and _is_file(spec):
            self.imported.append(spec)
            self._fill()
        i = self.findData(spec, Qt.UserRole)
        if i >= 0:
            self.setCurrentIndex(i)
        self.setEditText(spec)

    # ------------------------------------------------------------------ user -> signal
    def _activated(self, _index: int) -> None:
        # the box's text, not the index's: on an editable combo they can differ (setCurrentText)
        text = self.currentText().strip()
        if text and text not in self.families():
            self.chosen.emit(text)

    def _typed(self) -> None:
        text = self.currentText().strip()
        if text and not self.search.popup().isVisible():
            self.chosen.emit(text)


def _is_file(spec: str) -> bool:
    try:
        return IlluminantSpec(spec).kind == "file"
    except ValueError:
        return False
