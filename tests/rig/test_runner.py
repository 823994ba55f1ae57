"""Acquisition runner on the simulated rig (pty simulators, real drivers, virtual clock)."""

import threading

import numpy as np
import pytest

from rig.ordering import order_plan
from rig.plan import build_plan, make_grid
from rig.runner import Runner
from rig.sim.faults import FaultPlan
from rig.simulate import run_simulated

BANDS = (0, 7, 12)
WAIT_S = 60.0            # generous wall-clock bound on thread hand-offs


@pytest.fixture(scope="module")
def plan():
    return order_plan(build_plan(make_grid(45.0, isotropic=True), BANDS, white_every=3))


def _taken(journal):
    return sorted((s.pose, s.band) for s in journal.samples() if s.pose >= 0)


def _expected(plan):
    return sorted((p, b) for p in range(plan.n_poses) for b in BANDS)


def test_run_records_every_pose_band_once_at_the_planned_position(plan, tmp_path):
    reports = []
    r = run_simulated(plan, tmp_path, sample="lambert:0.4", seed=1, on_progress=reports.append)
    assert r.state == "done", r.error
    with r.journal.__class__(tmp_path) as j:
        assert _taken(j) == _expected(plan)
        for (_, pose, _, _), s in zip(j.steps(), plan.steps, strict=True):
            assert pose == s.pose
        states = [j.db.execute("SELECT state FROM steps WHERE step=?", (i,)).fetchone()
                  for i in range(len(plan.steps))]
    assert all(st is not None for st in states)
    assert reports[-1].steps_done == len(plan.steps) and reports[-1].eta_s == 0.0
    assert all(p.eta_s >= 0 for p in reports)
    # virtual clock: elapsed and ETA are the rig's simulated seconds, not the few wall-clock ones
    half = reports[len(reports) // 2]
    assert half.eta_s > 0.2 * half.elapsed_s and reports[-1].elapsed_s > 0.5 * r.estimate_s


def test_pause_resume_and_abort_from_another_thread(plan, tmp_path):
    paused, resumed = threading.Event(), threading.Event()

    def on_progress(p):
        if p.state == "paused":
            paused.set()

    def hook(runner: Runner):
        runner.pause()                 # takes effect before the first step
        threading.Thread(target=_resume_later, args=(runner,), daemon=True).start()

    def _resume_later(runner):
        assert paused.wait(WAIT_S)
        assert runner.journal.done_steps() == set()      # nothing ran while paused
        runner.resume()
        resumed.set()

    r = run_simulated(plan, tmp_path, sample="lambert:0.4", seed=1, on_progress=on_progress,
                      runner_hook=hook)
    assert resumed.is_set() and r.state == "done"


def test_abort_keeps_committed_steps_and_resume_completes(plan, tmp_path):
    def abort_after_two(p):
        if p.steps_done == 2:
            holder[0].abort()

    holder = []
    r = run_simulated(plan, tmp_path, sample="lambert:0.4", seed=1, on_progress=abort_after_two,
                      runner_hook=holder.append)
    assert r.state == "aborted"
    from rig.journal import Journal

    with Journal(tmp_path) as j:
        assert j.done_steps() == {0, 1}
    from rig.simulate import resume_simulated

    r2 = resume_simulated(tmp_path)
    assert r2.state == "done"
    with Journal(tmp_path) as j:
        assert _taken(j) == _expected(plan)


def test_garbled_and_lost_replies_are_recovered(plan, tmp_path):
    faults = {name: FaultPlan(seed=4, rates={"garble": 0.03, "drop": 0.02})
              for name in ("light", "sample", "filters")}
    r = run_simulated(plan, tmp_path, sample="lambert:0.4", seed=1, faults=faults)
    assert r.state == "done", r.error
    from rig.journal import Journal

    with Journal(tmp_path) as j:
        assert _taken(j) == _expected(plan)


def test_a_limit_switch_pauses_cleanly_with_a_message(plan, tmp_path):
    faults = {"light": FaultPlan(rates={"limit": 1.0})}
    seen = threading.Event()

    def on_progress(p):
        if p.state == "paused":
            seen.set()
            holder[0].abort()

    holder = []
    r = run_simulated(plan, tmp_path, sample="lambert:0.4", seed=1, faults=faults,
                      on_progress=on_progress, runner_hook=holder.append)
    assert seen.is_set() and r.state == "aborted"
    assert "limit switch" in r.fault and "step 0" in r.fault
    from rig.journal import Journal

    with Journal(tmp_path) as j:
        assert j.samples() == []       # nothing recorded at the wrong position


def test_full_images_stream_to_the_store(plan, tmp_path):
    r = run_simulated(plan, tmp_path, sample="lambert:0.4", seed=1, store_images=True)
    assert r.state == "done"
    from rig.journal import Journal
    from rig.store import ImageStore

    store = ImageStore(tmp_path)
    with Journal(tmp_path) as j:
        samples = j.samples()
    assert all(len(s.images) == len(s.exposures) for s in samples)
    frame = store.get(samples[-1].images[0])
    assert frame.dtype == np.uint16 and frame.ndim == 2


def test_unordered_plan_is_refused(tmp_path):
    from rig.errors import RigError

    with pytest.raises(RigError, match="order it first"):
        Runner(build_plan(make_grid(45.0), BANDS), None, tmp_path)


def test_noise_floor_relative_to_white_shortens_dim_samples(tmp_path):
    import dataclasses

    from rig.journal import Journal
    from rig.plan import HDRPolicy

    def mean_exposure_index(noise_floor, run_dir):
        hdr = dataclasses.replace(HDRPolicy(), target_snr=0.0, noise_floor=noise_floor)
        p = order_plan(build_plan(make_grid(45.0, isotropic=True), (3,), hdr=hdr))
        assert run_simulated(p, run_dir, sample="lambert:0.02", seed=1).state == "done"
        with Journal(run_dir) as j:
            return np.mean([max(s.exposures) for s in j.samples() if s.pose >= 0])

    assert mean_exposure_index(5e-4, tmp_path / "a") < mean_exposure_index(0.0, tmp_path / "b")


def test_run_states_are_one_enum_equal_to_their_names():
    from rig.runner import ACTIVE_STATES, FINAL_STATES, STATES, RunState

    assert STATES == ("idle", "running", "paused", "aborted", "done", "failed")
    assert all(isinstance(s, str) and s == s.value for s in RunState)
    assert "paused" in ACTIVE_STATES and "failed" in FINAL_STATES   # plain strings match
    assert f"{RunState.DONE}: ok" == "done: ok"
