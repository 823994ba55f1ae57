"""Estimators: in-span reproduction, stability where methods fail, the accuracy target."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import spectral
from spectral import BandModel, SpectralError, SpectralWarning
from spectral.estimation.priors import leading_basis, reflectance_set
from spectral.estimation.wiener import (
    ESTIMATORS,
    estimate_error,
    estimation_matrix,
    simulate_signals,
    training_error,
    wiener_matrix,
)

WL = spectral.WAVELENGTHS
IN_SPAN_TOL = 1e-6
ACCURACY_MEAN_DE00 = 0.6
ACCURACY_MAX_DE00 = 2.0


@pytest.fixture(scope="module")
def default_bands():
    return BandModel.default()


@pytest.fixture(scope="module")
def basis8():
    return leading_basis("ohta", 8)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=8, max_size=8))
def test_wiener_reproduces_in_span_reflectances_without_noise(coeffs):
    # R = B Bᵀ of rank k = N: H R Hᵀ is invertible and G H is the identity on span(B).
    B = leading_basis("ohta", 8)
    H = BandModel.gaussian_set(8, 400, 700).H
    f = B @ np.asarray(coeffs)
    G = wiener_matrix(H, prior=B @ B.T, noise=0.0)
    np.testing.assert_allclose(G @ (H @ f), f, atol=IN_SPAN_TOL)


def test_wiener_in_span_with_rank_deficient_prior_warns_and_reproduces(default_bands, basis8):
    # rank(R) = 8 < N = 16: H R Hᵀ is singular, the minimum-norm solution still inverts span(B)
    f = basis8 @ np.linspace(-1, 1, 8)
    with pytest.warns(SpectralWarning, match="condition number"):
        G = wiener_matrix(default_bands.H, prior=basis8 @ basis8.T, noise=0.0)
    np.testing.assert_allclose(G @ (default_bands.H @ f), f, atol=IN_SPAN_TOL)


def test_default_accuracy_train_ohta_test_tcs_vs(default_bands):
    b = default_bands
    F = reflectance_set("tcs+vs")
    c = simulate_signals(b.H, F, b.noise, np.random.default_rng(1))
    G = wiener_matrix(b.H, "ohta", (b.noise, c.mean(axis=0)))
    err = estimate_error(F, c @ G.T, "D65")
    assert err["mean_dE00"] <= ACCURACY_MEAN_DE00 and err["max_dE00"] <= ACCURACY_MAX_DE00


PERFECT_WHITE_DE00 = 0.5
BOUNDED_RMS = 1.0  # reflectance units: an estimate never strays further than "black for white"


@pytest.mark.parametrize("n", range(1, 17))
@pytest.mark.parametrize("method", sorted(ESTIMATORS))
def test_every_estimator_finite_for_any_band_count(n, method):
    H = BandModel.gaussian_set(n).H
    G = estimation_matrix(method, H)
    err = training_error(G, H, "tcs", "D65")
    assert G.shape == (WL.size, n) and np.all(np.isfinite(G))
    assert err["rms"] < BOUNDED_RMS


def test_no_warning_in_the_default_well_posed_case(default_bands):
    # our warnings are errors in the test run: reaching the asserts proves there was none
    for noise in (1e-4, 0.0, "snr:40", default_bands.noise):
        G = wiener_matrix(default_bands.H, "ohta", noise)
        assert np.all(np.isfinite(G))


@pytest.mark.parametrize("method", ["wiener", "pinv"])
def test_rank_deficient_H_warns_with_condition_number_and_stays_bounded(default_bands, method):
    H = np.vstack([default_bands.H, default_bands.H[:3]])  # duplicated filters
    with pytest.warns(SpectralWarning, match=r"condition number \S+"):
        G = (
            estimation_matrix(method, H, noise=0.0)
            if method == "wiener"
            else estimation_matrix(method, H)
        )
    err = training_error(G, H, "tcs", "D65")
    assert np.all(np.isfinite(G)) and err["rms"] < BOUNDED_RMS and err["mean_dE00"] < 1.0


def test_overlapping_bands_zero_noise():
    H = BandModel.gaussian_set(16, fwhm_nm=150).H
    with pytest.warns(SpectralWarning, match="condition number"):
        G = wiener_matrix(H, "ohta", 0.0)
    assert training_error(G, H, "tcs", "D65")["mean_dE00"] < 1.0


@pytest.mark.parametrize("noise", [0.0, 1e6])
def test_extreme_noise_levels(default_bands, noise):
    G = wiener_matrix(default_bands.H, "ohta", noise)
    err = training_error(G, default_bands.H, "vs", "D65")
    assert np.all(np.isfinite(G)) and err["rms"] < BOUNDED_RMS


def test_huge_noise_shrinks_to_zero(default_bands):
    # with Rn >> H R Hᵀ the Wiener estimate tends to R Hᵀ c / σ²: vanishing
    G = wiener_matrix(default_bands.H, "ohta", 1e6)
    assert np.abs(G).max() < 1e-5


def test_zero_H_gives_zero_estimate():
    G = wiener_matrix(np.zeros((4, WL.size)), "ohta", 1e-4)
    np.testing.assert_array_equal(G, 0.0)


def test_perfect_white_is_recovered(default_bands):
    b = default_bands
    G = wiener_matrix(b.H, "ohta", (b.noise, b.white_signal()))
    white = np.ones(WL.size)
    err = estimate_error(white, b.H @ white @ G.T, "D65")
    assert err["max_dE00"] <= PERFECT_WHITE_DE00


def test_noise_forms_agree(default_bands):
    H, n = default_bands.H, default_bands.noise
    var = n.variance(0.5)
    G1 = wiener_matrix(H, "ohta", var)
    for form in (np.full(16, var), np.eye(16) * var, n, (n, 0.5)):
        np.testing.assert_allclose(wiener_matrix(H, "ohta", form), G1, rtol=1e-10)


def test_snr_noise_matches_definition(default_bands):
    H = default_bands.H
    R = spectral.prior_covariance("ohta")
    power = np.trace(H @ R @ H.T) / 16
    np.testing.assert_allclose(
        wiener_matrix(H, "ohta", "snr:30"), wiener_matrix(H, "ohta", power / 1e3), rtol=1e-10
    )


@pytest.mark.parametrize("bad", ["snr:x", "db:30", np.ones((3, 3)), -np.ones(16)])
def test_bad_noise(default_bands, bad):
    with pytest.raises(SpectralError):
        wiener_matrix(default_bands.H, "ohta", bad)


def test_bad_inputs():
    with pytest.raises(SpectralError, match="unknown estimator"):
        estimation_matrix("magic", np.ones((2, WL.size)))
    with pytest.raises(SpectralError, match="H must be"):
        wiener_matrix(np.ones((2, 7)))
    with pytest.raises(SpectralError, match="NaN"):
        wiener_matrix(np.full((2, WL.size), np.nan))


def test_wiener_uses_the_formula(default_bands):
    H = default_bands.H
    R = spectral.prior_covariance("babelcolor")
    Rn = np.diag(np.linspace(1e-5, 1e-4, 16))
    G = wiener_matrix(H, R, Rn)
    # G (H R Hᵀ + Rn) = R Hᵀ, checked without any inverse
    np.testing.assert_allclose(G @ (H @ R @ H.T + Rn), R @ H.T, atol=1e-12)


def test_tikhonov_tends_to_pinv(default_bands):
    H = default_bands.H
    np.testing.assert_allclose(
        estimation_matrix("tikhonov", H, lam=1e-12), estimation_matrix("pinv", H), atol=1e-6
    )


def test_error_helpers(default_bands):
    b = default_bands
    F = reflectance_set("vs")
    assert np.array_equal(simulate_signals(b.H, F, None, np.random.default_rng(0)), F @ b.H.T)
    c1 = simulate_signals(b.H, F, b.noise, np.random.default_rng(3))
    c2 = simulate_signals(b.H, F, b.noise, np.random.default_rng(3))
    np.testing.assert_array_equal(c1, c2)  # seeded
    exact = estimate_error(F, F, "D65")
    assert exact == {"mean_dE00": 0.0, "max_dE00": 0.0, "rms": 0.0}
    G = wiener_matrix(b.H, "ohta", 0.0)
    err = training_error(G, b.H, F, spectral.illuminant("A"))
    assert (
        set(err) == {"mean_dE00", "max_dE00", "rms"} and 0 < err["mean_dE00"] <= err["max_dE00"] < 1
    )


# NOTES.md: 2 LSB of 12-bit noise, ColorChecker prior, independent set: ~0.06 mean / 0.3 max.
NOTES_MEAN_DE00, NOTES_MAX_DE00 = 0.15, 0.5  # "much worse means a bug"
LSB_12BIT = 1.0 / 4096


def _two_lsb_signals(H, F, rng):
    c = F @ H.T
    return c + rng.normal(scale=2 * LSB_12BIT, size=c.shape)


def test_two_lsb_noise_matches_the_notes_figure(default_bands):
    H = default_bands.H
    F = reflectance_set("tcs+vs")
    G = wiener_matrix(H, "ohta", (2 * LSB_12BIT) ** 2)
    err = estimate_error(F, _two_lsb_signals(H, F, np.random.default_rng(2)) @ G.T, "D65")
    assert err["mean_dE00"] <= NOTES_MEAN_DE00 and err["max_dE00"] <= NOTES_MAX_DE00


def test_leave_one_out_ohta_two_lsb(default_bands):
    H = default_bands.H
    F = reflectance_set("ohta")
    rng = np.random.default_rng(4)
    estimates = []
    for i in range(F.shape[0]):
        R = np.delete(F, i, axis=0)
        G = wiener_matrix(H, R.T @ R / R.shape[0], (2 * LSB_12BIT) ** 2)
        estimates.append(_two_lsb_signals(H, F[i : i + 1], rng) @ G.T)
    err = estimate_error(F, np.vstack(estimates), "D65")
    assert err["mean_dE00"] <= ACCURACY_MEAN_DE00 and err["max_dE00"] <= ACCURACY_MAX_DE00
