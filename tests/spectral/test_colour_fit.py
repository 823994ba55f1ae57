"""Illuminant-aware estimation: the local ΔE00 metric matches CIEDE2000, a fixed metric gives
back Wiener exactly, the local one minimises its own objective, and the registry entry."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import spectral
from spectral import SpectralError
from spectral.core import colorimetry as co
from spectral.estimation.colour_fit import colour_fit_matrix, delta_E00_metric, xyz_matrix
from spectral.estimation.priors import reflectance_set, second_moment
from spectral.estimation.sample_prior import from_spectra
from spectral.estimation.wiener import estimation_matrix, wiener_matrix

WL = spectral.WAVELENGTHS
BANDS = spectral.BandModel.default()
OHTA = reflectance_set("ohta")
WHITE = np.array([95.047, 100.0, 108.883])
#: first-order metric vs CIEDE2000 for 0.3 % XYZ steps (R_T, dG/dC left out)
METRIC_RTOL = 0.06
SAME_G = 1e-6


@settings(max_examples=40, deadline=None)
@given(st.integers(0, OHTA.shape[0] - 1), st.integers(0, 2**16))
def test_the_local_metric_is_delta_E00_to_first_order(index, seed):
    XYZ = co.reflectance_to_XYZ(OHTA[index], co_illuminant("D65"))
    lab = co.XYZ_to_Lab(XYZ, WHITE)
    if 220 < np.degrees(np.arctan2(lab[2], lab[1])) % 360 < 320:   # the R_T (blue) region
        return
    d = np.random.default_rng(seed).standard_normal(3) * XYZ * 0.003
    exact = co.delta_E00_XYZ(XYZ, XYZ + d, WHITE)
    approx = np.linalg.norm(delta_E00_metric(XYZ, WHITE) @ d)
    assert approx == pytest.approx(exact, rel=METRIC_RTOL)


def co_illuminant(name):
    return spectral.illuminant(name, WL)


def test_the_metric_broadcasts_over_leading_axes():
    XYZ = np.random.default_rng(0).uniform(5, 80, (2, 3, 3))
    D = delta_E00_metric(XYZ, WHITE)
    assert D.shape == (2, 3, 3, 3)
    np.testing.assert_allclose(D[1, 2], delta_E00_metric(XYZ[1, 2], WHITE))


def test_xyz_matrix_gives_a_perfect_white_Y_100():
    for name in ("D65", "FL11", "LED-B1"):
        assert (xyz_matrix(co_illuminant(name)) @ np.ones(WL.size))[1] == pytest.approx(100.0)


def test_with_one_fixed_metric_the_colour_fit_is_wiener():
    # the linear MMSE estimate of any linear function of f is that function of Wiener's
    Rn = np.diag(BANDS.noise.variance(BANDS.H @ OHTA.mean(axis=0)))
    G_w = wiener_matrix(BANDS.H, prior=second_moment(OHTA), noise=Rn)
    G_f = colour_fit_matrix(BANDS.H, OHTA, [co_illuminant("FL11")], Rn, metric="fixed")
    np.testing.assert_allclose(G_f, G_w, atol=SAME_G * np.abs(G_w).max())


def _objective(G, F, Q, Rn, mu):
    """The colour-fit objective (module docstring of spectral.estimation.colour_fit), ω = 1/K."""
    E = (F @ BANDS.H.T) @ G.T - F
    colour = np.einsum("kim,km->ki", Q, E)
    noise = np.array([np.trace(q @ G @ Rn @ G.T @ q.T) for q in Q])
    return float(np.mean(np.sum(colour**2, axis=1) + noise
                         + mu * (np.sum(E**2, axis=1) + np.trace(G @ Rn @ G.T))))


def test_the_local_colour_fit_minimises_its_objective_below_wiener():
    from spectral.estimation.colour_fit import _stacked_metrics

    S = co_illuminant("FL11")
    Rn = np.diag(BANDS.noise.variance(BANDS.H @ OHTA.mean(axis=0)))
    Q = _stacked_metrics(OHTA, [(1.0, S)], WL, None, "local")
    mu = 0.01 * np.mean(np.einsum("kij,kij->k", Q, Q)) / WL.size
    G_c = colour_fit_matrix(BANDS.H, OHTA, [S], Rn, spectral_weight=0.01)
    G_w = wiener_matrix(BANDS.H, prior=second_moment(OHTA), noise=Rn)
    assert _objective(G_c, OHTA, Q, Rn, mu) < _objective(G_w, OHTA, Q, Rn, mu)
    rng = np.random.default_rng(0)
    for _ in range(3):                                # and below nearby matrices
        G_p = G_c + 1e-3 * np.abs(G_c).max() * rng.standard_normal(G_c.shape)
        assert _objective(G_c, OHTA, Q, Rn, mu) <= _objective(G_p, OHTA, Q, Rn, mu)


def test_registry_entry_trains_on_a_reflectance_set_or_a_sample_prior():
    G = estimation_matrix("colour_fit", BANDS.H, prior="ohta", noise=1e-5)
    assert G.shape == (WL.size, BANDS.H.shape[0]) and np.all(np.isfinite(G))
    f = OHTA[14]
    G_s = estimation_matrix("colour_fit", BANDS.H, prior=from_spectra([f, f + 0.3]), noise=1e-6)
    dE = co.delta_E00_XYZ(co.reflectance_to_XYZ(f, co_illuminant("FL11")),
                          co.reflectance_to_XYZ(G_s @ (BANDS.H @ f), co_illuminant("FL11")),
                          co.illuminant_white_XYZ(co_illuminant("FL11")))
    assert dE <= 0.1
    with pytest.raises(SpectralError, match="needs training spectra"):
        estimation_matrix("colour_fit", BANDS.H, prior="markov:0.99")


def test_mismatched_shapes_are_refused():
    with pytest.raises(SpectralError, match="do not agree"):
        colour_fit_matrix(BANDS.H, OHTA[:, :10], [co_illuminant("D65")], np.eye(16))
    with pytest.raises(SpectralError, match="weights"):
        colour_fit_matrix(BANDS.H, OHTA, [co_illuminant("D65")], np.eye(16) * 1e-6,
                          weights=-np.ones(OHTA.shape[0]))


def test_noise_above_the_signal_is_refused_with_the_figures():
    with pytest.raises(SpectralError, match="SNR below 0 dB"):
        colour_fit_matrix(BANDS.H, OHTA, [co_illuminant("D65")], np.eye(16))
