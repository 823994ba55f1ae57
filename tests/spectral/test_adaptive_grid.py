"""Adaptive half/difference grids (issue 15.4): node placement, the file round trip, and
the highlight they keep on the shared RGL files."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spectral import AngleGrid, BandModel, MeasuredBRDF, SpectralError
from spectral.brdf import adaptive_grid as ag
from spectral.brdf.angles import angles_to_direction, half_diff_to_angles
from spectral.brdf.importers import load_rgl_bsdf
from spectral.brdf.importers.rgb_source import rgb_to_bands_matrix
from spectral.brdf.importers.rgl_warp import RGLBRDF
from spectral.brdf.importers.tensor_file import read_tensor_file
from spectral.brdf.interp_grid import Multilinear
from spectral.render import kernels

#: node angle round trip (radians): float64 trigonometry
ANGLE_ATOL = 1e-7
#: table values at the nodes are reproduced to float32 rounding
NODE_RTOL = 1e-5
#: compiled half/difference angles vs numpy's (radians): float64 rounding of the turned frame
KERNEL_ATOL = 1e-12


@pytest.fixture(scope="module")
def bands():
    return BandModel.gaussian_set(8)


@pytest.fixture(scope="module")
def satin_path(data_dir):
    return data_dir / "brdf" / "satin_rosaline_rgb.bsdf"


@pytest.fixture(scope="module")
def satin(satin_path, bands):
    return load_rgl_bsdf(satin_path, bands=bands)


# ------------------------------------------------------------------ node placement
@given(st.floats(0.05, 60.0))
def test_theta_h_nodes_resolve_the_lobe_and_cover_the_range(hwhm):
    th = np.degrees(ag.theta_h_nodes(hwhm))
    steps = np.diff(th)
    assert th[0] == 0.0 and th[-1] == pytest.approx(ag.THETA_H_MAX_DEG)
    assert np.all(steps > 0)
    assert np.all(steps <= 1.5 * ag.THETA_H_STEP_MAX_DEG + 1e-9)  # the last cell may be merged
    inside = th[1:] <= hwhm
    # NODES_PER_HWHM spacings inside the half width (or the maximum step, if smaller)
    assert np.allclose(steps[inside], min(hwhm / ag.NODES_PER_HWHM, ag.THETA_H_STEP_MAX_DEG))


@given(st.floats(0.05, 30.0), st.floats(1.01, 4.0))
def test_a_narrower_lobe_never_gets_fewer_nodes(hwhm, factor):
    assert ag.theta_h_nodes(hwhm).size >= ag.theta_h_nodes(hwhm * factor).size


def test_no_lobe_gets_the_maximum_step_and_bad_widths_are_refused():
    th = np.degrees(ag.theta_h_nodes(None))
    assert np.allclose(np.diff(th)[:-1], ag.THETA_H_STEP_MAX_DEG)
    with pytest.raises(SpectralError, match="half width"):
        ag.theta_h_nodes(0.0)


@pytest.mark.parametrize("sigma", [0.5, 2.0, 8.0])
def test_profile_hwhm_of_a_gaussian_on_a_floor(sigma):
    th = np.linspace(0.0, 60.0, 4001)
    y = 0.3 + 5.0 * np.exp(-0.5 * (th / sigma) ** 2)
    assert ag.profile_hwhm_deg(th, y) == pytest.approx(sigma * np.sqrt(2 * np.log(2)), rel=1e-3)
    assert ag.profile_hwhm_deg(th, np.full_like(th, 2.0)) is None  # flat: no lobe


# ------------------------------------------------------------------ the grid kind
@settings(max_examples=30, deadline=None)
@given(st.floats(0.1, 20.0))
def test_node_angles_map_back_to_the_nodes(hwhm):
    grid = ag.halfdiff_grid(hwhm)
    ti, pi, to, po = grid.nodes()
    above = (ti < 1.5) & (to < 1.5)
    coords = grid.coordinates(ti[above], pi[above], to[above], po[above])
    mesh = np.meshgrid(*(grid[n] for n in grid.names), indexing="ij")
    th, td, pd = (m[above] for m in mesh)
    assert np.allclose(coords[0], th, atol=ANGLE_ATOL)
    assert np.allclose(coords[1], td, atol=ANGLE_ATOL)
    # φd is undefined at θd = 0 (d is h itself) and, for the frame, at θh = 0 (h is the
    # normal: φh is arbitrary); the table averages those rows over φd
    defined = (td > 1e-6) & (th > 1e-6)
    assert np.allclose(coords[2][defined], pd[defined], atol=1e-6)


def test_multilinear_reproduces_a_halfdiff_table_at_its_nodes():
    grid = ag.halfdiff_grid(3.0)
    rng = np.random.default_rng(1)
    table = rng.uniform(0.1, 1.0, grid.shape + (2,))
    table[0] = table[0, :, :1]          # θh = 0: an isotropic f does not depend on φd
    table[:, 0] = table[:, 0, :1]       # θd = 0: φd undefined
    m = MeasuredBRDF(table, grid, np.array([400.0, 700.0]), np.ones((2, 2)),
                     np.array([450.0, 650.0]), isotropic=True)
    ti, pi, to, po = grid.nodes()
    above = (ti < 1.5) & (to < 1.5)
    got = m.evaluate(ti[above], pi[above], to[above], po[above])
    assert np.allclose(got, table[above], rtol=NODE_RTOL)
    assert np.all(m.evaluate(1.6, 0.0, 0.3, 0.0) == 0)   # below the horizon: 0


def test_halfdiff_grid_needs_an_isotropic_table():
    grid = ag.halfdiff_grid(None)
    m = MeasuredBRDF(np.ones(grid.shape + (2,)), grid, np.array([400.0, 700.0]),
                     np.ones((2, 2)), np.array([450.0, 650.0]), isotropic=False)
    with pytest.raises(SpectralError, match="halfdiff3d grid needs isotropic=True"):
        m.validate()


# ------------------------------------------------------------------ the material file
def test_adaptive_grid_round_trip(tmp_path, satin):
    path = tmp_path / "satin.h5"
    satin.save(path)
    back = MeasuredBRDF.load(path)
    assert back.grid == satin.grid and back.grid.kind == "halfdiff3d"
    assert back.grid.rule == satin.grid.rule and "lobe HWHM" in back.grid.rule
    assert back.format_version == "1.1"
    assert np.array_equal(back.signals, satin.signals)
    rng = np.random.default_rng(2)
    angles = (rng.uniform(0, 1.5, 500), rng.uniform(0, 6.28, 500),
              rng.uniform(0, 1.5, 500), rng.uniform(0, 6.28, 500))
    assert np.array_equal(back.evaluate(*angles), satin.evaluate(*angles))


def test_regular_grid_files_stay_version_1_0(tmp_path, satin_path, bands):
    regular = load_rgl_bsdf(satin_path, bands=bands, grid_step_deg=15)
    regular.save(tmp_path / "r.h5")
    back = MeasuredBRDF.load(tmp_path / "r.h5")
    assert back.format_version == "1.0" and back.grid.rule == "" and back.grid == regular.grid
    with h5py.File(tmp_path / "r.h5", "r") as f:
        assert "rule" not in f["grid"].attrs


def test_a_halfdiff_file_claiming_version_1_0_is_refused(tmp_path, satin):
    path = tmp_path / "satin.h5"
    satin.save(path)
    with h5py.File(path, "r+") as f:
        f.attrs["format_version"] = "1.0"
    with pytest.raises(SpectralError, match=r"satin.h5: grid kind 'halfdiff3d' needs format "
                                            r"version >= 1.1, file says 1.0"):
        MeasuredBRDF.load(path)


def test_a_non_text_rule_is_refused(tmp_path, satin):
    path = tmp_path / "satin.h5"
    satin.save(path)
    with h5py.File(path, "r+") as f:
        f["grid"].attrs["rule"] = np.arange(3)
    with pytest.raises(SpectralError, match="satin.h5"):
        MeasuredBRDF.load(path)


# ------------------------------------------------------------------ the highlight it keeps
def _near_specular_pairs(n: int, theta_h_max: float):
    rng = np.random.default_rng(3)
    th = theta_h_max * rng.uniform(0, 1, n)
    td = rng.uniform(0.05, 1.0, n)
    ti, pi, to, po = half_diff_to_angles(th, rng.uniform(0, 6.28, n), td, rng.uniform(0, 6.28, n))
    keep = (ti < 1.4) & (to < 1.4)
    return ti[keep], pi[keep], to[keep], po[keep]


def test_satin_highlight_is_kept_within_twice_the_5_degree_table(satin_path, bands, satin):
    regular = load_rgl_bsdf(satin_path, bands=bands, grid_step_deg=5)
    assert satin.grid.size <= 2 * regular.grid.size
    ti, pi, to, po = _near_specular_pairs(4000, np.radians(4.0))
    rgb = RGLBRDF(read_tensor_file(satin_path)).eval(angles_to_direction(to, po),
                                                     angles_to_direction(ti, pi))
    exact = np.maximum(rgb @ rgb_to_bands_matrix(bands).T, 0)
    err = {name: np.abs(m.evaluate(ti, pi, to, po) - exact).sum(-1) / exact.sum(-1)
           for name, m in (("adaptive", satin), ("regular", regular))}
    # the regular grid's relative error at the highlight is several times the adaptive one's
    assert np.percentile(err["adaptive"], 95) < 0.5 * np.percentile(err["regular"], 95)


# ------------------------------------------------------------------ the compiled lookup
angle = st.floats(0.0, 1.55)
azimuth = st.floats(0.0, 6.283)


@pytest.mark.skipif(not kernels.AVAILABLE, reason="numba not installed")
@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(angle, azimuth, angle, azimuth), min_size=1, max_size=40))
def test_compiled_half_diff_coordinates_match_the_reference(rows):
    ti, pi, to, po = (np.array(c) for c in zip(*rows, strict=True))
    ref = ag.halfdiff_grid(None).coordinates(ti, pi, to, po)
    out = tuple(np.empty_like(pi) for _ in range(3))
    kernels.halfdiff_rows(0, ti.size, ti, pi, to, po, *out)
    assert np.allclose(out[0], ref[0], rtol=0, atol=KERNEL_ATOL)
    assert np.allclose(out[1], ref[1], rtol=0, atol=KERNEL_ATOL)
    # the kernel works in the frame turned to φi = 0: φd agrees wherever it is defined (it is
    # not where h is the normal, θh = 0, nor where d is h, θd = 0)
    defined = (ref[0] > 1e-4) & (ref[1] > 1e-4)
    assert np.allclose(out[2][defined], ref[2][defined], rtol=0, atol=1e-9)


@pytest.mark.skipif(not kernels.AVAILABLE, reason="numba not installed")
def test_kernel_and_numpy_lookups_agree_on_satin(satin):
    rng = np.random.default_rng(4)
    q = [rng.uniform(0, 1.5, 3000), rng.uniform(0, 6.28, 3000),
         rng.uniform(0, 1.5, 3000), rng.uniform(0, 6.28, 3000)]
    compiled = satin.interpolator("multilinear")(*q)
    reference = Multilinear(satin.table(), satin.grid)
    reference.use_kernel = False
    assert np.allclose(compiled, reference(*q), rtol=NODE_RTOL, atol=1e-7)


def test_rusinkiewicz_on_a_halfdiff_table_is_its_multilinear_lookup(satin):
    q = (np.array([0.3, 0.9]), np.array([0.0, 1.0]), np.array([0.3, 0.5]), np.array([np.pi, 4.0]))
    assert np.array_equal(satin.evaluate(*q, method="rusinkiewicz"), satin.evaluate(*q))


_rule_text = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"),
                     max_size=200)


@settings(max_examples=25, deadline=None)
@given(_rule_text, st.floats(0.2, 30.0))
def test_any_rule_text_and_node_set_round_trips(tmp_path_factory, rule, hwhm):
    g = ag.halfdiff_grid(hwhm)
    grid = type(g)(g.kind, dict(g.axes), rule)
    table = np.random.default_rng(5).uniform(0, 1, grid.shape + (2,)).astype(np.float32)
    m = MeasuredBRDF(table, grid, np.array([400.0, 700.0]), np.ones((2, 2)),
                     np.array([450.0, 650.0]), isotropic=True)
    path = tmp_path_factory.mktemp("rule") / "m.h5"
    m.save(path)
    back = MeasuredBRDF.load(path)
    assert back.grid == grid and back.grid.rule == rule
    assert np.array_equal(back.signals, table)


def test_files_written_before_1_1_read_as_before():
    from spectral.brdf.library import LIBRARY_DIR

    old = MeasuredBRDF.load(LIBRARY_DIR / "metal.h5")   # written by the 1.0 writer
    assert old.format_version == "1.0" and old.grid.kind == "isotropic3d" and old.grid.rule == ""


@given(st.one_of(st.none(), st.floats(0.01, 80.0)))
def test_the_adaptive_table_never_exceeds_twice_the_5_degree_one(hwhm):
    grid = ag.halfdiff_grid(hwhm)
    assert grid.size <= ag.MAX_CELLS == 2 * AngleGrid.isotropic3d(5.0, 85.0).size
    if hwhm is not None and hwhm / ag.NODES_PER_HWHM <= ag.THETA_H_STEP_MAX_DEG:
        # the peak keeps its spacing whatever the tail gets
        assert np.degrees(grid["theta_h"][1]) == pytest.approx(hwhm / ag.NODES_PER_HWHM)
