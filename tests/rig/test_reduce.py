"""Reduction to the material file: white calibration, drift correction, grid fill, VMSC path."""

import numpy as np
import pytest

import spectral
from rig.errors import RigError
from rig.ordering import order_plan
from rig.plan import build_plan, make_grid
from rig.reduce import drift_reference, reduce_run, spectra_to_signals, white_expected
from rig.sim.faults import LampDrift
from rig.simulate import run_simulated

BANDS = (1, 8, 14)
REFLECTANCE = 0.4
CAL_TOL = 0.01          # relative: shot/read noise of a 24x24 ROI and 12-bit quantisation
DRIFT = LampDrift(rate_per_hour=2.0)     # 2 %/min: far more than a real lamp


def _lambert_expected(m, plan):
    """c = H (ρ/π cos θi) for every cell."""
    ti = plan.grid.cell_angles()[0]
    white = np.asarray(m.H) @ np.full(m.H.shape[1], REFLECTANCE / np.pi)
    return white * np.cos(ti)[..., None]


@pytest.fixture(scope="module")
def lambert_run(tmp_path_factory):
    plan = order_plan(build_plan(make_grid(45.0, isotropic=True), BANDS, white_every=2))
    run_dir = tmp_path_factory.mktemp("lambert")
    r = run_simulated(plan, run_dir, sample=f"lambert:{REFLECTANCE}", seed=2, lamp_drift=DRIFT)
    assert r.state == "done", r.error
    return plan, run_dir


def test_lambertian_material_matches_the_analytic_signal(lambert_run, tmp_path):
    plan, run_dir = lambert_run
    m = reduce_run(run_dir)
    assert m.grid.kind == "isotropic3d" and m.isotropic
    assert m.signals.shape == plan.grid.shape + (3,)
    np.testing.assert_allclose(m.signals, _lambert_expected(m, plan), rtol=CAL_TOL)
    assert m.provenance["cells_filled_nearest"] == int((plan.cell_pose < 0).sum())
    m.save(tmp_path / "m.h5")
    back = spectral.MeasuredBRDF.load(tmp_path / "m.h5")
    np.testing.assert_array_equal(back.signals, m.signals)
    assert back.provenance["plan_order"] == plan.order


def test_drift_correction_removes_the_lamp_drift(lambert_run):
    plan, run_dir = lambert_run
    report = reduce_run(run_dir).provenance["calibration"]
    # the white reference saw the drift...
    assert min(report["white_drift_peak_to_peak"]) > 3 * CAL_TOL
    # ...and the corrected material does not (previous test: within CAL_TOL)


def test_white_expected_of_a_perfect_diffuser():
    H = np.array([[1.0, 2.0], [0.5, 0.0]])
    np.testing.assert_allclose(white_expected(H, np.ones(2), 0.0), [3 / np.pi, 0.5 / np.pi])
    np.testing.assert_allclose(white_expected(H, np.ones(2), np.pi / 3),
                               [1.5 / np.pi, 0.25 / np.pi])


def test_drift_reference_interpolates_and_holds_at_the_ends():
    np.testing.assert_allclose(drift_reference([0.0, 5.0, 20.0], [10.0, 0.0], [2.0, 1.0]),
                               [1.0, 1.5, 2.0])


def test_spectroradiometer_path_through_vmsc():
    wl = np.linspace(400, 700, 7)
    H = np.eye(7)[:3]
    E = np.linspace(1.0, 2.0, 7)                 # lamp irradiance
    rho_w, ti_w = np.full(7, 0.99), 0.0
    f_cos = np.linspace(0.1, 0.2, 7)            # sample f cos θi
    c = spectra_to_signals(E * f_cos, E * rho_w * np.cos(ti_w) / np.pi, rho_w, ti_w, H)
    np.testing.assert_allclose(c, f_cos[:3], rtol=1e-12)
    assert wl.size == 7


def test_incomplete_runs_are_refused(tmp_path):
    plan = order_plan(build_plan(make_grid(45.0, isotropic=True), BANDS))
    holder = []

    def stop(p):
        if p.steps_done == 2:
            holder[0].abort()

    run_simulated(plan, tmp_path, sample="lambert:0.5", seed=1, on_progress=stop,
                  runner_hook=holder.append)
    with pytest.raises(RigError, match="incomplete"):
        reduce_run(tmp_path)
