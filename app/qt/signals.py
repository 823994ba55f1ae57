"""``with signals_blocked(*widgets):``: update widgets from the model without their slots firing."""

from __future__ import annotations

from contextlib import contextmanager

from PySide6.QtCore import QSignalBlocker


@contextmanager
def signals_blocked(*objects):
    """Block the signals of ``objects`` (QObjects) inside the block, restoring each one's
    previous state after it (a blocker on an already blocked object leaves it blocked)."""
    blockers = [QSignalBlocker(o) for o in objects]
    try:
        yield
    finally:
        for blocker in reversed(blockers):
            blocker.unblock()
