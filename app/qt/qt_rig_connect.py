"""Connect form: the simulated rig (virtual sample, time acceleration) or one serial port
per device (plus the camera backend and an optional ``rig.toml``).

Binds to :class:`app.core.rig_state.ConnectionModel` and :class:`app.core.rig_state.DeviceModel`;
the Connect / Disconnect buttons only emit requests, the tab runs them in its worker.
"""

from __future__ import annotations

from PySide6.QtCore import QSignalBlocker, Signal
from PySide6.QtWidgets import (
    QButtonGroup,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QPushButton,
    QRadioButton,
    QVBoxLayout,
    QWidget,
)

from app.core.rig_state import PORT_DEVICES, SIM_SAMPLES
from app.qt.narrow import narrow_combo

CAMERA_BACKENDS = ("dcam", "micromanager")


def serial_ports() -> list[str]:
    """Port names pyserial sees (empty when none or pyserial's list tool is missing)."""
    try:
        from serial.tools import list_ports
    except ImportError:
        return []
    return [p.device for p in sorted(list_ports.comports())]


class QtRigConnect(QWidget):
    """``connect_requested()`` / ``disconnect_requested()``; fields set the model."""

    connect_requested = Signal()
    disconnect_requested = Signal()

    def __init__(self, model, devices, parent=None):
        super().__init__(parent)
        self.model, self.devices = model, devices
        self.simulated = QRadioButton("Simulated rig")
        self.real = QRadioButton("Serial ports")
        group = QButtonGroup(self)
        group.addButton(self.simulated)
        group.addButton(self.real)
        self.sample = QComboBox(editable=True)
        self.sample.addItems(SIM_SAMPLES)
        self.acceleration = QDoubleSpinBox(decimals=0, minimum=0, maximum=1e6, singleStep=100)
        self.acceleration.setSpecialValueText("virtual clock")
        self.acceleration.setToolTip("simulated seconds per wall-clock second (0: virtual clock)")
        self.ports = {name: QComboBox(editable=True) for name in PORT_DEVICES}
        self.camera = QComboBox()
        self.camera.addItems(CAMERA_BACKENDS)
        self.config_file = QLineEdit(placeholderText="rig.toml (optional)")
        self.connect_button = QPushButton("Connect")
        self.disconnect_button = QPushButton("Disconnect")
        self.simulated.setToolTip("Use the built-in rig simulator (no hardware)")
        self.real.setToolTip("Use the devices on these serial ports")
        self.sample.setToolTip("The virtual sample the simulator measures")
        for name, combo in self.ports.items():
            combo.setToolTip(f"Serial port of the {name}")
        self.camera.setToolTip("The camera driver")
        self.config_file.setToolTip("A rig description (TOML) with the device settings; optional")
        self.connect_button.setToolTip("Connect to the rig")
        self.disconnect_button.setToolTip("Disconnect from the rig")
        for combo in (self.sample, self.camera, *self.ports.values()):
            narrow_combo(combo, chars=8)
        self.description = QLabel("not connected")
        self.description.setWordWrap(True)
        self._layout()
        self._bind()
        self._sync()

    def _layout(self) -> None:
        sim = QFormLayout()
        sim.addRow("Sample", self.sample)
        sim.addRow("Time ×", self.acceleration)
        real = QFormLayout()
        real.setRowWrapPolicy(QFormLayout.WrapLongRows)  # "Light arm stage (SHOT-702)" is long
        for name, label in PORT_DEVICES.items():
            self.ports[name].addItems([""] + serial_ports())
            real.addRow(label, self.ports[name])
        real.addRow("Camera", self.camera)
        real.addRow("Config", self.config_file)
        buttons = QHBoxLayout()
        buttons.addWidget(self.connect_button)
        buttons.addWidget(self.disconnect_button)
        box = QVBoxLayout(self)
        box.addWidget(self.simulated)
        box.addLayout(sim)
        box.addWidget(self.real)
        box.addLayout(real)
        box.addLayout(buttons)
        box.addWidget(self.description)

    def _bind(self) -> None:
        m = self.model
        self.simulated.toggled.connect(
            lambda on: setattr(m, "mode", "simulated" if on else "ports"))
        self.sample.currentTextChanged.connect(lambda t: setattr(m, "sample", t))
        self.acceleration.valueChanged.connect(lambda v: setattr(m, "acceleration", float(v)))
        for name, combo in self.ports.items():
            combo.currentTextChanged.connect(lambda t, n=name: setattr(
                m, "ports", {**m.ports, n: t.strip()}))
        self.camera.currentTextChanged.connect(lambda t: setattr(m, "camera_backend", t))
        self.config_file.textChanged.connect(lambda t: setattr(m, "config_file", t.strip()))
        self.connect_button.clicked.connect(self.connect_requested)
        self.disconnect_button.clicked.connect(self.disconnect_requested)
        m.events.connect(self._sync)
        self.devices.events.connect(self._sync)

    def _sync(self, *_args) -> None:
        m, d = self.model, self.devices
        widgets = [self.simulated, self.real, self.sample, self.acceleration, self.camera,
                   self.config_file, *self.ports.values()]
        blockers = [QSignalBlocker(w) for w in widgets]
        self.simulated.setChecked(m.mode == "simulated")
        self.real.setChecked(m.mode == "ports")
        self.sample.setCurrentText(m.sample)
        self.acceleration.setValue(m.acceleration)
        for name, combo in self.ports.items():
            combo.setCurrentText(m.ports.get(name, ""))
        self.camera.setCurrentText(m.camera_backend)
        self.config_file.setText(m.config_file)
        del blockers
        idle = not d.operation
        for w in widgets:
            w.setEnabled(not d.connected and idle)
        self.connect_button.setEnabled(not d.connected and idle)
        self.disconnect_button.setEnabled(d.connected)
        self.description.setText(d.description or "not connected")

    def disconnect_model(self) -> None:
        self.model.events.disconnect(self._sync)
        self.devices.events.disconnect(self._sync)
