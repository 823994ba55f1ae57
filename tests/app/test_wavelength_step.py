"""The render grid setting (RenderSettings.wavelength_step): H, prior, G, W and CMFs on 1–20 nm."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import erf

import spectral
from app.cli import main
from app.core import quality, stages
from app.core.pipeline import Pipeline
from app.core.settings import WAVELENGTH_STEPS, RenderSettings
from spectral.core.wavelengths import make_grid, resample_weights

SIZE = (64, 48)
#: 1 nm against 5 nm under a smooth illuminant (measured about 0.02 ΔE00 on the demo)
SMOOTH_DE = 0.15
#: FL11 on a 20 nm grid misses its lines: at least this much worse than 5 nm, and visibly wrong
SPIKY_RATIO, SPIKY_MIN_DE = 10.0, 1.0
#: a resampled Gaussian band (40 nm FWHM, σ = 17 nm) against its analytic bin integrals, as a
#: fraction of the peak: linear interpolation between 5 nm samples is off by at most
#: Δ²/8 · max|f''| = 25 / (8 σ²) = 1.08 % of the peak
BAND_RTOL = 0.0115


@pytest.fixture()
def pipe(demo_path):
    return Pipeline.from_file(demo_path, size=SIZE, material="red-satin", illuminant="D65")


def _de_against(pipe, step: float, ref_step: float) -> float:
    pipe.set_wavelength_step(ref_step)
    ref = pipe.render().XYZ.copy()
    pipe.set_wavelength_step(step)
    frame = pipe.render()
    return quality.mean_de(frame.XYZ, frame.hit, ref, frame.hit, quality.white_XYZ(pipe))


# ---------------------------------------------------------------------- settings
def test_default_step_is_the_library_grid(pipe):
    assert RenderSettings().wavelength_step == 5.0
    assert pipe.wavelengths is spectral.WAVELENGTHS
    material = pipe.band_model()
    np.testing.assert_array_equal(pipe.band_matrix(), material.H)
    G = spectral.estimation_matrix("wiener", material.H, prior="ohta",
                                   noise=stages.noise_argument("camera"),
                                   wavelengths=spectral.WAVELENGTHS)
    np.testing.assert_array_equal(pipe.G(), G)


def test_step_5_renders_the_same_bits_after_a_detour(pipe):
    first = pipe.render()
    XYZ, srgb = first.XYZ.copy(), first.srgb.copy()
    pipe.set_wavelength_step(10.0)
    assert not np.array_equal(pipe.render().XYZ, XYZ)
    pipe.set_wavelength_step(5.0)
    again = pipe.render()
    np.testing.assert_array_equal(again.XYZ, XYZ)
    np.testing.assert_array_equal(again.srgb, srgb)


@pytest.mark.parametrize("step", WAVELENGTH_STEPS)
def test_json_round_trip(tmp_path, step):
    s = RenderSettings(part="x.step", wavelength_step=step)
    s.to_json(tmp_path / "v.json")
    back = RenderSettings.from_json(tmp_path / "v.json")
    assert back == s and back.wavelength_step == step


def test_json_without_the_key_reads_as_5_nm():
    doc = json.loads(RenderSettings().to_json())
    del doc["spectral"]["wavelength_step"]
    assert RenderSettings.from_json(json.dumps(doc)).wavelength_step == 5.0


@pytest.mark.parametrize("bad", [0.0, 2.0, 7, 25.0, -5.0, "fine", None])
def test_bad_step_is_refused(bad):
    with pytest.raises(ValueError, match="wavelength_step must be"):
        RenderSettings(wavelength_step=bad)


def test_bad_step_in_json_is_refused():
    doc = json.loads(RenderSettings().to_json())
    doc["spectral"]["wavelength_step"] = 3
    with pytest.raises(ValueError, match="one of 1, 5, 10, 20 nm, got 3"):
        RenderSettings.from_json(json.dumps(doc))


def test_pipeline_refuses_a_bad_step_and_keeps_its_settings(pipe):
    with pytest.raises(ValueError, match="wavelength_step"):
        pipe.set_wavelength_step(4.0)
    assert pipe.settings.wavelength_step == 5.0


# ---------------------------------------------------------------------- pipeline
@pytest.mark.parametrize("step", [1.0, 10.0, 20.0])
def test_every_spectral_operand_is_on_the_grid(pipe, step):
    pipe.set_wavelength_step(step)
    wl = make_grid(380.0, 780.0, step)
    np.testing.assert_array_equal(pipe.wavelengths, wl)
    n = pipe.band_model().n_bands
    assert pipe.band_matrix().shape == (n, wl.size)
    assert pipe.G().shape == (wl.size, n)
    np.testing.assert_allclose(pipe.band_matrix().sum(axis=1), pipe.band_model().H.sum(axis=1),
                               rtol=1e-12)


def test_changing_the_step_is_a_relight(pipe):
    pipe.render()
    before = dict(pipe.counters)
    for step in (1.0, 20.0, 5.0):
        pipe.set_wavelength_step(step)
        pipe.render()
    after = pipe.counters
    assert {k: after[k] - before[k] for k in after} == {
        "tessellate": 0, "raycast": 0, "shade": 0, "relight": 3, "display": 3}


def test_probe_and_spectral_image_report_the_grid(pipe):
    pipe.set_wavelength_step(1.0)
    frame = pipe.render()
    y, x = np.argwhere(frame.hit)[len(np.argwhere(frame.hit)) // 2]
    pr = pipe.probe(int(x), int(y))
    np.testing.assert_array_equal(pr["wavelengths"], make_grid(380.0, 780.0, 1.0))
    assert pr["spectrum"].shape == (401,)
    # the spectrum integrates to the pixel's XYZ on the same grid
    np.testing.assert_allclose(spectral.colorimetry.spectra_to_XYZ(pr["spectrum"], pr["wavelengths"]),
                               frame.XYZ[y, x], rtol=1e-4)
    assert pipe.spectral_image().shape == SIZE[::-1] + (401,)


def test_six_primary_display_follows_the_grid(pipe):
    pipe.set_display("six-primary")
    pipe.set_wavelength_step(10.0)
    frame = pipe.render()
    assert frame.signals.shape == SIZE[::-1] + (6,)
    assert np.isfinite(frame.signals).all()


@pytest.mark.parametrize("illuminant", ["D65", "A"])
def test_1_nm_and_5_nm_agree_under_a_smooth_illuminant(pipe, illuminant):
    pipe.set_illuminant(illuminant)
    assert _de_against(pipe, 5.0, 1.0) < SMOOTH_DE


def test_fl11_on_a_20_nm_grid_is_clearly_worse_than_on_5_nm(pipe):
    pipe.set_illuminant("FL11")
    de5, de20 = _de_against(pipe, 5.0, 1.0), _de_against(pipe, 20.0, 1.0)
    assert de20 > SPIKY_MIN_DE
    assert de20 > SPIKY_RATIO * de5


def test_render_cli_takes_the_step(tmp_path, demo_path):
    js = tmp_path / "r.json"
    args = ["render", demo_path, "--out", str(tmp_path / "a.png"), "--width", "32", "--height", "24"]
    assert main([*args, "--wavelength-step", "10", "--json", str(js)]) == 0
    assert js.exists()


def test_render_cli_refuses_a_bad_step(tmp_path, demo_path, capsys):
    args = ["render", demo_path, "--out", str(tmp_path / "a.png"), "--width", "32", "--height", "24"]
    with pytest.raises(SystemExit) as exited:  # an argparse usage error: one line, exit 2
        main([*args, "--wavelength-step", "3"])
    assert exited.value.code == 2
    assert "one of 1, 5, 10, 20 nm" in capsys.readouterr().err


# ---------------------------------------------------------------------- resample_weights
def _gaussian(wl, centre, fwhm):
    return np.exp(-4 * np.log(2) * ((wl - centre) / fwhm) ** 2)


def _gaussian_bin_integral(wl, step, centre, fwhm):
    """∫ of the Gaussian over each bin [λ − step/2, λ + step/2] (analytic)."""
    sigma = fwhm / np.sqrt(8 * np.log(2))
    z = lambda x: erf((x - centre) / (sigma * np.sqrt(2)))  # noqa: E731
    return sigma * np.sqrt(np.pi / 2) * (z(wl + step / 2) - z(wl - step / 2))


@pytest.mark.parametrize("step", [1.0, 10.0, 20.0])
def test_resampled_gaussian_band_is_its_bin_integral(step):
    wl5, wl = spectral.WAVELENGTHS, make_grid(380.0, 780.0, step)
    H5 = _gaussian(wl5, 550.0, 40.0) * 5.0
    H = resample_weights(wl5, H5, wl)
    expected = _gaussian_bin_integral(wl, step, 550.0, 40.0)
    np.testing.assert_allclose(H, expected, atol=BAND_RTOL * expected.max())


def test_same_grid_is_a_copy_and_shapes_broadcast():
    H = np.random.default_rng(0).random((2, 3, 81))
    same = resample_weights(spectral.WAVELENGTHS, H, spectral.WAVELENGTHS)
    np.testing.assert_array_equal(same, H)
    assert same is not H
    assert resample_weights(spectral.WAVELENGTHS, H, make_grid(380.0, 780.0, 20.0)).shape == (2, 3, 21)


def test_resample_weights_refuses_a_shape_mismatch():
    with pytest.raises(spectral.SpectralError, match="81 wavelengths"):
        resample_weights(spectral.WAVELENGTHS, np.ones(80), make_grid(380.0, 780.0, 10.0))


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.0, 10.0), min_size=81, max_size=81), st.sampled_from([1.0, 10.0, 20.0]))
def test_resampling_keeps_the_integral(values, step):
    w = np.asarray(values)
    out = resample_weights(spectral.WAVELENGTHS, w, make_grid(380.0, 780.0, step))
    assert np.all(out >= 0)
    np.testing.assert_allclose(out.sum(), w.sum(), rtol=1e-9, atol=1e-12)
