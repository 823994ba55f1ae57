"""Band models: the default rig, the filter shape against real scans, constructors, JSON."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

import spectral
from spectral import BandModel, CameraNoise, SpectralError
from spectral.estimation.bands import WHITE_SIGNAL, bandpass_transmittance, kaf8300_qe

WL = spectral.WAVELENGTHS
SCAN_RMS_TOL = 0.005  # rms residual of the shape model fitted to a scan (transmission 0-1)
THORLABS_CWL_TOL_NM = 2.0  # Thorlabs' tolerances for FB-10 filters: CWL ±2 nm, FWHM 10 ±2 nm
THORLABS_FWHM_TOL_NM = 2.0


def test_default_model_shape_and_white():
    b = BandModel.default()
    assert b.n_bands == 16 and b.H.shape == (16, WL.size)
    np.testing.assert_allclose(b.centers_nm, np.arange(400, 701, 20))
    np.testing.assert_allclose(b.white_signal(), WHITE_SIGNAL, rtol=1e-12)
    assert np.all(b.H >= 0) and not b.H.flags.writeable
    peaks = WL[np.argmax(b.H, axis=1)]
    assert np.all(np.abs(peaks - b.centers_nm) <= 5.0)
    assert isinstance(b.noise, CameraNoise) and b.noise.bits == 12


def test_default_on_a_1nm_grid_has_20nm_fwhm():
    wl = spectral.make_grid(380, 780, 1)
    T = bandpass_transmittance(wl, 550.0, 20.0)
    above = wl[T >= 0.5 * T.max()]
    assert above[-1] - above[0] == pytest.approx(20.0, abs=1.0)
    assert BandModel.default(wl).H.shape == (16, wl.size)


@pytest.mark.parametrize("name", ["FB450-10", "FB550-10", "FB650-10"])
def test_filter_shape_model_fits_thorlabs_scans(shared_data, name):
    data = np.genfromtxt(
        shared_data / "spectral" / "thorlabs_filters_thor2" / f"{name}_transmission.csv",
        delimiter=",",
        skip_header=2,
    )
    keep = (data[:, 0] >= 380) & (data[:, 0] <= 780)
    wl, T = data[keep, 0], data[keep, 1] / 100.0
    nominal = float(name[2:5])

    def residual(p):
        return bandpass_transmittance(wl, p[0], p[1], peak=p[2]) - T

    fit = least_squares(residual, [nominal, 10.0, 0.5])
    centre, fwhm, _ = fit.x
    assert abs(centre - nominal) <= THORLABS_CWL_TOL_NM
    assert abs(fwhm - 10.0) <= THORLABS_FWHM_TOL_NM
    assert np.sqrt(np.mean(fit.fun**2)) < SCAN_RMS_TOL


def test_qe_is_plausible():
    qe = kaf8300_qe(WL)
    assert 0.4 < qe.max() < 0.7 and WL[np.argmax(qe)] == pytest.approx(540, abs=40)


def test_gaussian_and_sets():
    g = BandModel.gaussian([450, 550, 650], 30.0)
    np.testing.assert_allclose(g.white_signal(), WHITE_SIGNAL)
    np.testing.assert_allclose(WL[np.argmax(g.H, axis=1)], [450, 550, 650])
    for n in (1, 2, 7, 16):
        s = BandModel.gaussian_set(n)
        assert s.n_bands == n and np.all(np.isfinite(s.H))
    with pytest.raises(SpectralError):
        BandModel.gaussian([500], -1)
    lamp = BandModel.gaussian([500], 20, lamp="A", qe=kaf8300_qe(WL))
    assert lamp.n_bands == 1


@pytest.mark.parametrize("step", [1, 5, 10])
def test_identity(step):
    wl = spectral.make_grid(400, 700, step)
    b = BandModel.identity(wl)
    np.testing.assert_array_equal(b.H, np.eye(wl.size))


@pytest.mark.parametrize("camera", ["Nikon 5100 (NPL)", "Sony A7R3", "IDS U3-3800CP"])
def test_rgb_cameras(camera):
    b = BandModel.from_rgb_camera(camera)
    assert b.n_bands == 3
    assert b.centers_nm[0] > b.centers_nm[1] > b.centers_nm[2]  # red, green, blue


def test_rgb_camera_unknown():
    with pytest.raises(SpectralError, match="unknown RGB camera"):
        BandModel.from_rgb_camera("no such camera")


def test_json_round_trip(tmp_path):
    b = BandModel.default()
    b.to_json(tmp_path / "b.json")
    c = BandModel.from_json(tmp_path / "b.json")
    np.testing.assert_allclose(c.H, b.H, rtol=1e-12)
    np.testing.assert_allclose(c.wavelengths, b.wavelengths)
    assert c.names == b.names and c.noise == b.noise and c.description == b.description


def test_json_bad(tmp_path):
    p = tmp_path / "x.json"
    p.write_text('{"format": "other"}')
    with pytest.raises(SpectralError, match="not a band model"):
        BandModel.from_json(p)


def test_model_validation():
    with pytest.raises(SpectralError, match="wavelength samples"):
        BandModel(np.ones((2, 5)), WL, [1, 2], [1, 1], ("a", "b"))
    with pytest.raises(SpectralError, match="names"):
        BandModel(np.ones((2, WL.size)), WL, [1, 2], [1, 1], ("a",))


def test_camera_noise_figures():
    n = CameraNoise()
    lsb = 1 / 4096
    floor = (9.3 / 25500) ** 2 + 0.04 / 25500 + lsb**2 / 12
    assert n.variance(0.0) == pytest.approx(floor)
    assert n.variance(0.5) == pytest.approx(floor + 0.5 / 25500)
    assert n.variance(np.ones((2, 3))).shape == (2, 3)
    assert CameraNoise(frames=4).variance(0.5) == pytest.approx(n.variance(0.5) / 4)


def test_equality_and_hash(tmp_path):
    a, b = BandModel.default(), BandModel.default()
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert a != BandModel.gaussian_set(16)
    a.to_json(tmp_path / "a.json")
    assert BandModel.from_json(tmp_path / "a.json") == a
