"""The plan editor's estimate counts the samples the run counts (white reference included)."""

import re

import pytest

import spectral
from app.core import rig_session
from app.core.rig_state import PlanModel
from rig.config import RigConfig
from rig.journal import Journal
from rig.simulate import run_simulated

N_BANDS = spectral.BandModel.default().n_bands
PLANS = [dict(step_deg=45.0, bands="1,9", white_every=40),
         dict(step_deg=45.0, bands="1,9", white_every=1),
         dict(step_deg=30.0, bands="1-3", white_every=3),
         dict(step_deg=45.0, theta_max_deg=45.0, bands="2", isotropic=False,
              symmetry="orthotropic", white_every=2)]


def _estimated_samples(text: str) -> int:
    return int(re.search(r"= (\d+) samples", text).group(1))


@pytest.mark.parametrize("values", PLANS)
def test_estimate_and_run_count_the_same_samples(values, tmp_path):
    plan, duration = rig_session.build_plan(PlanModel(**values), RigConfig(), N_BANDS)
    reports = []
    runner = run_simulated(plan, tmp_path, sample="lambert:0.5", sensor_shape=(8, 8),
                           on_progress=reports.append)
    assert runner.state == "done", runner.error
    estimated = _estimated_samples(rig_session.describe(plan, duration))
    assert estimated == plan.n_measurements == reports[-1].samples_total
    with Journal(tmp_path) as j:
        assert reports[-1].samples_done == estimated == len(j.samples())
    assert plan.n_white_samples > 0, "every plan here takes the white reference"
