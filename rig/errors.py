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
