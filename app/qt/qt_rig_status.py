"""Device status (stage positions, filter, busy, limits) and manual control: home, jog,
filter select. Binds to :class:`app.core.rig_state.DeviceModel`; buttons emit requests that
the tab runs in its device worker, and the labels redraw from the model's status."""

from __future__ import annotations

from PySide6.QtCore import QSignalBlocker, Signal
from PySide6.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from rig.kinematics import AXES


class QtRigStatus(QWidget):
    """``home_requested()``, ``jog_requested(axis, degrees)``, ``filter_requested(slot)``,
    ``refresh_requested()``."""

    home_requested = Signal()
    jog_requested = Signal(str, float)
    filter_requested = Signal(int)
    refresh_requested = Signal()

    def __init__(self, model, parent=None, *, band_labels=()):
        super().__init__(parent)
        self.model = model
        self.position_labels = {axis: QLabel("—") for axis in AXES}
        self.filter_label = QLabel("—")
        self.busy_label = QLabel("")
        self.home_button = QPushButton("Home")
        self.refresh_button = QPushButton("Refresh")
        self.jog_axis = QComboBox()
        self.jog_axis.addItems(AXES)
        self.jog_step = QDoubleSpinBox(decimals=2, minimum=0.01, maximum=180.0, value=5.0,
                                       suffix=" °")
        self.jog_minus, self.jog_plus = QPushButton("−"), QPushButton("+")
        self.filter_slot = QSpinBox(minimum=1, maximum=model.n_slots)
        self.filter_button = QPushButton("Select filter")
        self.home_button.setToolTip("Move every axis to its home position")
        self.refresh_button.setToolTip("Read the devices' positions again")
        self.jog_axis.setToolTip("The axis the − and + buttons move")
        self.jog_step.setToolTip("How far one − or + moves the axis")
        self.jog_minus.setToolTip("Move the axis back by the step")
        self.jog_plus.setToolTip("Move the axis on by the step")
        self.filter_slot.setToolTip("Filter-wheel slot to select")
        self.filter_button.setToolTip("Turn the filter wheel to this slot")
        self.band_labels = tuple(band_labels)
        self._layout()
        self.home_button.clicked.connect(self.home_requested)
        self.refresh_button.clicked.connect(self.refresh_requested)
        self.jog_minus.clicked.connect(lambda: self._jog(-1.0))
        self.jog_plus.clicked.connect(lambda: self._jog(1.0))
        self.filter_button.clicked.connect(
            lambda: self.filter_requested.emit(self.filter_slot.value()))
        model.events.connect(self._sync)
        self._sync()

    def _layout(self) -> None:
        grid = QGridLayout()
        for row, axis in enumerate(AXES):
            grid.addWidget(QLabel(axis), row, 0)
            grid.addWidget(self.position_labels[axis], row, 1)
        form = QFormLayout()
        form.addRow("Filter", self.filter_label)
        form.addRow("State", self.busy_label)
        jog = QHBoxLayout()
        for w in (self.jog_axis, self.jog_step, self.jog_minus, self.jog_plus):
            jog.addWidget(w)
        filt = QHBoxLayout()
        filt.addWidget(self.filter_slot)
        filt.addWidget(self.filter_button)
        buttons = QHBoxLayout()
        buttons.addWidget(self.home_button)
        buttons.addWidget(self.refresh_button)
        box = QVBoxLayout(self)
        box.addLayout(grid)
        box.addLayout(form)
        box.addLayout(buttons)
        box.addLayout(jog)
        box.addLayout(filt)

    def _jog(self, sign: float) -> None:
        self.jog_requested.emit(self.jog_axis.currentText(), sign * self.jog_step.value())

    def slot_text(self, slot: int) -> str:
        if 1 <= slot <= len(self.band_labels):
            return f"{slot} ({self.band_labels[slot - 1]})"
        return str(slot)

    def _sync(self, *_args) -> None:
        m, st = self.model, self.model.status
        for axis, label in self.position_labels.items():
            label.setText("—" if st is None else f"{st.positions[axis]:+.3f}°")
        self.filter_label.setText("—" if st is None else self.slot_text(st.filter_slot))
        flags = [m.operation] if m.operation else []
        if st is not None and st.stage_busy:
            flags.append("stage busy")
        if st is not None and st.limits:
            flags.append("limit: " + ", ".join(st.limits))
        self.busy_label.setText("; ".join(flags) or ("ready" if m.connected else "not connected"))
        with QSignalBlocker(self.filter_slot):
            self.filter_slot.setMaximum(m.n_slots)
            if st is not None:
                self.filter_slot.setValue(st.filter_slot)
        usable = m.connected and not m.operation
        for w in (self.home_button, self.refresh_button, self.jog_minus, self.jog_plus,
                  self.filter_button):
            w.setEnabled(usable)

    def disconnect_model(self) -> None:
        self.model.events.disconnect(self._sync)
