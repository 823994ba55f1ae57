"""A resume always completes in one go (issue 14): random small plans, random kill points.

A kill is simulated in-process by raising :class:`Kill` (a ``BaseException``, as nothing
of the rig may catch it as a fault) from the image store or the journal at a chosen
point; the runner is then discarded, and a new one resumes from the run directory alone
(what a ``kill -9`` leaves). Kill points: inside a step's band measurement (white
reference steps included), on a dark-frame or raw-frame write, just before the step's
journal commit, and between the journal commit and the next store write. One case kills
a real child process with SIGKILL at such points. Each case checks that one resume ends
``done`` and that the journal and the reduced material equal the uninterrupted run's,
bit for bit.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rig.camera_acquire import CameraInstrument
from rig.errors import RigError
from rig.journal import Journal
from rig.ordering import order_plan
from rig.plan import HDRPolicy, build_plan, make_grid
from rig.reduce import reduce_run
from rig.simulate import resume_simulated, run_simulated
from rig.store import ImageStore

SEED = 3
#: single exposure: no bracketing (HDR off)
NO_HDR = HDRPolicy(start_s=0.05, min_s=0.05, max_s=0.05, max_frames=1)


class Kill(BaseException):
    """Stands for the process dying at this instant."""


def small_plan(step_deg: float, white_every: int, hdr: bool, symmetry: str, bands):
    """An ordered plan kept small: theta up to one step; ``symmetry`` "isotropic" (folded
    grid), "orthotropic" (full4d grid, mirrors folded) or "none" (full4d, nothing folded)."""
    grid = make_grid(step_deg, theta_max_deg=step_deg, isotropic=symmetry == "isotropic")
    sym = "orthotropic" if symmetry == "orthotropic" else "none"
    return order_plan(build_plan(grid, bands, white_every=white_every, symmetry=sym,
                                 hdr=HDRPolicy() if hdr else NO_HDR))


def signature(run_dir):
    """Everything the journal recorded of the measurement (samples, steps, darks)."""
    with Journal(run_dir) as j:
        return j.samples(), j.steps(), j.darks()


def material(run_dir):
    m = reduce_run(run_dir)
    return np.asarray(m.signals)


class KillAt:
    """Patch the store and the journal so that the ``n``-th event of ``kind`` raises Kill.

    kind: "band" (step ``n``'s last band, inside the step), "put" (``n``-th store write:
    dark or raw frame), "before_commit" / "after_commit" (the ``n``-th journal commit).
    """

    def __init__(self, monkeypatch, kind: str, n: int):
        self.kind, self.n, self.count, self.fired = kind, n, 0, False
        put, commit, band = ImageStore.put, Journal.commit_step, CameraInstrument._measure_band
        me = self

        def fire():
            me.fired = True
            raise Kill(f"{kind} {n}")

        def patched_put(store, name, array):
            if kind == "put":
                me.count += 1
                if me.count == n:
                    fire()
            return put(store, name, array)

        def patched_commit(journal, *a, **kw):
            me.count += kind in ("before_commit", "after_commit")
            if kind == "before_commit" and me.count == n:
                fire()
            commit(journal, *a, **kw)
            if kind == "after_commit" and me.count == n:
                fire()

        def patched_band(inst, ctx, b):
            if kind == "band" and ctx.index == n and b == ctx.step.bands[-1]:
                fire()
            return band(inst, ctx, b)

        monkeypatch.setattr(ImageStore, "put", patched_put)
        monkeypatch.setattr(Journal, "commit_step", patched_commit)
        monkeypatch.setattr(CameraInstrument, "_measure_band", patched_band)


def run_killed(monkeypatch, plan, run_dir, kind: str, n: int) -> bool:
    """Run ``plan`` into ``run_dir`` until the kill point; True if the kill happened."""
    with monkeypatch.context() as mp:
        killer = KillAt(mp, kind, n)
        try:
            run_simulated(plan, run_dir, sample="red-satin", seed=SEED, store_images=True)
        except Kill:
            pass
    return killer.fired


plans = st.builds(small_plan, st.floats(20.0, 45.0), st.integers(1, 50), st.booleans(),
                  st.sampled_from(("isotropic", "orthotropic", "none")),
                  st.sampled_from(((0,), (0, 9)))).filter(lambda p: len(p.steps) <= 90)
#: kill points per example (a plan is measured uninterrupted once, then killed this often)
KILLS_PER_PLAN = 3
#: kill points tried across the property test (asserted below: >= 30 with their kinds)
TRIED: list[tuple[str, bool]] = []


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                 HealthCheck.filter_too_much])
@given(plan=plans, data=st.data())
def test_one_resume_completes_bit_identical(tmp_path_factory, monkeypatch, plan, data):
    ref_dir = tmp_path_factory.mktemp("ref")
    assert run_simulated(plan, ref_dir, sample="red-satin", seed=SEED,
                         store_images=True).state == "done"
    ref, ref_material = signature(ref_dir), material(ref_dir)
    whites = [i for i, s in enumerate(plan.steps) if s.is_white]
    n_steps = len(plan.steps)
    n_puts = sum(1 for d in ("images", "darks") for _ in (ref_dir / d).iterdir())
    for _ in range(KILLS_PER_PLAN):
        kind = data.draw(st.sampled_from(("band", "white", "put", "before_commit",
                                          "after_commit")))
        if kind == "white":
            kind, n = "band", data.draw(st.sampled_from(whites))
        elif kind == "band":
            n = data.draw(st.integers(0, n_steps - 1))
        elif kind == "put":
            n = data.draw(st.integers(1, n_puts))
        else:
            n = data.draw(st.integers(1, n_steps - 1))
        run_dir = tmp_path_factory.mktemp("killed")
        killed = run_killed(monkeypatch, plan, run_dir, kind, n)
        assert killed, (kind, n)
        TRIED.append((kind, n in whites if kind == "band" else False))
        r = resume_simulated(run_dir)
        assert r.state == "done", (kind, n, killed, r.fault, r.error)
        assert signature(run_dir) == ref, (kind, n)
        assert np.array_equal(material(run_dir), ref_material, equal_nan=True), (kind, n)


def test_the_property_tried_enough_kill_points():
    """Runs after the property test (file order): at least 30 kill points, some of them
    inside white-reference steps and between the journal commit and the store write."""
    if not TRIED:
        pytest.skip("run with test_one_resume_completes_bit_identical")
    kinds = {k for k, _ in TRIED}
    assert len(TRIED) >= 30, len(TRIED)
    assert {"band", "after_commit", "before_commit", "put"} <= kinds, kinds
    assert any(white for _, white in TRIED)


def test_error_after_a_committed_step_does_not_run_it_again(tmp_path, monkeypatch):
    """The root cause of the duplicate-step pause: a RigError surfacing after the step's
    row was committed made the retry measure and commit the same step again. Now the
    journal says the step is done and the run goes on."""
    plan = small_plan(45.0, 3, True, "isotropic", (0,))
    commit, calls = Journal.commit_step, []

    def commit_then_fail(journal, step, *a, **kw):
        calls.append(step)
        commit(journal, step, *a, **kw)
        if step == 2 and calls.count(2) == 1:
            raise RigError("the commit's acknowledgement was lost")

    monkeypatch.setattr(Journal, "commit_step", commit_then_fail)
    r = run_simulated(plan, tmp_path, sample="red-satin", seed=SEED, stop_on_fault=True)
    assert r.state == "done", r.fault
    assert calls == list(range(len(plan.steps)))       # every step committed exactly once


_CHILD = textwrap.dedent("""
    import os, signal, sys
    from rig.journal import Journal
    from rig.camera_acquire import CameraInstrument
    sys.path.insert(0, os.path.dirname(sys.argv[1]))
    from test_resume_property import SEED, small_plan
    from rig.simulate import run_simulated
    kind, n = sys.argv[3], int(sys.argv[4])
    commit, band = Journal.commit_step, CameraInstrument._measure_band
    count = [0]
    def killing_commit(journal, *a, **kw):
        commit(journal, *a, **kw)
        count[0] += 1
        if kind == "after_commit" and count[0] == n:
            os.kill(os.getpid(), signal.SIGKILL)
    def killing_band(inst, ctx, b):
        if kind == "band" and ctx.index == n and b == ctx.step.bands[-1]:
            os.kill(os.getpid(), signal.SIGKILL)
        return band(inst, ctx, b)
    Journal.commit_step, CameraInstrument._measure_band = killing_commit, killing_band
    plan = small_plan(30.0, 4, True, "isotropic", (0, 9))
    run_simulated(plan, sys.argv[2], sample="red-satin", seed=SEED, store_images=True)
""")


@pytest.mark.parametrize("kind", ["after_commit", "band"])
def test_real_sigkill_then_one_resume(tmp_path, kind):
    plan = small_plan(30.0, 4, True, "isotropic", (0, 9))
    whites = [i for i, s in enumerate(plan.steps) if s.is_white]
    n = 3 if kind == "after_commit" else whites[1]       # band: inside a white step
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.run([sys.executable, "-c", _CHILD, __file__, str(tmp_path / "k"), kind,
                           str(n)], env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == -9, proc.stderr[-2000:]
    with Journal(tmp_path / "k") as j:
        assert 0 < len(j.done_steps()) < len(plan.steps)
    assert resume_simulated(tmp_path / "k").state == "done"
    assert run_simulated(plan, tmp_path / "ref", sample="red-satin", seed=SEED,
                         store_images=True).state == "done"
    assert signature(tmp_path / "k") == signature(tmp_path / "ref")
    assert np.array_equal(material(tmp_path / "k"), material(tmp_path / "ref"), equal_nan=True)
