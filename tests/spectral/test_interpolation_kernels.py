"""The compiled grid-lookup kernel (spectral.render.kernels.grid_rows) against the numpy reference.

The kernel repeats the reference's arithmetic in the same types, so results agree to far
better than RTOL; they are compared through MeasuredBRDF.evaluate (grazing policy,
reciprocity swap, NaN handling shared) and through the interpolators directly.
"""

from __future__ import annotations

import numpy as np
import pytest
from brdf_testing import sampled
from hypothesis import given, settings
from hypothesis import strategies as st

from spectral.brdf.grid import AngleGrid
from spectral.brdf.interpolation import make_interpolator
from spectral.render import kernels

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba not installed")

#: kernel vs reference, relative to the reference value
RTOL = 1e-6
#: absolute floor for values near 0 (signals are O(0.1 .. 3))
ATOL = 1e-12
METHODS = ("multilinear", "nearest")


def _nonuniform_full() -> AngleGrid:
    """Irregular θ (not starting at 0: no pole row) and φ spacing: the binary-search path."""
    theta = np.radians([5.0, 12.0, 30.0, 47.0, 70.0])
    phi = np.radians([0.0, 30.0, 100.0, 180.0, 250.0, 320.0])
    return AngleGrid("full4d", {"theta_i": theta, "phi_i": phi, "theta_o": theta, "phi_o": phi})


GRIDS = {
    "iso5": lambda: AngleGrid.isotropic3d(5.0, 85.0),
    "full20": lambda: AngleGrid.full4d(20.0, 80.0),
    "full-nonuniform": _nonuniform_full,
    "iso-coarse-theta_i": lambda: AngleGrid.isotropic3d(30.0, 60.0, dphi_step_deg=15.0),
}


@pytest.fixture(scope="module", params=sorted(GRIDS))
def brdf(request):
    return sampled(GRIDS[request.param](), width=(0.1, 0.25))


def _queries(rng, n: int) -> tuple[np.ndarray, ...]:
    """Random angles with the special cases mixed in: θ = 0, θ past the last node and past
    90°, φ outside [0, 2π) and at the wrap, NaN and inf."""
    ti, to = rng.uniform(0.0, 1.7, n), rng.uniform(0.0, 1.7, n)
    pi, po = rng.uniform(-7.0, 13.0, n), rng.uniform(0.0, 2 * np.pi, n)
    k = n // 16
    ti[:k] = 0.0
    to[k:2 * k] = 0.0
    pi[2 * k:3 * k] = 2 * np.pi - 1e-13
    po[3 * k:4 * k] = -1e-15
    ti[4 * k:5 * k] = rng.uniform(np.radians(80.0), np.pi / 2, k)
    ti[5 * k], to[5 * k + 1], pi[5 * k + 2], po[5 * k + 3] = np.nan, np.nan, np.nan, np.inf
    ti[5 * k + 4], to[5 * k + 5] = np.pi / 2, -np.inf
    return ti, pi, to, po


def _both(brdf, method, *angles):
    """(kernel, reference) results of brdf.evaluate."""
    interp = brdf.interpolator(method)
    interp.use_kernel = True
    a = brdf.evaluate(*angles, method=method)
    interp.use_kernel = False
    try:
        b = brdf.evaluate(*angles, method=method)
    finally:
        interp.use_kernel = True
    return a, b


@pytest.mark.parametrize("method", METHODS)
def test_evaluate_matches_reference(brdf, method):
    angles = _queries(np.random.default_rng(1), 4096)
    a, b = _both(brdf, method, *angles)
    assert a.dtype == b.dtype and a.shape == b.shape
    assert np.all(np.isfinite(b))
    np.testing.assert_allclose(a, b, rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("method", METHODS)
def test_non_finite_and_below_horizon_give_zero(brdf, method):
    ti = np.array([np.nan, 0.3, 0.3, 0.3, np.pi / 2, 2.0])
    to = np.array([0.2, np.nan, 0.2, 0.2, 0.2, 0.2])
    pi = np.array([0.1, 0.1, np.inf, 0.1, 0.1, 0.1])
    po = np.array([0.5, 0.5, 0.5, -np.nan, 0.5, 0.5])
    a, b = _both(brdf, method, ti, pi, to, po)
    assert np.array_equal(a, np.zeros_like(a))
    assert np.array_equal(a, b)


@pytest.mark.parametrize("method", METHODS)
def test_phi_wrap_and_pole_are_continuous_in_the_kernel(brdf, method):
    eps = 1e-9
    to = np.full(3, 0.4)
    a = brdf.evaluate(0.35, np.array([-eps, 0.0, 2 * np.pi - eps]), to, 1.0, method=method)
    np.testing.assert_allclose(a[0], a[2], rtol=1e-6)
    pole = brdf.evaluate(0.0, np.linspace(0, 6, 5), 0.3, 1.0, method=method)
    if brdf.grid["theta_i"][0] == 0.0:  # averaged pole row: φi does not matter at θi = 0
        np.testing.assert_allclose(pole, np.broadcast_to(pole[:1], pole.shape), rtol=RTOL)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("method", METHODS)
def test_interpolator_direct_with_scale_and_dtype(method, dtype):
    grid = AngleGrid.full4d(20.0, 80.0)
    table = np.random.default_rng(2).random(grid.shape + (5,)).astype(dtype)
    interp = make_interpolator(method, table, grid)
    rng = np.random.default_rng(3)
    q = (rng.uniform(0, 1.4, 3000), rng.uniform(0, 2 * np.pi, 3000),
         rng.uniform(0, 1.4, 3000), rng.uniform(-1, 7, 3000))
    scale = rng.uniform(0, 2, 3000)
    a = interp(*q, scale)
    interp.use_kernel = False
    b = interp(*q, scale)
    assert a.dtype == b.dtype == dtype
    np.testing.assert_allclose(a, b, rtol=RTOL, atol=ATOL)


def test_nan_coordinates_give_nan_rows_in_the_kernel():
    """Called directly (bypassing evaluate's guard), a NaN angle gives a NaN row, never a
    read outside the table."""
    grid = AngleGrid.isotropic3d(10.0, 80.0)
    table = np.ones(grid.shape + (3,), np.float32)
    for method in METHODS:
        out = make_interpolator(method, table, grid)(
            np.array([np.nan, 0.2]), np.zeros(2), np.array([0.1, 0.2]), np.zeros(2))
        assert np.all(np.isnan(out[0])) and np.allclose(out[1], 1.0)


def test_large_calls_split_over_threads_match_one_block(monkeypatch):
    """run_blocks' thread split writes every row exactly once."""
    grid = AngleGrid.isotropic3d(10.0, 80.0)
    table = np.random.default_rng(4).random(grid.shape + (4,)).astype(np.float32)
    interp = make_interpolator("multilinear", table, grid)
    rng = np.random.default_rng(5)
    q = [rng.uniform(0, 1.4, 5003) for _ in range(4)]
    monkeypatch.setattr(kernels, "MIN_BLOCK", 1000)
    monkeypatch.setattr(kernels.os, "cpu_count", lambda: 4)
    split = interp(*q)
    monkeypatch.setattr(kernels, "MIN_BLOCK", 1 << 30)
    assert np.array_equal(split, interp(*q))


angle = st.floats(-1.0, 2.0, allow_nan=False)
azimuth = st.floats(-20.0, 20.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(ti=angle, pi=azimuth, to=angle, po=azimuth, method=st.sampled_from(METHODS))
def test_any_query_matches_reference(ti, pi, to, po, method):
    brdf = _HYPOTHESIS_BRDF
    a, b = _both(brdf, method, ti, pi, to, po)
    np.testing.assert_allclose(a, b, rtol=RTOL, atol=ATOL)


_HYPOTHESIS_BRDF = sampled(AngleGrid.full4d(20.0, 80.0), width=(0.1, 0.25))


def test_compiled_dphi_fold_matches_angles_fold_dphi():
    from spectral.brdf.angles import fold_dphi

    rng = np.random.default_rng(6)
    pi, po = rng.uniform(-20.0, 20.0, 2000), rng.uniform(-1.0, 7.0, 2000)
    pi[:4] = [0.0, 2 * np.pi, np.nan, np.inf]
    po[:4] = [2 * np.pi, 0.0, 1.0, 1.0]
    out = np.empty_like(pi)
    kernels.fold_dphi_into(pi, po, out)
    with np.errstate(invalid="ignore"):  # np.mod of inf: NaN, as the kernel's
        expected = fold_dphi(pi, po)
    np.testing.assert_array_equal(out, expected)


@pytest.mark.parametrize("bad", [None, ("ti", 1.5), ("to", np.nan), ("pi", np.inf),
                                 ("po", np.nan)])
def test_compiled_range_check_matches_numpy(bad):
    rng = np.random.default_rng(7)
    a = {k: rng.uniform(0.0, 1.0, 100) for k in ("ti", "pi", "to", "po")}
    if bad is not None:
        a[bad[0]][37] = bad[1]
    expected = (a["ti"].max() <= 1.2 and a["to"].max() <= 1.1
                and np.isfinite(a["pi"].sum() + a["po"].sum()))
    assert kernels.all_inside(a["ti"], a["pi"], a["to"], a["po"], 1.2, 1.1) == expected
    assert expected == (bad is None)


def test_concurrent_callers_get_their_own_results(monkeypatch):
    """evaluate() from several threads at once (GUI render + export): no shared scratch."""
    from concurrent.futures import ThreadPoolExecutor

    monkeypatch.setattr(kernels, "MIN_BLOCK", 500)
    brdf = _HYPOTHESIS_BRDF
    rng = np.random.default_rng(8)
    queries = [tuple(rng.uniform(0, 1.4, 3000) for _ in range(4)) for _ in range(6)]
    expected = [brdf.evaluate(*q) for q in queries]
    with ThreadPoolExecutor(3) as pool:
        results = list(pool.map(lambda q: brdf.evaluate(*q), queries))
    for r, e in zip(results, expected, strict=True):
        assert np.array_equal(r, e)
