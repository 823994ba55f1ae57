"""Spectroradiometer acquisition on the simulated rig: PR-655 simulator behind a pty, real
driver, the runner's journal; end to end, faults, kill -9 and resume."""

import json
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from rig.errors import RigError
from rig.journal import Journal
from rig.kinematics import angles_to_vectors
from rig.ordering import white_stage
from rig.plan import make_grid
from rig.sim.faults import FaultPlan, LampDrift
from rig.sim.samples import sample_from_spec
from rig.simulate import resume_simulated
from rig.spectro_acquire import (
    SPECTRUM_CHANNEL,
    estimate_spectro_duration,
    mark_journal,
    run_simulated_spectro,
    spectro_plan,
)
from rig.spectro_reduce import reduce_spectro_run
from rig.timing import TimingModel

SAMPLE = "plastic"          # isotropic: the isotropic grid's shared poses are exact
SEED = 5
#: |f - f_true| allowed pointwise: N_SIGMA sigma of the simulator's noise (0.3 % relative plus a 2e-7
#: W sr⁻¹ m⁻² nm⁻¹ floor on both the sample and the white reading); the floor dominates
#: where the xenon lamp is dim (~1 % of its peak past 720 nm)
N_SIGMA = 6.0
#: and the RMS of (f - f_true) / sigma over all samples (1 for pure noise)
RMS_Z = 1.5
#: relative tolerance of band signals (H averages the per-wavelength noise)
REL_TOL = 0.01
#: lamp drift of 2 %/min: ~4x the tolerance over the run, so an uncorrected drift fails
DRIFT = dict(rate_per_hour=1.2, wander=0.005, period_s=600.0, seed=1)


def _plan(white_every=2):
    return spectro_plan(make_grid(45.0, isotropic=True), white_every=white_every)


def _sigma(samples, truth):
    """Standard deviation of the measured f (P, K) under the simulator's noise."""
    from rig.sim.sim_pr655 import SimPR655
    from rig.sim.world import SimWorld

    pr = SimPR655(SimWorld())
    E = pr.world.lamp_spd(samples.wavelengths)
    radiance = E * truth * np.cos(samples.angles[:, :1])
    white = E * 0.99 / np.pi
    rel = np.hypot(np.hypot(pr.noise, pr.floor / radiance), np.hypot(pr.noise, pr.floor / white))
    return rel * truth


def _close_to_truth(samples) -> bool:
    truth = _truth(samples)
    z = (samples.brdf - truth) / _sigma(samples, truth)
    return bool(np.all(np.abs(z) <= N_SIGMA) and np.sqrt(np.mean(z ** 2)) <= RMS_Z)


def _truth(samples):
    ti, pi_, to, po = samples.angles.T
    wi, wo = angles_to_vectors(ti, pi_), angles_to_vectors(to, po)
    return np.asarray(sample_from_spec(SAMPLE).brdf(wi, wo, samples.wavelengths), float)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("spectro")
    reports = []
    r = run_simulated_spectro(_plan(), run_dir, sample=SAMPLE, seed=SEED,
                              lamp_drift=LampDrift(**DRIFT), on_progress=reports.append)
    assert r.state == "done", r.error
    return r, run_dir, reports


def test_every_pose_is_read_once_at_its_confirmed_position(run):
    r, run_dir, _ = run
    plan = r.plan
    with Journal(run_dir) as j:
        steps, samples = j.steps(), j.samples()
        states = [j.db.execute("SELECT state FROM steps WHERE step=?", (i,)).fetchone()[0]
                  for i in range(len(plan.steps))]
    assert [s[1] for s in steps] == [s.pose for s in plan.steps]
    assert sorted(s.pose for s in samples if s.pose >= 0) == list(range(plan.n_poses))
    assert {s.band for s in samples} == {SPECTRUM_CHANNEL}
    assert all(len(s.images) == 1 for s in samples)
    for step, state in zip(plan.steps, states, strict=True):   # Q: read back after the step
        target = white_stage(plan) if step.is_white else plan.stages[step.pose]
        here = json.loads(state)["stage"]
        np.testing.assert_allclose([here[a] for a in ("arm", "yaw", "tilt", "spin")], target,
                                   atol=1 / 400)


def test_spectral_samples_match_the_analytic_brdf_despite_lamp_drift(run):
    _, run_dir, _ = run
    _, samples = reduce_spectro_run(run_dir)
    truth = _truth(samples)
    assert samples.brdf.shape == truth.shape == (run[0].plan.n_poses, 101)
    assert _close_to_truth(samples)
    assert samples.provenance["white_drift_peak_to_peak"] > 0.02


def test_material_bands_are_the_vmsc_projection_of_the_analytic_brdf(run):
    import spectral

    r, run_dir, _ = run
    material, samples = reduce_spectro_run(run_dir)
    bands = spectral.BandModel.default()
    np.testing.assert_allclose(material.H, bands.H)
    assert material.n_bands == bands.n_bands and material.isotropic
    ti, pi_, to, po = (a.ravel() for a in r.plan.grid.cell_angles())
    hit = r.plan.cell_pose.ravel() >= 0
    wi, wo = angles_to_vectors(ti[hit], pi_[hit]), angles_to_vectors(to[hit], po[hit])
    f = np.asarray(sample_from_spec(SAMPLE).brdf(wi, wo, bands.wavelengths))
    expected = (f * np.cos(ti[hit])[:, None]) @ bands.H.T
    got = material.signals.reshape(-1, bands.n_bands)[hit]
    np.testing.assert_allclose(got, expected, rtol=REL_TOL)


def test_progress_reports_every_step_with_an_eta(run):
    r, _, reports = run
    done = [p.steps_done for p in reports if p.state == "running"]
    assert done == list(range(1, len(r.plan.steps) + 1))
    assert reports[-1].state == "done" and reports[-1].fraction == 1.0
    assert all(np.isfinite(p.eta_s) and p.eta_s >= 0 for p in reports)


def test_duration_estimate_bounds_the_simulated_duration(run):
    r, run_dir, _ = run
    timing = TimingModel()
    with Journal(run_dir) as j:
        steps = j.steps()
    simulated = steps[-1][3]                                 # virtual clock at the last commit
    upper = estimate_spectro_duration(r.plan, timing).total_s
    lower = estimate_spectro_duration(r.plan, timing, timing.spectro_min_integration_s).total_s
    assert lower <= simulated <= upper
    assert r.estimate_s == pytest.approx(upper)


# command indices of the M5s: PHOTO, then D5 twice (the baseline), then M5 + D5 per reading
@pytest.mark.parametrize("faults", [{3: "ng", 7: "garble"}, {5: "disconnect"}, {5: "drop"}],
                         ids=["sync-lost+garbled", "port-lost", "timeout"])
def test_spectroradiometer_faults_are_recovered(tmp_path, faults):
    plan = _plan(white_every=10)

    def short_timeout(runner):              # a lost reply is noticed in 1 s, not 30
        runner.dev.spectro.measure_timeout_s = 1.0

    r = run_simulated_spectro(plan, tmp_path, sample=SAMPLE, seed=SEED,
                              faults={"spectro": FaultPlan(at_command=faults)},
                              runner_hook=short_timeout)
    assert r.state == "done", r.error
    assert r.dev.spectro.t.stats.retries >= 1
    assert _close_to_truth(reduce_spectro_run(tmp_path)[1])


def test_persistent_failure_pauses_cleanly_and_resume_completes(tmp_path):
    plan = _plan()
    every_m5 = FaultPlan(rates={"ng": 1.0}, spare=("PHOTO",))    # sync lost, every reading
    r = run_simulated_spectro(plan, tmp_path, sample=SAMPLE, seed=SEED,
                              faults={"spectro": every_m5}, stop_on_fault=True)
    assert r.state == "paused"
    assert "paused at step 0" in r.fault and "sync" in r.fault
    with Journal(tmp_path) as j:
        assert j.done_steps() == set() and j.samples() == []   # nothing recorded wrongly
    r = resume_simulated(tmp_path)
    assert r.state == "done", r.error
    assert r.instrument.name == "spectroradiometer"


def test_abort_keeps_what_was_committed_and_resume_finishes(tmp_path):
    plan, holder = _plan(), []

    def stop_after_two(p):
        if p.steps_done == 2:
            holder[0].abort()

    r = run_simulated_spectro(plan, tmp_path, sample=SAMPLE, seed=SEED,
                              on_progress=stop_after_two, runner_hook=holder.append)
    assert r.state == "aborted"
    with Journal(tmp_path) as j:
        assert j.done_steps() == {0, 1}
    with pytest.raises(RigError, match="incomplete"):
        reduce_spectro_run(tmp_path)
    assert resume_simulated(tmp_path).state == "done"
    with Journal(tmp_path) as j:
        assert [s.step for s in j.samples()] == list(range(len(plan.steps)))


def test_a_camera_run_directory_cannot_become_a_spectroradiometer_run(tmp_path):
    with Journal(tmp_path) as j:
        j.set_meta(plan={"not": "empty"})
    with pytest.raises(RigError, match="holds a camera run"):
        mark_journal(tmp_path)


def test_unknown_instrument_in_the_journal_is_refused(tmp_path):
    from rig.runner import Runner

    with Journal(tmp_path) as j:
        j.set_meta(instrument="bolometer")
    with pytest.raises(RigError, match="unknown instrument 'bolometer'"):
        Runner(_plan(), devices=None, run_dir=tmp_path)


# -- kill -9 of a running spectroradiometer acquisition, then resume -------------------------

_CHILD = textwrap.dedent("""
    import sys
    from rig.plan import make_grid
    from rig.spectro_acquire import run_simulated_spectro, spectro_plan
    plan = spectro_plan(make_grid(45.0, isotropic=True), white_every=2)
    run_simulated_spectro(plan, sys.argv[1], sample="plastic", seed=5,
                          on_progress=lambda p: print("step", p.steps_done, flush=True))
    print("finished", flush=True)
""")


def _kill_child_after(run_dir, n_steps: int) -> bool:
    """Run the acquisition in a child process and SIGKILL it once it committed
    ``n_steps`` steps (the next step is then in progress). True if it finished first."""
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(run_dir)],
                             stdout=subprocess.PIPE, text=True)
    try:
        for line in child.stdout:
            if line.split()[-1] == str(n_steps) or line.startswith("finished"):
                break
        if line.startswith("finished"):
            return True
        os.kill(child.pid, signal.SIGKILL)
        return False
    finally:
        child.wait(60)


def test_kill_9_then_resume_loses_and_duplicates_nothing(tmp_path, run):
    n_steps = len(_plan().steps)
    assert not _kill_child_after(tmp_path, n_steps // 2), "finished before the kill"
    with Journal(tmp_path) as j:
        assert 0 < len(j.done_steps()) < n_steps
    r = resume_simulated(tmp_path)
    assert r.state == "done", r.error
    with Journal(tmp_path) as j:
        assert [(s.step, s.pose) for s in j.samples()] == \
               [(i, s.pose) for i, s in enumerate(r.plan.steps)]
    stored = sorted(p.name for p in (tmp_path / "images").iterdir())
    assert stored == [f"s{i:06d}_spectrum.npy" for i in range(n_steps)]   # no orphans
    resumed = reduce_spectro_run(tmp_path)[1]
    assert _close_to_truth(resumed)
    # the same seeded run without the kill: the same spectra, bit for bit (virtual clock)
    whole = tmp_path.parent / f"{tmp_path.name}_whole"
    r = run_simulated_spectro(_plan(), whole, sample=SAMPLE, seed=SEED)
    assert r.state == "done", r.error
    np.testing.assert_array_equal(reduce_spectro_run(whole)[1].brdf, resumed.brdf)
