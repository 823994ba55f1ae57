"""Scene tree dock: the parts, a visibility check box and a material combo per part.

Binds to :class:`app.core.state.SceneModel`: a check box or combo sets one model value; the
tree rebuilds from the model (inside a signal blocker) when parts or materials change.
Materials are the bundled library (``spectral.material_names()``) plus material files
the user loaded ("Load material file…"). A material dragged from the library
(:mod:`app.qt.qt_library`) onto a part's row assigns it; the wheel over a combo that has
not been clicked scrolls the tree instead of changing the material.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import QApplication, QComboBox, QFileDialog, QTreeWidget, QTreeWidgetItem

import spectral
from app.core import import_checks
from app.qt.qt_library import dropped_material

LOAD_ITEM = "Load material file…"


class PartCombo(QComboBox):
    """A material combo the mouse wheel changes only once it has focus (clicked or tabbed to).

    An unfocused combo hands the wheel event to the tree's viewport (its parent), which
    scrolls: scrolling a long part list never changes the material of the part under the
    pointer. (Handed on explicitly: Qt does not pass an ignored synthetic wheel event up.)
    """

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setFocusPolicy(Qt.StrongFocus)  # the wheel gives no focus

    def wheelEvent(self, event):
        if self.hasFocus() or self.parentWidget() is None:
            super().wheelEvent(event)
        else:
            QApplication.sendEvent(self.parentWidget(), event)


class QtSceneTree(QTreeWidget):
    """Parts of the open file; columns: part (check = visible), material."""

    material_file_requested = Signal(str)  # part

    def __init__(self, model, parent=None, *, pick_file=None):
        super().__init__(parent)
        self.model = model
        self.pick_file = pick_file or self._dialog
        #: check_import(kind, value, apply, part=, rejected=): the session's replaces this default
        self.check_import = self._check_now
        self.rejection = ""  # the default check's last refusal (the session's goes to the notifier)
        self.extra_materials: list[str] = []
        self.material_names = spectral.material_names  # the library panel offers its own list
        self.setHeaderLabels(["Part", "Material"])
        self.setColumnWidth(0, 130)
        self.setRootIsDecorated(False)
        self.setAcceptDrops(True)
        self.setDragDropMode(QTreeWidget.DropOnly)
        self.itemChanged.connect(self._item_changed)
        model.events.parts.connect(self._rebuild)
        model.events.material_map.connect(self._sync)
        model.events.material.connect(self._sync)
        model.events.hidden_parts.connect(self._sync)
        self._combos: dict[str, QComboBox] = {}
        self._rebuild()

    def materials(self) -> list[str]:
        return list(dict.fromkeys([*self.material_names(), *self.extra_materials]))

    def _rebuild(self, *_):
        self.blockSignals(True)
        self.clear()
        self._combos = {}
        for part in self.model.parts:
            item = QTreeWidgetItem(self, [part])
            item.setFlags(item.flags() | Qt.ItemIsUserCheckable)
            combo = PartCombo()
            combo.currentTextChanged.connect(lambda text, p=part: self._combo_changed(p, text))
            self.setItemWidget(item, 1, combo)
            self._combos[part] = combo
        self.blockSignals(False)
        self._sync()

    def _sync(self, *_):
        """Model -> widgets, with the widgets' signals blocked."""
        self.blockSignals(True)
        for i, part in enumerate(self.model.parts):
            item = self.topLevelItem(i)
            item.setCheckState(0, Qt.Unchecked if part in self.model.hidden_parts else Qt.Checked)
            combo = self._combos[part]
            combo.blockSignals(True)
            current = self.model.material_of(part)
            if current not in self.materials():
                self.extra_materials.append(current)
            combo.clear()
            combo.addItems(self.materials() + [LOAD_ITEM])
            combo.setCurrentText(current)
            combo.blockSignals(False)
        self.blockSignals(False)

    def _item_changed(self, item, column):
        if column == 0:
            self.model.set_visible(item.text(0), item.checkState(0) == Qt.Checked)

    def _combo_changed(self, part: str, text: str):
        if text != LOAD_ITEM:
            self.model.set_material(part, text)
            return
        path = self.pick_file()
        if path:  # a material file is read before the part takes it; a bad one leaves the previous
            self.check_import("material", str(path), lambda value: self._loaded(part, value),
                              part=part, rejected=self._sync)
        else:
            self._sync()

    def _loaded(self, part: str, path: str) -> None:
        if path not in self.extra_materials:
            self.extra_materials.append(path)
        self.model.set_material(part, path)
        self._sync()  # the combo shows the file even when the part had it already

    def _check_now(self, kind: str, value, apply, *, rejected=None, **_context) -> None:
        refuse = lambda text: setattr(self, "rejection", text)  # noqa: E731
        if not import_checks.apply_if_valid(kind, value, apply, refuse):
            (rejected or self._sync)()

    def _dialog(self) -> str | None:
        path, _ = QFileDialog.getOpenFileName(self, "Load material", str(Path.home()),
                                              "Material (*.h5 *.hdf5 *.json)")
        return path or None

    def set_material(self, part: str, material: str) -> None:
        """What choosing ``material`` in the part's combo does (tests, scripting)."""
        self._combos[part].setCurrentText(material)

    def select_part(self, part: str) -> None:
        """Make ``part``'s row the current one (a part picked in the viewport)."""
        if part in self.model.parts:
            item = self.topLevelItem(list(self.model.parts).index(part))
            self.setCurrentItem(item)
            self.scrollToItem(item)

    def part_at(self, pos) -> str | None:
        """The part of the row at viewport position ``pos``, or None."""
        item = self.itemAt(pos)
        return None if item is None else item.text(0)

    # a material dragged from the library: accepted over a part's row, assigned on drop
    def dragEnterEvent(self, event):
        self._accept_material(event)

    def dragMoveEvent(self, event):
        self._accept_material(event)

    def dropEvent(self, event):
        name, part = self._accept_material(event)
        if name and part:
            self.model.set_material(part, name)

    def _accept_material(self, event) -> tuple[str | None, str | None]:
        name, part = dropped_material(event.mimeData()), self.part_at(event.position().toPoint())
        if name and (part or event.type() == event.Type.DragEnter):
            event.acceptProposedAction()
        else:
            event.ignore()
        return name, part

    def closeEvent(self, event):
        self.disconnect_model()
        super().closeEvent(event)

    def disconnect_model(self):
        for sig, slot in ((self.model.events.parts, self._rebuild),
                          (self.model.events.material_map, self._sync),
                          (self.model.events.material, self._sync),
                          (self.model.events.hidden_parts, self._sync)):
            sig.disconnect(slot)
