"""Estimators: Wiener reproduces in-span spectra, stays finite where methods fail, reaches the accuracy target."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import spectral
from spectral import BandModel, SpectralError, SpectralWarning
from spectral.estimation import (
    ESTIMATORS,
    estimate_error,
    estimation_matrix,
    simulate_signals,
    training_error,
    wiener_matrix,
)
from spectral.priors import leading_basis, reflectance_set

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
