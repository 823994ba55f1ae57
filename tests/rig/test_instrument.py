"""The runner measures through an injected instrument and takes the rig's hooks: a scripted
instrument on the simulated stages, and the instrument a journal records."""

import math

import pytest

from rig.errors import RigError
from rig.instrument import StepRecord
from rig.journal import Journal, Sample
from rig.ordering import order_plan
from rig.plan import build_plan, make_grid
from rig.runner import Runner, RunState
from rig.sim.rig import SimRig
from rig.spectroradiometer import SpectroradiometerInstrument, mark_journal
from rig.timing import TimingModel


class ScriptedInstrument:
    """Records what the runner hands it; one sample per band, signal = step index."""

    name = "camera"

    def __init__(self):
        self.begun, self.measured, self.commits = [], [], 0

    def estimate(self, plan) -> float:
        return 123.0

    def begin(self, plan, store, journal, state) -> None:
        self.begun.append(state)

    def measure_step(self, ctx) -> StepRecord:
        self.measured.append((ctx.index, tuple(ctx.target)))
        samples = [Sample(ctx.index, b, ctx.step.pose, float(ctx.index), 0.0, (), 0, ctx.now())
                   for b in ctx.step.bands]
        return StepRecord(samples, [], {"scripted": ctx.index})

    def committed(self) -> None:
        self.commits += 1


@pytest.fixture(scope="module")
def plan():
    return order_plan(build_plan(make_grid(45.0, isotropic=True), (0, 5), white_every=3))


def test_runner_measures_through_the_injected_instrument(plan, tmp_path):
    inst = ScriptedInstrument()
    with SimRig(acceleration=math.inf) as rig:
        devices = rig.connect()
        try:
            r = Runner(plan, devices, tmp_path, instrument=inst, hooks=rig.run_hooks())
            assert r.estimate_s == 123.0
            assert r.run() == RunState.DONE, r.error
            r.journal.close()
        finally:
            devices.close()
    assert [i for i, _ in inst.measured] == list(range(len(plan.steps)))
    assert inst.begun == [None] and inst.commits == len(plan.steps)
    with Journal(tmp_path) as j:
        assert j.last_state()["scripted"] == len(plan.steps) - 1
        assert {(s.step, s.signal) for s in j.samples()} == \
            {(i, float(i)) for i, s in enumerate(plan.steps) for _ in s.bands}


def test_an_instrument_other_than_the_journals_is_refused(plan, tmp_path):
    mark_journal(tmp_path)                       # a spectroradiometer run
    with pytest.raises(RigError, match="holds a spectroradiometer run, not a camera run"):
        Runner(plan, None, tmp_path, instrument=ScriptedInstrument())


def test_a_new_run_records_the_injected_instrument(tmp_path):
    spectro = SpectroradiometerInstrument(None, timing=TimingModel())
    plan = order_plan(build_plan(make_grid(45.0, isotropic=True), (0,)))
    Runner(plan, None, tmp_path, instrument=spectro).journal.close()
    with Journal(tmp_path) as j:
        assert j.meta("instrument") == "spectroradiometer"
