"""The runner's hooks into the rig's world: its clock, and where the rig is on resume.

A real rig needs nothing: timestamps are wall-clock time and, since killing the software
does not move the stages, the rig is still where the last committed step left it
(:class:`HardwareHooks`). A simulated rig passes its own (``SimWorldHooks`` of the
simulator's world): its simulated clock, and a restore that puts the simulated world back. The runner knows
only this protocol, never the simulator.
"""

from __future__ import annotations

import time
from typing import Protocol


class RunHooks(Protocol):
    def now(self) -> float:
        """The rig's time (s): timestamps of samples and steps."""

    def elapsed_clock(self) -> float:
        """Seconds for elapsed time and ETA (only differences are used)."""

    def restore(self, state: dict) -> None:
        """On resume: the rig is put back to ``state``, the last committed step's end state
        (``"t"``, ``"stage"`` axis -> degrees, and the instrument's keys, e.g. ``"filter"``)."""


class HardwareHooks:
    """A real rig: wall-clock time, nothing to restore."""

    def now(self) -> float:
        return time.time()

    def elapsed_clock(self) -> float:
        return time.monotonic()

    def restore(self, state: dict) -> None:
        pass
