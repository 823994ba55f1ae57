"""Serial faults on the hardware code path (issue 18, fault 6): real drivers on pty
simulators, the runner with the hardware hooks. With 5 % corrupted replies, or a 3 %
storm of drops, garbled and corrupted replies, refusals, disconnects and limit switches,
a whole measurement finishes unattended (no fault pause, no resume) and records exactly
the samples of a clean run."""

from __future__ import annotations

import numpy as np
import pytest

from rig.drivers import photoresearch_pr655, sigmakoki_shot702
from rig.errors import LimitSwitchError
from rig.ordering import order_plan
from rig.plan import build_plan, make_grid
from rig.sim.faults import FaultInjector, FaultPlan
from rig.sim.hardware_run import on_every_device, run_on_ptys, storm
from rig.sim.pty import PtyServer
from rig.sim.sim_pr655 import SimPR655
from rig.sim.sim_shot702 import SimShot702
from rig.spectroradiometer import spectro_plan
from rig.stage_moves import MoveBudget, move_stages

SEEDS = (1, 2)
#: wall-clock timeout of one exchange: a dropped reply costs this much
TIMEOUT_S = 0.2
PPD = 400


def corrupt(rate: float):
    return lambda seed: FaultPlan(seed=seed, rates={"corrupt": rate})


CASES = {"corrupt 5 %": corrupt(0.05), "storm 3 %": lambda seed: storm(0.03, seed)}


@pytest.fixture(scope="module")
def spectro():
    """29 steps (21 poses + 8 white references), one spectrum each."""
    return spectro_plan(make_grid(30.0, isotropic=True), white_every=3)


@pytest.fixture(scope="module")
def clean_runs(spectro, tmp_path_factory):
    runs = {}
    for seed in SEEDS:
        r = run_on_ptys(spectro, tmp_path_factory.mktemp(f"clean{seed}"), seed=seed,
                        timeout=TIMEOUT_S)
        assert r.state == "done" and not any(r.injected.values()), r.fault
        runs[seed] = r
    return runs


def assert_same_samples(run, clean):
    assert run.state == "done", run.fault                  # unattended: never paused
    assert run.samples.shape == clean.samples.shape == (29, 4)
    assert np.array_equal(run.samples, clean.samples)      # step, band, pose, signal
    assert np.array_equal(run.spectra, clean.spectra)      # every spectral value, bit for bit


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("case", CASES)
def test_spectroradiometer_run_under_serial_faults_matches_a_clean_run(
        spectro, clean_runs, tmp_path, case, seed):
    run = run_on_ptys(spectro, tmp_path, seed=seed, faults=on_every_device(CASES[case], seed),
                      timeout=TIMEOUT_S)
    assert_same_samples(run, clean_runs[seed])
    injected = [f for faults in run.injected.values() for _, _, f in faults]
    assert injected and sum(run.retries.values()) > 0
    if case.startswith("corrupt"):
        assert set(injected) == {"corrupt"}
        assert any("disagree" in r or "not confirmed" in r
                   for log in run.retry_log.values() for r in log)


def test_camera_run_under_corrupted_replies_matches_a_clean_run(tmp_path):
    """The camera path: pos? of the filter wheel and Q: of the stages, 5 % corrupted."""
    plan = order_plan(build_plan(make_grid(45.0, isotropic=True), (0, 7, 12), white_every=3))
    kw = dict(instrument="camera", sample="lambert:0.4", seed=3, timeout=TIMEOUT_S)
    clean = run_on_ptys(plan, tmp_path / "clean", **kw)
    faults = on_every_device(corrupt(0.05), 3, devices=("light", "sample", "filters"))
    run = run_on_ptys(plan, tmp_path / "corrupt", faults=faults, **kw)
    assert clean.state == run.state == "done", run.fault
    assert np.array_equal(run.samples, clean.samples) and len(run.samples) == 24
    assert run.injected["filters"] and sum(run.retries.values()) > 0


def test_a_persistent_limit_switch_still_pauses_with_nothing_recorded(spectro, tmp_path):
    """Re-homing is bounded: an obstacle that trips every move ends in the fault pause."""
    run = run_on_ptys(spectro, tmp_path, faults={"light": FaultPlan(rates={"limit": 1.0})},
                      timeout=TIMEOUT_S)
    assert run.state == "paused" and "limit switch" in run.fault
    assert run.samples.size == 0
    assert any("home, then re-command" in r for r in run.retry_log["light"])


# -- the recoveries one by one, on the simulators --------------------------------------------

@pytest.fixture
def stages(world):
    servers = [PtyServer(SimShot702(world, axes)).start()
               for axes in (("arm", "yaw"), ("tilt", "spin"))]
    drivers = {name: sigmakoki_shot702.connect(s.port, (PPD, PPD), timeout=TIMEOUT_S)
               for name, s in zip(("light", "sample"), servers, strict=True)}
    yield drivers, servers, world
    for d in drivers.values():
        d.t.close()
    for s in servers:
        s.stop()


def test_a_limit_switch_trip_is_homed_and_recommanded(stages):
    drivers, servers, world = stages
    servers[0].faults = FaultInjector(FaultPlan(on_prefix={"G:": "limit"}))  # the 1st move
    reached = move_stages(drivers, {"light": (30.0, 10.0), "sample": (5.0, 40.0)})
    assert reached["light"].positions_pulses == (30 * PPD, 10 * PPD)
    assert reached["sample"].positions_pulses == (5 * PPD, 40 * PPD)
    s = world.stage()
    assert (s["arm"], s["yaw"], s["tilt"], s["spin"]) == (30.0, 10.0, 5.0, 40.0)
    log = [e.data for e in drivers["light"].t.history if e.direction == "retry"]
    assert any(b"limit switch on axis 1" in r and b"home" in r for r in log)
    sent = [e.data for e in drivers["light"].t.history if e.direction == "tx"]
    assert b"H:W\r\n" in sent


def test_the_rehome_budget_is_bounded(stages):
    drivers, servers, _ = stages
    servers[0].faults = FaultInjector(FaultPlan(rates={"limit": 1.0}))  # every move trips
    with pytest.raises(LimitSwitchError):
        move_stages(drivers, {"light": (30.0, 10.0), "sample": (5.0, 5.0)},
                    MoveBudget(recommands=2, rehomes=2))
    sent = [e.data for e in drivers["light"].t.history if e.direction == "tx"]
    assert sent.count(b"H:W\r\n") == 2


@pytest.mark.parametrize("fault", ["corrupt", "drop", "garble", "disconnect_after"])
def test_one_m5_per_reading_whatever_happens_to_its_reply(world, fault):
    """A reply corrupted, lost or garbled is read again with D5; the instrument measures
    once (a second M5 would cost an integration and give another spectrum)."""
    sim = SimPR655(world, noise=0.01, floor=0.0, seed=5)
    with PtyServer(sim, FaultPlan(on_prefix={"M5": fault}, downtime_s=0.02)) as server:
        drv = photoresearch_pr655.connect(server.port, timeout=TIMEOUT_S)
        drv.measure_timeout_s = TIMEOUT_S
        wl, radiance, status = drv.measure_spectrum()
        assert server.faults.injected[0][2] == fault
        assert sim.measurements == 1
        np.testing.assert_array_equal(radiance, [float(f"{v:.4e}") for v in sim.last[1]])
        assert [e for e in drv.t.history if e.direction == "retry"]
        drv.t.close()


def test_an_m5_lost_before_it_arrives_is_measured_once_more(world):
    """``ignore``: not executed. D5 repeats the baseline read at connect: measure again."""
    sim = SimPR655(world, noise=0.01, floor=0.0, seed=5)
    with PtyServer(sim, FaultPlan(on_prefix={"M5": "ignore"})) as server:
        drv = photoresearch_pr655.connect(server.port, timeout=TIMEOUT_S)
        drv.measure_timeout_s = TIMEOUT_S
        first = drv.measure_spectrum()[1]
        assert sim.measurements == 1
        server.faults = FaultInjector(FaultPlan(on_prefix={"M5": "ignore"}))  # and the next
        second = drv.measure_spectrum()[1]
        assert sim.measurements == 2 and not np.array_equal(first, second)
        drv.t.close()
