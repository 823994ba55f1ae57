"""VMSC: identity round trip for identical devices, spectra to bands, shapes and errors."""

from __future__ import annotations

import numpy as np
import pytest

import spectral
from spectral import BandModel, SpectralError
from spectral.estimation.vmsc import spectra_to_bands, to_bands, vmsc_matrix
from spectral.estimation.wiener import wiener_matrix

WL = spectral.WAVELENGTHS
ROUND_TRIP_TOL = 1e-8  # without noise regularisation H G is the identity up to rounding


def test_identical_devices_round_trip():
    b = BandModel.default()
    G = wiener_matrix(b.H, "ohta", 0.0)
    np.testing.assert_allclose(vmsc_matrix(b, G), np.eye(16), atol=ROUND_TRIP_TOL)
    c = spectral.reflectance_set("tcs") @ b.H.T
    np.testing.assert_allclose(to_bands(b.H, G, c), c, atol=ROUND_TRIP_TOL)


def test_identity_device_round_trip_is_exact():
    ident = BandModel.identity(WL)
    s = spectral.reflectance_set("vs")
    np.testing.assert_array_equal(to_bands(ident, np.eye(WL.size), s), s)


@pytest.mark.parametrize("step", [1, 5, 10])
def test_spectra_to_bands_broadcasts(step):
    wl = spectral.make_grid(380, 780, step)
    b = BandModel.gaussian_set(6, wavelengths=wl)
    s = np.ones((2, 3, wl.size))
    c = spectra_to_bands(b, s)
    assert c.shape == (2, 3, 6)
    np.testing.assert_allclose(c, np.broadcast_to(b.white_signal(), c.shape), rtol=1e-12)


def test_rgb_camera_to_16_bands_and_back_to_rgb():
    rgb = BandModel.from_rgb_camera("Sony A7R3")
    ours = BandModel.default()
    G_rgb = wiener_matrix(rgb.H, "ohta", 1e-6)
    c_rgb = spectral.reflectance_set("ohta") @ rgb.H.T
    c16 = to_bands(ours, G_rgb, c_rgb)
    assert c16.shape == (24, 16) and np.all(np.isfinite(c16))
    # white in, about white out: 3 bands estimate a smooth spectrum, worst at the blue end
    white16 = to_bands(ours, G_rgb, rgb.white_signal())
    assert abs(white16.mean() / 0.5 - 1) < 0.05 and np.all(np.abs(white16 / 0.5 - 1) < 0.4)


def test_shape_errors():
    b = BandModel.default()
    with pytest.raises(SpectralError):
        vmsc_matrix(b, np.ones((10, 3)))
    with pytest.raises(SpectralError):
        to_bands(b, np.ones((WL.size, 3)), np.ones(4))
    with pytest.raises(SpectralError):
        spectra_to_bands(b, np.ones(5))
