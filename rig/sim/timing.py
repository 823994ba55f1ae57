"""The simulated clock (and, re-exported, the rig's timing model :mod:`rig.timing`).

:class:`SimClock` maps simulated seconds onto wall-clock seconds through a
time-acceleration factor (``math.inf``: a purely virtual clock that never sleeps).
"""

from __future__ import annotations

import math
import threading
import time

from rig.timing import TimingModel  # noqa: F401 (re-export: the simulators' durations)


class SimClock:
    """Simulated time in seconds since creation.

    Parameters
    ----------
    acceleration : float
        Simulated seconds per wall-clock second (1 = real time, 1000 for tests).
        ``math.inf`` makes the clock virtual: it only moves through :meth:`sleep`
        and :meth:`advance_to`, so a 13-hour run costs no waiting at all.
    """

    def __init__(self, acceleration: float = 1.0):
        if not acceleration > 0:
            raise ValueError(f"acceleration must be > 0, got {acceleration}")
        self.acceleration = float(acceleration)
        self._t0 = time.monotonic()
        self._offset = 0.0
        self._lock = threading.Lock()

    @property
    def virtual(self) -> bool:
        return math.isinf(self.acceleration)

    def now(self) -> float:
        """Current simulated time (s)."""
        with self._lock:
            if self.virtual:
                return self._offset
            return self._offset + (time.monotonic() - self._t0) * self.acceleration

    def sleep(self, sim_s: float) -> None:
        """Let ``sim_s`` simulated seconds pass (really sleeping ``sim_s / acceleration``)."""
        if sim_s <= 0:
            return
        if self.virtual:
            with self._lock:
                self._offset += sim_s
        else:
            time.sleep(sim_s / self.acceleration)

    def advance_to(self, t: float) -> None:
        """Move a virtual clock forward to ``t`` (a wait that costs nothing); real clocks wait."""
        self.sleep(t - self.now())

    def real_timeout(self, sim_s: float, floor_s: float = 0.2) -> float:
        """Wall-clock timeout (s) covering ``sim_s`` simulated seconds, at least ``floor_s``."""
        return max(floor_s, 0.0 if self.virtual else 2.0 * sim_s / self.acceleration)
