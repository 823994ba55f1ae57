"""The compiled spectral solver (the registry's "spectral") equals the reference solve."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from spectral import WAVELENGTHS
from spectral.display import spectral_fast, spectral_method
from spectral.display.methods import XYZ_to_display_signals
from spectral.display.profile import DisplayProfile

#: fast versus reference linear drives (both solve one strictly convex QP to its optimum)
DRIVE_TOL = 1e-9
SIX = DisplayProfile.load("six-primary")


def _targets(rng, n):
    centre, width = rng.uniform(420, 680, n), rng.uniform(20, 200, n)
    return np.exp(-0.5 * ((WAVELENGTHS - centre[:, None]) / (width[:, None] / 2.3548)) ** 2) + 0.05


@settings(max_examples=25, deadline=None)
@given(a=arrays(np.float64, (12, 6),  # not a hair from a bound: there the two differ by ~1e-9
                elements=st.floats(-0.3, 1.3).map(lambda x: 0.0 if abs(x) < 1e-6 else x)),
       seed=st.integers(0, 2**16),
       with_target=st.booleans())
def test_fast_equals_reference_in_and_out_of_gamut(a, seed, with_target):
    t = a @ SIX.primaries_XYZ()  # drives outside [0, 1]: many colours out of gamut
    spectra = _targets(np.random.default_rng(seed), len(t)) if with_target else None
    fast = spectral_fast.linear_drive(t, SIX, spectra)
    ref = spectral_method.linear_drive(t, SIX, spectra)
    np.testing.assert_allclose(fast, ref, atol=DRIVE_TOL, rtol=0)


def test_fast_equals_reference_on_many_bounded_pixels():
    rng = np.random.default_rng(7)
    t = rng.random((4000, 6)) @ SIX.primaries_XYZ()
    spectra = _targets(rng, len(t))
    fast = spectral_fast.linear_drive(t, SIX, spectra)
    ref = spectral_method.linear_drive(t, SIX, spectra)
    assert np.mean(((ref < 1e-9) | (ref > 1 - 1e-9)).any(axis=1)) > 0.2  # many bounded pixels
    np.testing.assert_allclose(fast, ref, atol=DRIVE_TOL, rtol=0)


def test_projected_spectra_equal_spectra():
    rng = np.random.default_rng(8)
    XYZ = SIX.black_XYZ() + rng.random((300, 6)) @ SIX.primaries_XYZ()
    spectra = _targets(rng, len(XYZ)).reshape(3, 100, -1)
    XYZ = XYZ.reshape(3, 100, 3)
    proj = spectra @ spectral_fast.target_projection(SIX)
    by_spectra = XYZ_to_display_signals(XYZ, SIX, "spectral", spectra=spectra)
    by_projection = XYZ_to_display_signals(XYZ, SIX, "spectral", projected_spectra=proj)
    assert by_projection.shape == (3, 100, 6)
    np.testing.assert_allclose(by_projection, by_spectra, atol=1e-9, rtol=0)


def test_fast_Lab_inverse_equals_colour():
    from spectral.display.gamut import Lab_to_XYZ, _Lab_to_XYZ_fast

    rng = np.random.default_rng(9)
    Lab = np.column_stack([rng.uniform(0, 100, 2000), rng.uniform(-150, 150, (2000, 2))])
    np.testing.assert_allclose(_Lab_to_XYZ_fast(Lab, SIX.white), Lab_to_XYZ(Lab, SIX.white),
                               atol=1e-10, rtol=0)


def test_compiled_gamut_bisection_equals_numpy(monkeypatch):
    from spectral.display import gamut

    X = np.random.default_rng(10).uniform(0, 150, (3000, 3))
    X = X[~gamut.in_gamut(X, SIX)]
    fast = gamut._map_points(X, SIX)
    monkeypatch.setattr(gamut, "numba", None)  # the numpy reference loop
    np.testing.assert_allclose(fast, gamut._map_points(X, SIX), atol=1e-9, rtol=0)


def test_compiled_gamut_test_equals_numpy(monkeypatch):
    from spectral.display import gamut

    t = np.random.default_rng(11).uniform(-20, 120, (1 << 15, 3))
    t[:5] = np.nan
    fast = SIX.zonotope.contains(t)
    monkeypatch.setattr(gamut, "numba", None)
    np.testing.assert_array_equal(fast, SIX.zonotope.contains(t))
    assert 0.05 < fast.mean() < 0.95 and not fast[:5].any()


@settings(max_examples=25, deadline=None)
@given(a=arrays(np.float64, (6,), elements=st.floats(0.02, 0.98)),  # strictly inside
       start=arrays(np.int64, (6,), elements=st.integers(0, 2)), seed=st.integers(0, 2**16))
def test_any_start_that_settles_gives_the_optimum(a, start, seed):
    """The fused pass warm-starts from a neighbour's working set: the optimum is unique, so a
    start that settles (KKT verified) gives the reference's optimum; a cold start that settles
    gives it again, bit for bit, from its own final set in one round. (A cold start may also
    not settle: the pixel then goes to the reference solver, in the fused pass as here.)"""
    t = (a @ SIX.primaries_XYZ())[None]
    spectra = _targets(np.random.default_rng(seed), 1)
    proj = spectra @ spectral_fast.target_projection(SIX)
    optimum = spectral_method.linear_drive(t, SIX, spectra)
    consts, zN, zoff, *solver = spectral_fast.kernel_inputs(SIX)
    q, tc = np.empty((1, 6)), np.empty((1, 3))
    spectral_fast._pixel_targets(t[0], 0, proj, True, consts, q, tc, 0)
    warm, sol, st_warm = np.empty((1, 6)), np.zeros(9), start.copy()
    if spectral_fast._solve_rounds(0, q, tc, *solver, warm, st_warm, sol, spectral_fast._ROUNDS):
        np.testing.assert_allclose(warm, optimum, atol=DRIVE_TOL, rtol=0)
    cold, st_cold = np.empty((1, 6)), np.zeros(6, np.int64)
    if spectral_fast._solve_pixel(0, q, tc, *solver, cold, st_cold, sol):
        np.testing.assert_allclose(cold, optimum, atol=DRIVE_TOL, rtol=0)
        again = st_cold.copy()
        assert spectral_fast._solve_rounds(0, q, tc, *solver, warm, again, sol, 1)
        assert np.array_equal(warm, cold) and np.array_equal(again, st_cold)
