"""Exceptions and warnings of the ``rig`` package."""

from __future__ import annotations


class RigError(Exception):
    """Base of every rig error; carries what was sent and received when a device was involved.

    Attributes
    ----------
    sent : bytes or None
    received : bytes or None
    """

    def __init__(self, message: str, *, sent: bytes | None = None, received: bytes | None = None):
        self.sent = sent
        self.received = received
        detail = ""
        if sent is not None:
            detail += f" (sent {sent!r}"
            detail += f", received {received!r})" if received is not None else ")"
        super().__init__(message + detail)


class RigWarning(UserWarning):
    """A recoverable rig event (a retry, a reconnect, lamp drift corrected)."""


class DeviceTimeout(RigError):
    """A device did not answer (completely) within the operation's timeout.

    Attributes
    ----------
    timeout_s : float or None
        The timeout that expired (seconds, wall clock).
    """

    def __init__(self, message: str, *, sent=None, received=None, timeout_s: float | None = None):
        self.timeout_s = timeout_s
        super().__init__(message, sent=sent, received=received)


class ProtocolError(RigError):
    """A reply that does not parse, or is not the one the protocol allows here (garbled bytes)."""


class DeviceRejected(ProtocolError):
    """The device refused a command (Sigma Koki ``NG``, Thorlabs ``Command error ...``)."""


class DeviceBusy(RigError):
    """The device is still executing a previous action (stage moving) and refused a new one."""


class LimitSwitchError(RigError):
    """A stage stopped on a limit switch before reaching its target.

    Attributes
    ----------
    axis : int
    target_deg, reached_deg : float
    """

    def __init__(self, message: str, *, axis: int, target_deg: float, reached_deg: float,
                 sent=None, received=None):
        self.axis, self.target_deg, self.reached_deg = axis, target_deg, reached_deg
        super().__init__(message, sent=sent, received=received)


class PositionMismatch(RigError):
    """The position a device reports after a move differs from the commanded one.

    Attributes
    ----------
    expected, actual : tuple
        Commanded and reported positions (device units, e.g. pulses or filter slot).
    """

    def __init__(self, message: str, *, expected, actual, sent=None, received=None):
        self.expected, self.actual = expected, actual
        super().__init__(f"{message}: expected {expected}, got {actual}", sent=sent,
                         received=received)


class PortLost(RigError):
    """The serial port vanished (cable pulled, USB adapter reset) and could not be reopened."""


class MeasurementError(RigError):
    """A device reported a measurement failure (e.g. PR-655 status code other than 0).

    Attributes
    ----------
    code : int
        The device's status code.
    """

    def __init__(self, message: str, *, code: int, sent=None, received=None):
        self.code = code
        super().__init__(message, sent=sent, received=received)


class OperatorError(RigError):
    """A request refused for a reason the operator can fix (a missing port, an output file
    that cannot be written, another sample on the rig); the message is written for them,
    naming what they see on screen and what to do, and is shown without the class name."""


class ResumeMismatch(OperatorError):
    """A run continued on a rig that differs from the one its journal recorded (another
    sample, plan or instrument): refused, so a material never mixes two samples.

    Attributes
    ----------
    field : str
        "sample", "plan" or "instrument".
    recorded, current : object
        What the journal recorded and what the rig now holds.
    """

    def __init__(self, message: str, *, field: str, recorded=None, current=None):
        self.field, self.recorded, self.current = field, recorded, current
        super().__init__(message)


class StorageError(OperatorError):
    """The run directory's file system refused a write: full, read-only, or an I/O error.

    Raised at the two places a run writes (the journal commit, the image store); what was
    committed before stays, and the run continues with a resume once the disk is fixed.

    Attributes
    ----------
    path : str
        The file that could not be written.
    reason : str
        ``"full"``, ``"read-only"`` or ``"io"``.
    free_bytes : int or None
        Free space of its file system when the write failed (bytes; None: unknown).
    """

    def __init__(self, message: str, *, path: str, reason: str, free_bytes: int | None):
        self.path, self.reason, self.free_bytes = path, reason, free_bytes
        super().__init__(message)
