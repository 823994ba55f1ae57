"""PR-655 readings under any sequence of reply faults (hypothesis): what the driver returns
is the spectrum of the instrument's newest measurement, never an older one nor a
corrupted one, with one M5 executed per reading unless the instrument did not measure."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rig.drivers.photoresearch_pr655 import PR655
from rig.errors import RigError
from rig.sim.faults import FaultInjector, FaultPlan
from rig.sim.sim_pr655 import SimPR655
from rig.sim.timing import SimClock
from rig.sim.world import SimWorld
from rig.transport import Transport
from tests.rig.conftest import BufferedPort

#: what can happen to one command (no port loss: the direct port below has no pty)
FAULTS = (None, None, None, "drop", "ignore", "garble", "corrupt", "ng")


class DirectPort(BufferedPort):
    """The simulator behind a pyserial stand-in, served in the calling thread: each
    command gets the next fault of a list (then none), as :class:`PtyServer` applies it."""

    def __init__(self, sim: SimPR655, faults: list[str | None]):
        super().__init__()
        self.sim, self.faults = sim, list(faults)
        self.inj = FaultInjector(FaultPlan(seed=len(faults)))

    def write(self, data: bytes) -> int:
        for command in self.sim.feed(data):
            fault = self.faults.pop(0) if self.faults else None
            if fault == "ignore":
                continue
            reply = self.sim.reject(command) if fault == "ng" else self.sim.handle(command)
            if fault == "drop" or not reply:
                continue
            if fault == "garble":
                reply = self.inj.garble(reply)
            elif fault == "corrupt":
                reply = self.inj.corrupt(reply)
            self.rx += reply
        return len(data)


def as_received(values: np.ndarray) -> np.ndarray:
    return np.array([float(f"{v:.4e}") for v in values])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from(FAULTS), max_size=24), st.integers(1, 3))
def test_a_reading_is_the_newest_measurement_whatever_the_replies(faults, n_readings):
    world = SimWorld(clock=SimClock(math.inf))
    sim = SimPR655(world, noise=0.01, floor=0.0, seed=7)
    port = DirectPort(sim, faults)
    t = Transport("direct", eol=b"\r", read_eol=b"\r\n", timeout=0.001, opener=lambda: port)
    drv = PR655(t, query_timeout_s=0.001, measure_timeout_s=0.001)
    try:
        drv.enter_remote()
    except RigError:
        return                                   # never reached remote mode: nothing to read
    returned = []
    for _ in range(n_readings):
        before = sim.measurements
        try:
            _, values, status = drv.measure_spectrum()
        except RigError:
            continue                             # a clear failure is allowed; a wrong value is not
        assert status.ok and sim.measurements > before          # this reading measured
        np.testing.assert_array_equal(values, as_received(sim.last[1]))   # the newest one
        assert not any(np.array_equal(values, r) for r in returned)       # never an old one
        returned.append(values)
