"""Fixtures of the rig tests: a fast simulated world (time accelerated)."""

from __future__ import annotations

import pytest

from rig.sim.timing import SimClock
from rig.sim.world import SimWorld

#: simulated seconds per wall-clock second in tests
ACCELERATION = 2000.0


@pytest.fixture
def world() -> SimWorld:
    return SimWorld(clock=SimClock(ACCELERATION))
