"""kill -9 of a running simulated acquisition at random points, then resume: nothing lost,
nothing duplicated, and the same samples (bit for bit) as an uninterrupted seeded run."""

import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from rig.journal import Journal
from rig.sim.faults import LampDrift
from rig.simulate import resume_simulated, run_simulated

SEED = 11
DRIFT = dict(rate_per_hour=0.05, wander=0.01, period_s=600.0, seed=2)

_PLAN = """
from rig.ordering import order_plan
from rig.plan import build_plan, make_grid
plan = order_plan(build_plan(make_grid(45.0, isotropic=True), (0, 6, 12), white_every=2))
"""

_CHILD = textwrap.dedent(_PLAN + """
import sys
from rig.sim.faults import LampDrift
from rig.simulate import resume_simulated, run_simulated
run_dir, resume = sys.argv[1], sys.argv[2] == "resume"
def progress(p):
    print("step", p.steps_done, flush=True)
kw = dict(on_progress=progress)
if resume:
    resume_simulated(run_dir, **kw)
else:
    run_simulated(plan, run_dir, sample="red-satin", seed=SEED_, lamp_drift=LampDrift(**DRIFT_),
                  store_images=True, **kw)
print("finished", flush=True)
""").replace("SEED_", str(SEED)).replace("DRIFT_", repr(DRIFT))


def _plan():
    ns = {}
    exec(_PLAN, ns)
    return ns["plan"]


def _run_child(run_dir, mode, kill_after_steps, extra_lines):
    """Start the child; SIGKILL it once it reported ``kill_after_steps`` steps plus a few
    more output lines' worth of work (so the kill lands inside a step). True if it finished."""
    proc = subprocess.Popen([sys.executable, "-c", _CHILD, str(run_dir), mode],
                            stdout=subprocess.PIPE, text=True)
    try:
        for line in proc.stdout:
            if line.startswith("finished"):
                return True
            if line.startswith("step") and int(line.split()[1]) >= kill_after_steps:
                for _ in range(extra_lines):
                    proc.stdout.readline()
                os.kill(proc.pid, signal.SIGKILL)
                return False
        return False
    finally:
        proc.wait(60)


def _signature(run_dir):
    with Journal(run_dir) as j:
        return [(s.step, s.band, s.pose, s.signal, s.var, s.exposures, s.timestamp)
                for s in j.samples()], j.steps()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("reference")
    r = run_simulated(_plan(), run_dir, sample="red-satin", seed=SEED,
                      lamp_drift=LampDrift(**DRIFT), store_images=True)
    assert r.state == "done", r.error
    return _signature(run_dir)


@pytest.mark.parametrize("trial", range(2))
def test_kill_9_then_resume_gives_the_uninterrupted_result(tmp_path, reference, trial):
    # one child process per trial (each pays the interpreter start-up); resume in-process
    rng = np.random.default_rng(trial)
    n_steps = len(_plan().steps)
    finished = _run_child(tmp_path, "start", int(rng.integers(1, n_steps - 1)),
                          int(rng.integers(0, 3)))
    assert not finished, "the child finished before it could be killed"
    with Journal(tmp_path) as j:
        assert 0 < len(j.done_steps()) < n_steps
    r = resume_simulated(tmp_path)
    assert r.state == "done", r.error
    samples, steps = _signature(tmp_path)
    ref_samples, ref_steps = reference
    # nothing lost, nothing duplicated
    assert [s[:2] for s in samples] == [s[:2] for s in ref_samples]
    # the same values: per-frame seeds and the restored simulated world
    assert samples == ref_samples
    assert [s[:2] for s in steps] == [s[:2] for s in ref_steps]


def test_resumed_material_equals_uninterrupted_material(tmp_path, reference):
    from rig.reduce import reduce_run

    plan = _plan()
    holder = []

    def stop_after_three(p):
        if p.steps_done == 3:
            holder[0].abort()

    run_simulated(plan, tmp_path / "a", sample="red-satin", seed=SEED,
                  lamp_drift=LampDrift(**DRIFT), store_images=True,
                  on_progress=stop_after_three, runner_hook=holder.append)
    assert resume_simulated(tmp_path / "a").state == "done"
    assert _signature(tmp_path / "a")[0] == reference[0]
    m = reduce_run(tmp_path / "a")
    assert np.all(np.isfinite(m.signals)) and m.signals.shape[-1] == 3
