"""Relighting: exposure reference values, equality with the explicit spectral path."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spectral.core.colorimetry import spectra_to_XYZ
from spectral.core.errors import SpectralError
from spectral.core.wavelengths import WAVELENGTHS
from spectral.render.relight import exposure_constant, relight, relight_matrix, spectral_radiance

RTOL = 1e-6
M = WAVELENGTHS.size


def identity_system():
    """H = I (a spectroradiometer-like band model) and its exact inverse G = I."""
    return np.eye(M), np.eye(M)


def smooth_illuminant(t: float) -> np.ndarray:
    return 0.2 + np.exp(-(((WAVELENGTHS - 380 - 400 * t) / 120.0) ** 2))


def gaussian_bands(n: int = 8) -> np.ndarray:
    centers = np.linspace(420, 700, n)
    return np.exp(-0.5 * ((WAVELENGTHS[None] - centers[:, None]) / 15.0) ** 2)


@settings(max_examples=25, deadline=None)
@given(t=st.floats(0.0, 1.0), exposure=st.floats(0.1, 10.0))
def test_white_diffuser_facing_unit_light_gives_Y_100_exposure(t, exposure):
    H, G = identity_system()
    c = H @ np.full(M, 1.0 / np.pi)  # Lambertian white, normal incidence
    XYZ = relight_matrix(G, smooth_illuminant(t), WAVELENGTHS, exposure=exposure) @ c
    assert XYZ[1] == pytest.approx(100.0 * exposure, rel=RTOL)


@pytest.mark.parametrize("name", ["D65", "A", "FL11"])
def test_white_under_cie_illuminants_gives_Y_100(name):
    import colour

    sd = colour.SDS_ILLUMINANTS[name].copy().align(colour.SpectralShape(380, 780, 5))
    H, G = identity_system()
    XYZ = relight_matrix(G, np.asarray(sd.values), WAVELENGTHS) @ (H @ np.full(M, 1 / np.pi))
    assert XYZ[1] == pytest.approx(100.0, rel=RTOL)


def test_relight_equals_explicit_spectral_path():
    rng = np.random.default_rng(1)
    H = gaussian_bands(8)
    G = rng.normal(size=(M, 8))
    S = smooth_illuminant(0.3)
    bands = rng.random((5, 7, 8)).astype(np.float32)
    XYZ = relight({"sun": bands}, {"sun": relight_matrix(G, S, WAVELENGTHS)})
    v = spectral_radiance(bands.astype(float), G, S, WAVELENGTHS)
    explicit = spectra_to_XYZ(v, WAVELENGTHS)
    k = exposure_constant(S, WAVELENGTHS)
    by_hand = spectra_to_XYZ(k * (bands.astype(float) @ G.T) * S, WAVELENGTHS)
    assert XYZ.dtype == np.float32 and XYZ.shape == (5, 7, 3)
    np.testing.assert_allclose(explicit, by_hand, rtol=1e-12)
    np.testing.assert_allclose(XYZ, explicit, rtol=RTOL, atol=1e-6 * np.abs(explicit).max())
    assert H.shape == (8, M)


def test_groups_add():
    rng = np.random.default_rng(2)
    a, b = rng.random((3, 4, 5)).astype(np.float32), rng.random((3, 4, 5)).astype(np.float32)
    Ma, Mb = rng.random((3, 5)), rng.random((3, 5))
    both = relight({"a": a, "b": b}, {"a": Ma, "b": Mb})
    np.testing.assert_allclose(
        both, relight({"a": a}, {"a": Ma}) + relight({"b": b}, {"b": Mb}), rtol=1e-5
    )


def test_exposure_scales_linearly():
    G, S = np.eye(M), smooth_illuminant(0.5)
    np.testing.assert_allclose(
        relight_matrix(G, S, exposure=2.5), 2.5 * relight_matrix(G, S), rtol=1e-12
    )


@pytest.mark.parametrize(
    "call",
    [
        lambda: relight_matrix(np.eye(M)[:, :5].T, np.ones(M)),  # G transposed
        lambda: relight_matrix(np.eye(M), np.ones(M - 1)),
        lambda: relight_matrix(np.eye(M), np.zeros(M)),
        lambda: relight_matrix(np.eye(M), np.ones(M), exposure=0.0),
        lambda: relight({}, {}),
        lambda: relight({"a": np.zeros((2, 2, 3), np.float32)}, {}),
        lambda: relight({"a": np.zeros((2, 2, 3), np.float32)}, {"a": np.zeros((3, 4))}),
        lambda: relight({"a": np.zeros((2, 3), np.float32)}, {"a": np.zeros((3, 3))}),
        lambda: spectral_radiance(np.zeros(4), np.eye(M), np.ones(M)),
    ],
)
def test_bad_input(call):
    with pytest.raises(SpectralError):
        call()


#: Y error of a white through the default 16-band camera and a Wiener G (estimation error)
WIENER_WHITE_RTOL = 0.01


@pytest.mark.parametrize("name", ["D65", "A", "FL11", "E"])
def test_white_through_default_bands_and_wiener(name):
    import spectral

    bands = spectral.BandModel.default()
    G = spectral.wiener_matrix(bands.H, prior="ohta", noise=1e-4)
    c = bands.H @ np.full(bands.wavelengths.size, 1.0 / np.pi)
    XYZ = relight_matrix(G, spectral.illuminant(name, bands.wavelengths), bands.wavelengths) @ c
    assert XYZ[1] == pytest.approx(100.0, rel=WIENER_WHITE_RTOL)


def test_package_name_relight_is_the_function():
    import spectral

    bands, M3 = np.ones((2, 2, 3), np.float32), np.eye(3)
    np.testing.assert_array_equal(spectral.relight({"g": bands}, {"g": M3}), bands)
    assert spectral.relight is relight and spectral.relight_matrix is relight_matrix
    assert spectral.spectral_radiance is spectral_radiance
