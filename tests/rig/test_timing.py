"""Timing model (shared by simulators and planner) and the simulated clock."""

from __future__ import annotations

import math
import time

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rig.sim.pty import PtyServer
from rig.sim.sim_shot702 import SimShot702
from rig.sim.timing import SimClock
from rig.sim.world import SimWorld
from rig.timing import TimingModel

T = TimingModel()
#: closed-form checks of the trapezoid are exact up to float rounding
EXACT = 1e-12


def test_long_move_is_trapezoidal():
    # 20 degrees = 8000 pulses; ramps cover (500 + 4000) / 2 * 0.2 = 450 pulses each
    expected = 2 * 0.2 + (8000 - 900) / 4000 + T.stage_settle_s
    assert T.move_time(20.0) == pytest.approx(expected, abs=EXACT)


def test_short_move_is_triangular_and_continuous_at_the_switch():
    ramp = 0.5 * (T.stage_start_pps + T.stage_speed_pps) * T.stage_accel_s
    below, above = T.move_pulses_time(2 * ramp - 1e-6), T.move_pulses_time(2 * ramp)
    assert below == pytest.approx(above, abs=1e-6)
    assert T.move_pulses_time(0) == 0.0


@given(st.floats(0, 360), st.floats(0, 360))
def test_move_time_grows_with_distance_and_is_symmetric(a, b):
    lo, hi = sorted((a, b))
    assert T.move_time(lo) <= T.move_time(hi) + EXACT
    assert T.move_time(-a) == T.move_time(a)


def test_filter_time_takes_the_short_way_round():
    assert T.filter_time(3, 3) == 0.0
    assert T.filter_steps(1, 16) == 1 and T.filter_steps(1, 9) == 8
    assert T.filter_time(1, 16) == pytest.approx(T.filter_base_s + T.filter_per_slot_s)


def test_exposure_and_spectro_times():
    assert T.exposure_time(0.5) == pytest.approx(0.5 + T.readout_s)
    assert T.spectro_integration(0.0) == T.spectro_max_integration_s
    assert T.spectro_integration(1e9) == T.spectro_min_integration_s
    assert T.spectro_time(2.0) == pytest.approx(2.0 + T.spectro_overhead_s)


def test_accelerated_clock_runs_faster_than_the_wall():
    clock = SimClock(1000.0)
    t0 = time.monotonic()
    clock.sleep(20.0)
    # functional, not a wall-clock bound: less wall time passed than model time
    assert time.monotonic() - t0 < 20.0 <= clock.now()


def test_virtual_clock_only_moves_when_waiting():
    clock = SimClock(math.inf)
    assert clock.virtual and clock.now() == 0.0
    clock.sleep(3600.0)
    clock.advance_to(3000.0)  # in the past: no effect
    assert clock.now() == 3600.0
    with pytest.raises(ValueError):
        SimClock(0.0)


def test_virtual_clock_stage_move_costs_the_model_time_not_wall_time():
    from rig.drivers.sigmakoki_shot702 import connect

    world = SimWorld(clock=SimClock(math.inf))
    with PtyServer(SimShot702(world, ("arm", "yaw"))) as server:
        drv = connect(server.port, (400, 400), timeout=0.5)
        t0 = time.monotonic()
        drv.move_and_confirm("W", (90.0, 20.0))  # 36 000 and 8 000 pulses, in parallel
        # the model's move time is not waited for on the wall (functional, load-proof bound)
        assert time.monotonic() - t0 < T.move_time(90.0)
        assert world.clock.now() == pytest.approx(T.move_time(90.0), abs=EXACT)
        drv.t.close()
