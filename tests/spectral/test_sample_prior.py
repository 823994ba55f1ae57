"""Sample priors: a sample whose spectrum is the prior is recovered (issue 15.1 test), the
prior matrix is a valid second moment, bad fields are refused by name, unions stack poses."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import spectral
from spectral import SpectralError
from spectral.estimation.priors import reflectance_set
from spectral.estimation.sample_prior import (
    SHAPE_SCALE,
    SamplePrior,
    from_spectra,
    sample_prior_matrix,
    union,
)
from spectral.estimation.wiener import estimate_error, estimation_matrix

WL = spectral.WAVELENGTHS
#: issue 15.1: "a sample whose spectrum is the prior is recovered to ΔE00 <= 0.1 under FL11"
RECOVERED_DE00 = 0.1
PSD_TOL = 1e-12
BANDS = spectral.BandModel.default()
PMC = reflectance_set("pmc")


def _camera_noise(f):
    return BANDS.noise.variance(BANDS.H @ f)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, PMC.shape[0] - 1), st.floats(0.0, 1.0))
def test_a_sample_whose_spectrum_is_the_prior_is_recovered_under_FL11(index, gloss):
    f = PMC[index]
    prior = from_spectra(np.stack([f, f + 0.04 * gloss, f + gloss]))
    G = estimation_matrix("wiener", BANDS.H, prior=prior, noise=_camera_noise(f))
    err = estimate_error(f, G @ (BANDS.H @ f), "FL11")
    assert err["max_dE00"] <= RECOVERED_DE00


def test_the_sample_prior_beats_the_generic_prior_on_its_sample_under_FL11():
    worst_generic, worst_sample = 0.0, 0.0
    for f in PMC:
        G_g = estimation_matrix("wiener", BANDS.H, prior="ohta", noise=_camera_noise(f))
        G_s = estimation_matrix("wiener", BANDS.H, prior=from_spectra([f, f + 0.5]),
                                noise=_camera_noise(f))
        worst_generic = max(worst_generic, estimate_error(f, G_g @ (BANDS.H @ f), "FL11")["max_dE00"])
        worst_sample = max(worst_sample, estimate_error(f, G_s @ (BANDS.H @ f), "FL11")["max_dE00"])
    assert worst_sample < RECOVERED_DE00 < worst_generic


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 5), st.floats(0.0, 1.0), st.integers(0, 2**16))
def test_the_prior_matrix_is_symmetric_psd_and_keeps_the_sample_trace(poses, mix, seed):
    rng = np.random.default_rng(seed)
    B = rng.uniform(0.0, 2.0, (poses, WL.size))
    var = rng.uniform(0.0, 1e-4, WL.size)
    R = sample_prior_matrix(from_spectra(B, variance=var, mix=mix))
    R_s = sample_prior_matrix(from_spectra(B, variance=var, mix=0.0))
    np.testing.assert_allclose(R, R.T, atol=PSD_TOL)
    assert np.linalg.eigvalsh(R).min() > -PSD_TOL * np.trace(R)
    np.testing.assert_allclose(np.trace(R), np.trace(R_s), rtol=1e-10)
    # mix 0: the second moment of the pose spectra, each scaled to the mean SHAPE_SCALE
    level = np.maximum(B.mean(axis=1, keepdims=True), 1e-6)
    Bn = B * SHAPE_SCALE / level
    expected = Bn.T @ Bn / poses + np.diag(var * np.mean((SHAPE_SCALE / level) ** 2))
    np.testing.assert_allclose(R_s, expected, rtol=1e-10, atol=1e-15)


def test_the_level_of_a_pose_does_not_change_the_prior():
    f = PMC[3]
    a = sample_prior_matrix(from_spectra([f, f + 0.5]))
    b = sample_prior_matrix(from_spectra([7.0 * f, 0.1 * (f + 0.5)]))
    np.testing.assert_allclose(a, b, rtol=1e-10)


def test_spectra_on_another_grid_are_resampled():
    wl = np.arange(380.0, 781.0, 4.0)
    p = from_spectra(np.full((2, wl.size), 0.5), wavelengths=wl)
    np.testing.assert_allclose(sample_prior_matrix(p), np.full((WL.size, WL.size), SHAPE_SCALE**2))


@pytest.mark.parametrize("field, value, match", [
    ("spectra", np.ones((2, 5)), r"spectra must be \(P, 81\)"),
    ("spectra", -np.ones((1, 81)), "radiance factors"),
    ("spectra", np.full((1, 81), np.nan), "radiance factors"),
    ("angles", np.zeros((3, 4)), r"angles must be \(1, 4\)"),
    ("variance", -np.ones(81), "variance must be"),
    ("mix", 1.5, "mix must be in"),
    ("wavelengths", WL[::-1], "increasing"),
])
def test_bad_fields_are_refused_by_name(field, value, match):
    good = {"wavelengths": WL, "spectra": np.ones((1, 81)), "angles": np.zeros((1, 4)),
            "variance": np.zeros(81)}
    good[field] = value
    with pytest.raises(SpectralError, match=match):
        SamplePrior(**good)


def test_union_stacks_the_poses_and_keeps_the_largest_variance():
    a = from_spectra(np.full((2, WL.size), 0.2), variance=np.full(WL.size, 1e-6))
    b = from_spectra(np.full((1, WL.size), 0.7), variance=np.full(WL.size, 4e-6))
    u = union([a, b])
    assert u.spectra.shape == (3, WL.size) and u.angles.shape == (3, 4)
    np.testing.assert_allclose(u.variance, 4e-6)
    with pytest.raises(SpectralError, match="no prior given"):
        union([])


def test_prior_name_sample_needs_the_material():
    with pytest.raises(SpectralError, match="material's own spectra"):
        estimation_matrix("wiener", BANDS.H, prior="sample")


@pytest.mark.parametrize("method", ["wiener", "pca", "colour_fit"])
def test_every_prior_using_estimator_takes_a_sample_prior(method):
    f = PMC[9]
    G = estimation_matrix(method, BANDS.H, prior=from_spectra([f, f + 0.2]), noise=1e-6)
    assert estimate_error(f, G @ (BANDS.H @ f), "FL11")["max_dE00"] <= RECOVERED_DE00
