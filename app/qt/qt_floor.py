"""Floor controls: a grey floor under the part, and its reflectance.

Binds to :class:`app.core.state.SceneModel`: the check box sets ``floor`` (a ray cast: the
floor is a part), the spin box ``floor_albedo`` (a re-shade). Booths switch the floor on.
"""

from __future__ import annotations

from PySide6.QtWidgets import QCheckBox, QDoubleSpinBox, QFormLayout, QHBoxLayout, QLabel, QWidget

from app.core.settings import knob_doc
from app.qt.signals import signals_blocked


class QtFloor(QWidget):
    """"Floor" check box and the albedo box (0..1)."""

    def __init__(self, model, parent=None):
        super().__init__(parent)
        self.model = model
        self.floor = QCheckBox("Floor")
        self.floor.setToolTip(knob_doc("scene", "floor").capitalize())
        self.albedo = QDoubleSpinBox(minimum=0.0, maximum=1.0, singleStep=0.05, decimals=2,
                                     keyboardTracking=False)
        self.albedo.setToolTip(knob_doc("scene", "floor_albedo").capitalize() + " (0..1)")
        albedo = QHBoxLayout()
        albedo.addWidget(QLabel("Albedo"))
        albedo.addWidget(self.albedo, 1)
        form = QFormLayout(self)  # as the booth's rows above it: the check box in the label column
        form.setContentsMargins(form.contentsMargins().left(), 0, form.contentsMargins().right(), 0)
        form.addRow(self.floor, albedo)
        self.floor.toggled.connect(lambda on: setattr(self.model, "floor", bool(on)))
        self.albedo.valueChanged.connect(lambda v: setattr(self.model, "floor_albedo", float(v)))
        model.events.floor.connect(self._sync)
        model.events.floor_albedo.connect(self._sync)
        self._sync()

    def _sync(self, *_) -> None:
        with signals_blocked(self.floor, self.albedo):
            self.floor.setChecked(self.model.floor)
            self.albedo.setValue(self.model.floor_albedo)
        self.albedo.setEnabled(self.model.floor)

    def disconnect_model(self) -> None:
        self.model.events.floor.disconnect(self._sync)
        self.model.events.floor_albedo.disconnect(self._sync)
