"""Symmetric plans through the simulated rig: reduction, provenance, the symmetry check, CLI."""

import numpy as np
import pytest

import spectral
from rig.errors import RigWarning
from rig.kinematics import angles_to_vectors
from rig.ordering import order_plan
from rig.plan import build_plan, make_grid
from rig.reduce import reduce_run
from rig.sim import samples
from rig.simulate import run_simulated
from rig.symmetry import CODES, cell_source

BANDS = (1, 8, 14)
SEED = 3
N_VERIFY = 12
# relative difference of a measured cell from the exact band signal: 24x24 ROI shot and read
# noise, 12-bit quantisation (here: median 0.1 %, p95 0.6 %, mirrored and direct cells alike)
MEDIAN_RTOL, P95_RTOL = 0.003, 0.015
Z_RMS_NOISE = (0.5, 2.0)     # z = difference / recorded noise: rms ≈ 1 when the model is right


def _run(tmp_path_factory, sample, symmetry, name):
    plan = order_plan(build_plan(make_grid(45.0), BANDS, symmetry=symmetry, n_verify=N_VERIFY))
    run_dir = tmp_path_factory.mktemp(name)
    r = run_simulated(plan, run_dir, sample=sample, seed=SEED)
    assert r.state == "done", r.error
    return plan, run_dir


@pytest.fixture(scope="module")
def satin_run(tmp_path_factory):
    return _run(tmp_path_factory, "red-satin", "orthotropic", "ortho")


def _relative_to_exact(m, sample="red-satin"):
    ti, pi_, to, po = np.meshgrid(*m.grid.axes.values(), indexing="ij")
    wi, wo = angles_to_vectors(ti, pi_), angles_to_vectors(to, po)
    f = np.asarray(samples.sample_from_spec(sample).brdf(wi, wo, m.band_wavelengths), float)
    exact = (f * np.cos(ti)[..., None]) @ np.asarray(m.H).T
    return np.abs(m.table() - exact) / np.maximum(np.abs(exact), 1e-3 * np.abs(exact).max())


def test_symmetric_run_fills_the_mirrored_cells_with_the_right_signal(satin_run):
    plan, run_dir = satin_run
    m = reduce_run(run_dir)                       # a RigWarning here fails the test
    rel = _relative_to_exact(m)
    mirrored = (plan.cell_pose >= 0) & (plan.cell_mirror > 0)
    assert mirrored.sum() > 0.3 * (plan.cell_pose >= 0).sum()     # 45°: 12 of 13 verified
    for cells in (mirrored, (plan.cell_pose >= 0) & (plan.cell_mirror == 0)):
        assert np.median(rel[cells]) < MEDIAN_RTOL
        assert np.percentile(rel[cells], 95) < P95_RTOL


def test_provenance_says_which_cells_are_mirror_copies(satin_run, tmp_path):
    plan, run_dir = satin_run
    m = reduce_run(run_dir)
    m.save(tmp_path / "m.h5")
    prov = spectral.MeasuredBRDF.load(tmp_path / "m.h5").provenance
    assert prov["symmetry"] == "orthotropic"
    assert prov["cell_source"] == cell_source(plan.cell_pose, plan.cell_mirror)
    assert len(prov["cell_source"]) == plan.cell_pose.size
    for name, code in CODES.items():
        if code:
            assert prov["cells_mirrored"][name] == int(((plan.cell_pose >= 0)
                                                        & (plan.cell_mirror == code)).sum())
    check = prov["symmetry_check"]
    assert check["n_checks"] == len(plan.checks) == N_VERIFY
    assert Z_RMS_NOISE[0] < check["z_rms"] < Z_RMS_NOISE[1] and not check["above_noise"]


def test_a_sample_without_the_symmetry_is_flagged(tmp_path_factory, monkeypatch):
    from tests.rig.test_symmetry import _twisted_satin

    monkeypatch.setitem(samples.SAMPLES, "twisted-satin", _twisted_satin)
    plan, run_dir = _run(tmp_path_factory, "twisted-satin", "orthotropic", "twisted")
    with pytest.warns(RigWarning, match="not confirmed"):
        m = reduce_run(run_dir)
    check = m.provenance["symmetry_check"]
    assert check["above_noise"] and check["z_rms"] > 10 * check["z_limit"]
    # threads at 30° break both mirrors but not the half turn, and the check says which
    per = check["per_element"]
    assert per["mirror_u"] > check["z_limit"] and per["mirror_v"] > check["z_limit"]
    assert per["rot180"] < check["z_limit"]


def test_measure_dry_run_describes_the_symmetric_plan(capsys):
    from app.cli import main

    assert main(["measure", "--simulate", "--symmetry", "orthotropic", "--step", "30",
                 "--bands", "1,8", "--verify", "6", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "symmetry orthotropic:" in out and "+ 6 verification poses" in out
    assert "(mirror_u)" in out and "(rot180)" in out


def test_measure_writes_a_symmetric_material_and_reports_the_check(tmp_path, capsys):
    from app.cli import main

    out = tmp_path / "s.h5"
    assert main(["measure", "--simulate", "--symmetry", "mirror_v", "--step", "45",
                 "--bands", "2", "--verify", "4", "--out", str(out), "--seed", "1"]) == 0
    assert "symmetry check (mirror_v, 4 poses)" in capsys.readouterr().out
    assert spectral.MeasuredBRDF.load(out).provenance["symmetry"] == "mirror_v"
