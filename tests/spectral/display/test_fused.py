"""The fused six-primary display pass (spectral.display.fused) equals the reference display
(map_lab_neutral, reference solver on full target spectra, float64 tone and soft proof)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from app.core import stages
from spectral import WAVELENGTHS
from spectral.display import fused
from spectral.display.profile import DisplayProfile
from spectral.display.spectral_fast import target_projection
from spectral.render import pixel_kernels

SIX = DisplayProfile.load("six-primary")
#: on linear light, as tests/app/test_display_fast.py: float32 signals (2^-23 near full
#: drive); the solvers agree to 1e-10 and the inverse gamma would amplify that near zero
LINEAR_TOL = 2e-7


def _spectra(rng, n):
    centre, width = rng.uniform(420, 680, n), rng.uniform(20, 200, n)
    return np.exp(-0.5 * ((WAVELENGTHS - centre[:, None]) / (width[:, None] / 2.3548)) ** 2) + 0.05


def _frame(a, seed, shape=(7, 11)):
    """XYZ rows (float32, as the pipeline's) of drives a, their target spectra, a hit mask."""
    rng = np.random.default_rng(seed)
    XYZ = (SIX.black_XYZ() + a @ SIX.primaries_XYZ()).astype(np.float32)
    hit = np.zeros(shape, bool)
    hit.flat[np.sort(rng.choice(hit.size, len(a), replace=False))] = True
    return XYZ, _spectra(rng, len(a)), hit


def _assert_shown_equal(new, old):
    lin = SIX.tone.to_linear
    np.testing.assert_allclose(lin(new[1]), lin(old.signals), atol=LINEAR_TOL, rtol=0)
    assert np.abs(new[0].astype(int) - old.srgb).max() <= 1  # float32 soft proof, encode table
    np.testing.assert_array_equal(new[2], old.gamut_mask)


@settings(max_examples=30, deadline=None)
@given(a=arrays(np.float64, (40, 6), elements=st.floats(-0.3, 1.3)), seed=st.integers(0, 2**16),
       n_nan=st.integers(0, 2))
def test_fused_equals_reference_display(a, seed, n_nan):
    """In and out of gamut (drives outside [0, 1]), bounds active, rows not finite."""
    XYZ, spectra, hit = _frame(a, seed)
    XYZ[:n_nan] = np.nan
    index = pixel_kernels.hit_index(hit)
    new = fused.show_hits(XYZ, hit, index, SIX, projected=spectra @ target_projection(SIX))
    old = stages.display_reference(XYZ, hit, SIX, "spectral", spectra=lambda: spectra)
    _assert_shown_equal(new, old)
    assert not new[1][~hit].any() and not new[0][~hit].any() and not new[2][~hit].any()


def test_fused_equals_reference_on_many_bounded_pixels():
    rng = np.random.default_rng(5)
    a = rng.random((3000, 6))
    a[rng.random(a.shape) < 0.3] = 0.0  # drives at a bound: the primal-dual rounds run
    XYZ, spectra, hit = _frame(a, 6, shape=(60, 80))
    index = pixel_kernels.hit_index(hit)
    new = fused.show_hits(XYZ, hit, index, SIX, projected=spectra @ target_projection(SIX))
    old = stages.display_reference(XYZ, hit, SIX, "spectral", spectra=lambda: spectra)
    _assert_shown_equal(new, old)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**16), groups=st.integers(1, 3))
def test_projection_in_the_pass_equals_projected_rows(seed, groups):
    """bands=/matrices= (projected per pixel in the pass) == the project_hits rows."""
    rng = np.random.default_rng(seed)
    hit = rng.random((9, 13)) < 0.5
    index = pixel_kernels.hit_index(hit)
    bands = {f"g{k}": rng.random((9, 13, 16), dtype=np.float32) for k in range(groups)}
    H = rng.random((16, WAVELENGTHS.size)) * rng.uniform(0.5, 3.0)
    matrices = {g: H @ target_projection(SIX) / groups for g in bands}
    rows = pixel_kernels.project_hits(bands, matrices, hit, index)
    XYZ = rows[:, 6:].astype(np.float32)  # each pixel's own target colour: mostly in gamut
    by_rows = fused.show_hits(XYZ, hit, index, SIX, projected=rows)
    in_pass = fused.show_hits(XYZ, hit, index, SIX, bands=bands, matrices=matrices)
    np.testing.assert_allclose(SIX.tone.to_linear(in_pass[1]), SIX.tone.to_linear(by_rows[1]),
                               atol=LINEAR_TOL, rtol=0)
    assert np.abs(in_pass[0].astype(int) - by_rows[0]).max() <= 1
    np.testing.assert_array_equal(in_pass[2], by_rows[2])


@settings(max_examples=50, deadline=None)
@given(x=arrays(np.float32, 64, elements=st.floats(0.0, 1.0, width=32)))
def test_inverse_gamma_within_one_ulp_of_powf(x):
    """The mantissa polynomial equals float32 powf (ToneResponse.to_signals) to 1 ulp."""
    a = np.repeat(x[:, None], 6, axis=1).astype(float)
    a[:3] = [[0.0] * 6, [1.0] * 6, [1e-9] * 6]
    index = np.arange(len(a))
    signals, srgb = np.zeros((len(a), 6), np.float32), np.zeros((len(a), 3), np.uint8)
    fused._finish_kernel(a, index, *fused._finishing(SIX), signals, srgb)
    drives = np.clip(a, 0, 1)
    drives[drives < 1e-9] = 0.0  # the dispatcher's snap, then float32 as stages.display
    ref = SIX.tone.to_signals(drives.astype(np.float32))
    assert np.abs(signals.view(np.int32) - ref.view(np.int32)).max() <= 1
    assert signals[0].max() == 0.0 and signals[1].min() == 1.0
