"""Measurement rig: transports, device drivers, simulators, planning, acquisition, reduction."""

from rig.errors import (
                        DeviceBusy,
                        DeviceRejected,
                        DeviceTimeout,
                        LimitSwitchError,
                        MeasurementError,
                        PortLost,
                        PositionMismatch,
                        ProtocolError,
                        RigError,
                        RigWarning,
)

__all__ = ["RigError", "RigWarning", "DeviceTimeout", "ProtocolError", "DeviceRejected",
           "DeviceBusy", "LimitSwitchError", "PositionMismatch", "PortLost", "MeasurementError"]
