"""Grazing extrapolation of BRDF tables to θ = 90° (issue 15.3, spectral.brdf.grazing)."""

from __future__ import annotations

import numpy as np
import pytest
from brdf_testing import sampled
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from spectral import BandModel, MeasuredBRDF, SpectralError
from spectral.brdf.angles import angles_to_direction
from spectral.brdf.grazing import (
    EXTRAPOLATIONS,
    FALL_MIN,
    extend_to_horizon,
    horizon_nodes,
    rule_for,
)
from spectral.brdf.grid import AngleGrid
from spectral.brdf.importers import load_rgl_bsdf
from spectral.brdf.importers.rgb_source import rgb_to_bands_matrix
from spectral.brdf.importers.rgl_warp import RGLBRDF
from spectral.brdf.importers.tensor_file import read_tensor_file

DEG = np.pi / 180.0
#: relative jump allowed across the last measured node for a 1e-7 rad step
JUMP_TOL = 1e-5
#: absolute slack for float32 tables in the monotonicity checks
MONO_ATOL = 1e-7
METHODS = ("nearest", "multilinear", "rusinkiewicz")


def _iso85() -> AngleGrid:
    """An isotropic 5° grid stopping at 85° (the RGL importer's old cut, a rig-like table)."""
    t = np.radians(np.arange(0.0, 85.0 + 1e-9, 5.0))
    return AngleGrid("isotropic3d", {"theta_i": t, "theta_o": t,
                                     "dphi": np.radians(np.arange(0.0, 180.0 + 1e-9, 20.0))})


@pytest.fixture(scope="module")
def lobe85():
    return sampled(_iso85(), width=(0.35, 0.35), peak=0.5)


def test_horizon_nodes_split_the_gap_and_end_at_90():
    np.testing.assert_allclose(np.degrees(horizon_nodes(np.radians([75.0, 80.0]))),
                               [82.5, 85, 87.5, 90])
    np.testing.assert_allclose(np.degrees(horizon_nodes(np.radians([60.0, 85.0]))), [87.5, 90])
    np.testing.assert_allclose(np.degrees(horizon_nodes(np.radians([0.0, 84.0]))), [86, 88, 90])
    assert horizon_nodes(np.radians([80.0, 90.0])).size == 0
    assert horizon_nodes(np.radians([80.0, 85.0]))[-1] == np.pi / 2


@pytest.mark.parametrize("method", METHODS)
def test_continuous_at_85_degrees(lobe85, method):
    """The extension keeps the measured nodes: no jump across θ = 85°, along θi or θo."""
    eps = 1e-7
    at = np.array([85 * DEG - eps, 85 * DEG, 85 * DEG + eps])
    for c in (lobe85.evaluate(at, 0.0, 40 * DEG, np.pi, method=method),
              lobe85.evaluate(40 * DEG, 0.0, at, np.pi, method=method)):
        scale = np.abs(c).max()
        assert scale > 0
        assert np.ptp(c, axis=0).max() <= JUMP_TOL * scale


@pytest.mark.parametrize("method", METHODS)
def test_monotone_to_90_degrees(lobe85, method):
    """Along θi from 85° the signal falls monotonically to 0 at the horizon."""
    th = np.linspace(85 * DEG, np.pi / 2 - 1e-9, 40)
    for to in (0.0, 40 * DEG, 80 * DEG, 88 * DEG):
        c = lobe85.evaluate(th, 0.0, to, np.pi, method=method)
        assert np.all(np.isfinite(c)) and np.all(c >= 0)
        assert np.all(np.diff(c, axis=0) <= MONO_ATOL)
        assert np.abs(c[-1]).max() < 1e-6


def test_lambertian_is_exact_to_the_horizon():
    """A Lambertian table (f constant, rule 'constant') gives c = ρ/π cos θi up to 90°."""
    grid = AngleGrid.isotropic3d(10.0)
    ti = grid.nodes()[0]
    table = (0.8 / np.pi) * np.cos(ti)[..., None] * np.ones(3)
    ext, g = extend_to_horizon(table, grid, rule_for({"model": "Lambertian"}))
    th = g["theta_i"]
    np.testing.assert_allclose(ext[:, 3, 5, 0], 0.8 / np.pi * np.cos(th), atol=1e-12)
    assert rule_for({"model": "Lambertian"}) == "constant" and rule_for({}) == "linear"


def test_unknown_rule_is_an_error():
    with pytest.raises(SpectralError, match="unknown grazing extrapolation"):
        extend_to_horizon(np.ones((2, 2, 2, 1)), AngleGrid.isotropic3d(60.0), "cubic")


def test_a_table_at_the_horizon_is_unchanged():
    t = np.radians([0.0, 45.0, 90.0])
    grid = AngleGrid("isotropic3d", {"theta_i": t, "theta_o": t, "dphi": np.radians([0, 180])})
    table = np.ones((3, 3, 2, 1))
    out, g = extend_to_horizon(table, grid)
    assert out is table and g is grid


@settings(max_examples=60, deadline=None)
@given(values=arrays(np.float64, (3, 3, 2, 2), elements=st.floats(0.0, 10.0)),
       last=st.floats(60.0, 88.0), step=st.floats(1.0, 30.0),
       rule=st.sampled_from(sorted(EXTRAPOLATIONS)))
def test_random_tables_extend_bounded_and_monotone(values, last, step, rule):
    """Any non-negative table: measured nodes kept, new nodes end at 90°, finite and ≥ 0,
    c(θi) non-increasing beyond the last node with c = 0 at 90°, θo rows within
    [FALL_MIN, 2] × the last measured row."""
    t = np.radians(np.array([last - 2 * step, last - step, last]).clip(0.0) + [0, 1e-3, 2e-3])
    grid = AngleGrid("isotropic3d", {"theta_i": t, "theta_o": t, "dphi": np.radians([0, 180])})
    ext, g = extend_to_horizon(values, grid, rule)
    n = t.size
    assert g["theta_i"][-1] == np.pi / 2 and g["theta_o"][-1] == np.pi / 2
    np.testing.assert_array_equal(ext[:n, :n], values)
    assert np.all(np.isfinite(ext)) and np.all(ext >= 0)
    beyond_i = ext[n - 1:]
    assert np.all(np.diff(beyond_i, axis=0) <= 1e-9 * (1 + values.max()))
    np.testing.assert_array_equal(ext[-1], 0.0)
    rows_o, last_o = ext[:n, n:], values[:, n - 1:n]
    assert np.all(rows_o >= FALL_MIN * last_o - 1e-9)
    assert np.all(rows_o <= 2.0 * last_o + 1e-9)


# ---------------------------------------------------------------------- RGL import
@pytest.fixture(scope="module")
def rgl_path(data_dir):
    return data_dir / "brdf" / "satin_rosaline_rgb.bsdf"


@pytest.fixture(scope="module")
def rgl(rgl_path):
    return load_rgl_bsdf(rgl_path, bands=BandModel.gaussian_set(8), grid_step_deg=15)


def test_rgl_import_reaches_90_from_the_data(rgl_path, rgl):
    """The imported grid ends at 90°, where the nodes hold the tensor just above the horizon
    (Mitsuba's value at cos θi → 0 is not 0 for this material)."""
    assert rgl.grid["theta_i"][-1] == np.pi / 2 and rgl.grid["theta_o"][-1] == np.pi / 2
    model = RGLBRDF(read_tensor_file(rgl_path))
    th = np.radians(89.99)
    to, dphi = np.radians([30.0, 45.0, 60.0]), np.radians([0.0, 180.0, 90.0])  # nodes
    rgb = model.eval(angles_to_direction(to, dphi), angles_to_direction(th, 0.0))
    expected = rgb @ rgb_to_bands_matrix(BandModel.gaussian_set(8)).T
    got = rgl.evaluate(np.pi / 2 - 1e-9, 0.0, to, dphi)  # the 90° node, from just above
    np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-7)
    assert expected.max() > 0


def test_rgl_round_trip_keeps_the_horizon_table(tmp_path, rgl):
    """Saved and loaded, the imported table evaluates the same, grazing band included."""
    path = tmp_path / "satin.h5"
    rgl.save(path)
    back = MeasuredBRDF.load(path)
    assert back.grid == rgl.grid
    th = np.radians(np.linspace(80.0, 89.999, 25))
    for method in ("multilinear", "rusinkiewicz"):
        np.testing.assert_allclose(back.evaluate(th, 0.0, th[::-1], 1.0, method=method),
                                   rgl.evaluate(th, 0.0, th[::-1], 1.0, method=method),
                                   rtol=1e-6, atol=1e-9)
    assert back.provenance["theta_max_deg"] == 90.0


def test_rgl_old_cut_is_still_available(rgl_path):
    """theta_max_deg=85 (the pre-issue-15 import) stops there; evaluation extrapolates."""
    old = load_rgl_bsdf(rgl_path, bands=BandModel.gaussian_set(8), grid_step_deg=17,
                        theta_max_deg=85.0)
    assert np.degrees(old.grid["theta_i"][-1]) == pytest.approx(85.0)
    assert old.horizon_table()[1]["theta_i"][-1] == np.pi / 2
    with pytest.raises(SpectralError, match="θ max"):
        load_rgl_bsdf(rgl_path, theta_max_deg=95.0)


def test_kernel_uniform_run_matches_the_reference():
    """The 20° grid + 85°, 90°: the kernel locates the 0..80° run directly and searches the
    tail; it agrees with the numpy reference at the nodes, the run's end and in the tail."""
    from spectral.render import kernels

    if not kernels.AVAILABLE:
        pytest.skip("numba not installed")
    b = sampled(AngleGrid.full4d(20.0), width=(0.2, 0.3))
    th = np.radians(np.concatenate([np.arange(0.0, 90.1, 5.0), [80 - 1e-9, 80 + 1e-9, 89.9]]))
    rng = np.random.default_rng(3)
    ti, to = np.meshgrid(th, th[::-1])
    ti, to = ti.ravel(), to.ravel()
    pi, po = rng.uniform(0, 2 * np.pi, ti.size), rng.uniform(0, 2 * np.pi, ti.size)
    interp = b.interpolator("multilinear")
    fast = b.evaluate(ti, pi, to, po)
    interp.use_kernel = False
    try:
        ref = b.evaluate(ti, pi, to, po)
    finally:
        interp.use_kernel = True
    assert interp.axes[0].prefix[1] == pytest.approx(np.radians(80.0))
    np.testing.assert_allclose(fast, ref, rtol=1e-6, atol=1e-12)
