"""Fault injection through real ptys: every fault is recovered or raises a clear RigError,
and a position is never reported wrongly (the driver's reading always equals the world)."""

from __future__ import annotations

import numpy as np
import pytest

from rig.drivers import photoresearch_pr655, sigmakoki_shot702, thorlabs_fw102c
from rig.errors import LimitSwitchError, MeasurementError, RigError
from rig.sim.faults import FaultInjector, FaultPlan, LampDrift
from rig.sim.pty import PtyServer
from rig.sim.sim_fw102c import SimFW102C
from rig.sim.sim_pr655 import SimPR655
from rig.sim.sim_shot702 import SimShot702

#: wall-clock timeout of one exchange under faults (a dropped reply costs this much)
TIMEOUT_S = 0.1
PPD = 400


@pytest.fixture
def stage(world, request):
    plan = request.param if hasattr(request, "param") else FaultPlan()
    server = PtyServer(SimShot702(world, ("arm", "yaw")), plan).start()
    drv = sigmakoki_shot702.connect(server.port, (PPD, PPD), timeout=TIMEOUT_S)
    yield drv, server, world
    drv.t.close()
    server.stop()


def world_pulses(world) -> tuple[int, int]:
    s = world.stage()
    return round(s["arm"] * PPD), round(s["yaw"] * PPD)


def faults_on(prefix: str, fault: str) -> FaultPlan:
    return FaultPlan(on_prefix={prefix: fault})


GO_FAULTS = ["drop", "ignore", "garble", "ng", "disconnect", "disconnect_after"]


@pytest.mark.parametrize("stage", [faults_on("G:", f) for f in GO_FAULTS], indirect=True,
                         ids=GO_FAULTS)
def test_relative_move_survives_a_fault_on_go_and_runs_once(stage):
    drv, server, world = stage
    drv.move_and_confirm(1, 2.0)
    st = drv.move_relative_deg(1, 1.5).wait(timeout=2.0)
    assert server.faults.injected, "the fault was not injected"
    assert st.positions_pulses[0] == round(3.5 * PPD)          # executed exactly once
    assert st.positions_pulses == world_pulses(world)


SETUP_FAULTS = ["drop", "garble", "ng", "disconnect", "disconnect_after"]


@pytest.mark.parametrize("stage", [faults_on("A:", f) for f in SETUP_FAULTS], indirect=True,
                         ids=SETUP_FAULTS)
def test_absolute_move_survives_a_fault_on_setup(stage):
    drv, _, world = stage
    st = drv.move_and_confirm("W", (-4.0, 12.25), timeout=2.0)
    assert st.positions_deg == (-4.0, 12.25)
    assert st.positions_pulses == world_pulses(world)


STATUS_FAULTS = ["drop", "garble", "corrupt", "disconnect"]


@pytest.mark.parametrize("stage", [faults_on(p, f) for p in ("Q:", "!:") for f in STATUS_FAULTS],
                         indirect=True, ids=[f"{p}{f}" for p in "Q!" for f in STATUS_FAULTS])
def test_status_and_poll_faults_are_recovered(stage):
    drv, _, world = stage
    st = drv.move_and_confirm(2, -7.0, timeout=2.0)
    assert st.positions_pulses == world_pulses(world) == (0, -7 * PPD)


@pytest.mark.parametrize("stage", [faults_on("G:", "limit")], indirect=True)
def test_limit_switch_fault_raises_and_reports_the_true_position(stage):
    drv, _, world = stage
    with pytest.raises(LimitSwitchError) as info:
        drv.move_and_confirm(1, 20.0, timeout=2.0)
    assert info.value.reached_deg == pytest.approx(10.0)
    assert drv.status().positions_pulses == world_pulses(world)


@pytest.mark.parametrize("stage", [FaultPlan(seed=11, rates={"garble": 0.08, "drop": 0.04,
                                                             "ng": 0.05, "disconnect": 0.02})],
                         indirect=True)
def test_random_faults_never_report_a_wrong_position(stage):
    drv, server, world = stage
    rng = np.random.default_rng(5)
    outcomes = []
    for _ in range(12):
        delta = float(rng.integers(-20, 21)) / 4
        try:
            st = drv.move_relative_deg(1, delta).wait(timeout=2.0)
        except RigError as exc:  # a clean failure is allowed; a wrong reading is not
            outcomes.append(type(exc).__name__)
            continue
        outcomes.append("ok")
        assert st.positions_pulses == world_pulses(world)
    server.faults.plan = FaultPlan()  # a quiet line to read the truth back
    assert drv.status().positions_pulses == world_pulses(world)
    assert len(server.faults.injected) >= 3 and outcomes.count("ok") >= 6, outcomes


# -- filter wheel ---------------------------------------------------------------------------

@pytest.mark.parametrize("fault", ["drop", "garble", "ng", "disconnect", "disconnect_after"])
@pytest.mark.parametrize("prefix", ["pos=", "pos?"])
def test_filter_wheel_faults_are_recovered(world, fault, prefix):
    with PtyServer(SimFW102C(world, 16), faults_on(prefix, fault)) as server:
        drv = thorlabs_fw102c.connect(server.port, 16, timeout=TIMEOUT_S)
        drv.move_timeout_s = 3 * TIMEOUT_S  # a lost prompt costs the whole move timeout
        assert drv.set_position(11) == 11 == world.filter_slot
        assert server.faults.injected
        drv.t.close()


# -- spectroradiometer ----------------------------------------------------------------------

@pytest.mark.parametrize("fault", ["drop", "garble", "disconnect", "disconnect_after", "ng"])
def test_spectroradiometer_faults_are_recovered(world, fault):
    sim = SimPR655(world, noise=0.0, floor=0.0)
    with PtyServer(sim, faults_on("M5", fault)) as server:
        drv = photoresearch_pr655.connect(server.port, timeout=TIMEOUT_S)
        drv.measure_timeout_s = TIMEOUT_S
        wl, radiance, status = drv.measure_spectrum()
        assert status.ok and server.faults.injected
        np.testing.assert_allclose(radiance, world.radiance(wl), rtol=1e-3)
        drv.t.close()


def test_persistent_spectroradiometer_failure_raises_with_code(world):
    plan = FaultPlan(rates={"ng": 1.0}, spare=("PHOTO", "D111"))
    with PtyServer(SimPR655(world), plan) as server:
        drv = photoresearch_pr655.connect(server.port, timeout=TIMEOUT_S)
        with pytest.raises(MeasurementError) as info:
            drv.measure_spectrum()
        assert info.value.code == 8 and info.value.sent == b"M5\r"
        drv.t.close()


# -- fault plans, lamp drift ----------------------------------------------------------------

def test_fault_plan_rejects_unknown_fault():
    with pytest.raises(ValueError, match="unknown faults"):
        FaultPlan(rates={"fire": 0.1})


def test_fault_injector_is_seeded_and_scripted():
    plan = FaultPlan(seed=4, rates={"garble": 0.3}, at_command={2: "drop"}, spare=("Q:",))
    runs = []
    for _ in range(2):
        inj = FaultInjector(plan)
        runs.append([inj.decide(c) for c in ["A:1+P1", "G:", "G:", "Q:"] * 10])
    assert runs[0] == runs[1] and runs[0][2] == "drop"
    assert all(f is None for f in runs[0][3::4])                    # spared
    assert 0 < sum(f == "garble" for f in runs[0]) < 30


def test_garble_never_leaves_clean_ascii():
    inj = FaultInjector(FaultPlan(seed=1))
    for reply in (b"OK\r\n", b"R\r\n", b"x"):
        assert any(b > 0x7E for b in inj.garble(reply))


def test_lamp_drift_changes_the_camera_signal(world):
    from rig.sim.samples import LambertSample

    world.sample = LambertSample(1.0)
    world.lamp_drift = LampDrift(rate_per_hour=-0.02)
    now = world.clock.now()
    expected = 1 - 0.02 * now / 3600
    assert world.lamp_factor() == pytest.approx(expected, abs=1e-4)
    assert world.band_signal(1) == pytest.approx(0.5 * world.lamp_factor(), rel=1e-3)
    assert LampDrift(wander=0.01, seed=2).factor(0.0) == LampDrift(wander=0.01, seed=2).factor(0.0)
