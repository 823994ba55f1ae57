"""Measurement rig: transports, device drivers, simulators, planning, acquisition, reduction."""

from rig.errors import RigError, RigWarning

__all__ = ["RigError", "RigWarning"]
