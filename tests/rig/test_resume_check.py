"""A run continues only on the rig its journal recorded: same sample, plan and instrument
(rig.resume.check_resume, called by every Runner on a journal that holds a plan)."""

import pytest

from rig.errors import ResumeMismatch
from rig.journal import Journal
from rig.ordering import order_plan
from rig.plan import build_plan, make_grid
from rig.resume import check_resume
from rig.simulate import resume_simulated, run_simulated
from tests.rig.conftest import stop_after


def _plan(bands=(0, 8)):
    return order_plan(build_plan(make_grid(45.0, isotropic=True), bands, white_every=2))


@pytest.fixture
def stopped(tmp_path):
    """A simulated run of 'plastic' aborted after its first step."""
    r = run_simulated(_plan(), tmp_path, sample="plastic", runner_hook=stop_after(1))
    assert r.state == "aborted"
    return tmp_path


def _kept(run_dir):
    with Journal(run_dir) as j:
        return j.done_steps(), len(j.samples())


def test_resume_with_another_sample_is_refused_in_the_operators_words(stopped):
    before = _kept(stopped)
    with pytest.raises(ResumeMismatch) as info:
        resume_simulated(stopped, sample="lambert:0.5")
    assert str(info.value) == ("This run measured sample 'plastic'; the rig now holds "
                               "'lambert:0.5'. Load the original sample or start a new run.")
    assert info.value.field == "sample"
    assert _kept(stopped) == before, "the journal is left as it was"


def test_resume_with_another_plan_is_refused_naming_what_differs(stopped):
    with pytest.raises(ResumeMismatch) as info:
        run_simulated(_plan(bands=(0, 4)), stopped, sample="plastic")
    assert info.value.field == "plan"
    assert "bands" in str(info.value) and "start a new run" in str(info.value)


def test_resume_with_another_instrument_is_refused(stopped):
    with Journal(stopped) as j, pytest.raises(
            ResumeMismatch, match="measured with the camera; the rig now measures with the "
                                  "spectroradiometer") as info:
        check_resume(j, plan=_plan(), sample="plastic", instrument="spectroradiometer")
    assert info.value.field == "instrument"


def test_resume_with_the_recorded_sample_completes(stopped):
    r = resume_simulated(stopped, sample="plastic")
    assert r.state == "done"
    assert _kept(stopped)[0] == set(range(len(_plan().steps)))


def test_resume_with_another_configuration_is_refused_naming_the_section(stopped):
    import dataclasses

    from rig.config import RigConfig
    from rig.plan import HDRPolicy

    config = dataclasses.replace(RigConfig(), hdr=HDRPolicy(factor=2.0))
    before = _kept(stopped)
    with pytest.raises(ResumeMismatch, match=r"another rig configuration \(\[hdr\] differs\)"):
        run_simulated(_plan(), stopped, sample="plastic", config=config)
    assert _kept(stopped) == before


def test_a_new_run_is_bound_in_one_transaction_before_its_first_step(tmp_path):
    from rig.rundir import config_digest

    def abort_at_once(runner):
        runner.abort()

    run_simulated(_plan(), tmp_path, sample="plastic", runner_hook=abort_at_once)
    with Journal(tmp_path) as j:
        assert j.done_steps() == set()
        assert j.meta("plan") == _plan().to_dict() | j.meta("plan")
        assert j.meta("instrument") == "camera" and j.meta("sample") == "plastic"
        assert j.meta("config_digest") == config_digest(j.meta("config"))
