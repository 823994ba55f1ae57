"""Display profiles: bundled files, JSON round trip, validation, fit to measured ramps."""

from __future__ import annotations

import json

import numpy as np
import pytest

from spectral import WAVELENGTHS, SpectralError
from spectral.core.colorimetry import spectra_to_XYZ
from spectral.display.measurements import read_ramps_csv, write_ramps_csv
from spectral.display.profile import DisplayProfile, display_profile_names, fit_profile, to_json
from spectral.display.tone import ToneResponse

BUNDLED = ("six-primary", "sRGB", "P3", "apple-studio-display", "crt-brainard-1997")
XY_TOL = 1e-4
FIT_TOL = 1e-6


def _gauss(c, w=30.0):
    return np.exp(-0.5 * ((WAVELENGTHS - c) / (w / 2.3548)) ** 2)


def _profile(**kw):
    base = dict(
        name="t",
        wavelengths=WAVELENGTHS,
        primaries=np.stack([_gauss(c) for c in (450, 540, 610)]),
        black=np.zeros(WAVELENGTHS.size),
        tone=ToneResponse.gamma_all(2.2, 3),
        wiring={"kind": "rgb"},
    )
    base.update(kw)
    return DisplayProfile(**base)


def test_bundled_names_present():
    assert set(BUNDLED) <= set(display_profile_names())


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_profiles_load_with_white_Y_100(name):
    p = DisplayProfile.load(name)
    assert p.white[1] == pytest.approx(100.0)
    assert p.primaries.shape == (p.n_primaries, WAVELENGTHS.size)
    assert np.allclose(p.primaries_XYZ().sum(0) + p.black_XYZ(), p.white)


@pytest.mark.parametrize(
    "name,xy",
    [
        ("sRGB", [(0.64, 0.33), (0.30, 0.60), (0.15, 0.06)]),
        ("P3", [(0.68, 0.32), (0.265, 0.69), (0.15, 0.06)]),
    ],
)
def test_reference_monitor_chromaticities(name, xy):
    C = DisplayProfile.load(name).primaries_XYZ()
    got = C[:, :2] / C.sum(1, keepdims=True)
    assert np.allclose(got, xy, atol=5e-4)  # P3 red is a hair outside the locus (make_profiles)


def test_six_primary_white_is_D65_and_aliases():
    p = DisplayProfile.load("Six")
    assert p.n_primaries == 6 and p.wiring["kind"] == "dual-rgb"
    xy = p.white[:2] / p.white.sum()
    assert np.allclose(xy, (0.3127, 0.3290), atol=XY_TOL)
    assert DisplayProfile.load("display p3").name == "P3"


def test_save_load_round_trip(tmp_path):
    p = DisplayProfile.load("six-primary")
    q = DisplayProfile.load(p.save(tmp_path / "p.json"))
    assert np.allclose(q.primaries, p.primaries) and np.allclose(q.black, p.black)
    assert (
        q.wiring == p.wiring and q.tone.gamma == p.tone.gamma and q.channel_names == p.channel_names
    )


def _write(tmp_path, doc):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(
    "edit,message",
    [
        (lambda d: d["primaries"][0]["spd"][10].__setitem__(1, -1.0), "non-negative"),
        (lambda d: d["black"][5].pop(), "expected \\[\\[wavelength, value\\]"),
        (lambda d: d.__setitem__("black", [[380, 0, 0], [385, 0, 0]]), "got shape \\(2, 3\\)"),
        (
            lambda d: d.__setitem__("tone", {"kind": "gamma", "gamma": [2.2, 2.2]}),
            "tone response has 2",
        ),
        (
            lambda d: d.__setitem__(
                "tone",
                {
                    "kind": "lut",
                    "drive": [0, 0.5, 1],
                    "linear": [[0, 0.6, 1], [0, 0.4, 1], [0, 0.7, 0.6]],
                },
            ),
            "not monotonic",
        ),
        (lambda d: d.__setitem__("wiring", {"kind": "6-channel"}), "needs 6 primaries"),
        (lambda d: d.__setitem__("white_XYZ", [50, 100, 50]), "disagrees"),
        (lambda d: d.__setitem__("format", "other"), "not a display profile"),
        (lambda d: d.pop("primaries"), "missing"),
    ],
)
def test_validation_errors(tmp_path, edit, message):
    doc = to_json(DisplayProfile.load("sRGB"))
    edit(doc)
    with pytest.raises(SpectralError, match=message):
        DisplayProfile.load(_write(tmp_path, doc))


def test_wrong_lengths_and_degenerate_primaries():
    with pytest.raises(SpectralError, match="wavelengths but"):
        _profile(black=np.zeros(5))
    with pytest.raises(SpectralError, match="fewer than 3"):
        _profile(primaries=np.stack([_gauss(540)] * 3))
    with pytest.raises(SpectralError, match="dual-rgb map"):
        _profile(
            primaries=np.stack([_gauss(c) for c in (440, 470, 510, 545, 590, 635)]),
            tone=ToneResponse.gamma_all(2.2, 6),
            wiring={"kind": "dual-rgb", "map": [[0, 1, 2], [2, 3, 4]]},
        )


def test_unknown_name_lists_bundled():
    with pytest.raises(SpectralError, match="six-primary"):
        DisplayProfile.load("no-such-display")


def test_tone_round_trip_and_lut_inverse():
    tone = ToneResponse("lut", drive=[0, 0.5, 1], linear=[[0, 0.2, 1], [0, 0.5, 1], [0, 0.8, 1]])
    s = np.linspace(0, 1, 11)[:, None].repeat(3, 1)
    assert np.allclose(tone.to_signals(tone.to_linear(s)), s)
    assert np.allclose(tone.to_linear(np.full(3, 0.5)), [0.2, 0.5, 0.8])


# ------------------------------------------------------------------ from_measurements
def _synthetic_measurements(rng, noise=0.0, white=True):
    true = _profile(
        primaries=np.stack([_gauss(c) for c in (450, 540, 610)]) * [[2.0], [3.0], [1.5]],
        black=0.01 * np.ones(WAVELENGTHS.size),
    )
    gammas = (1.8, 2.2, 2.6)
    drives = np.linspace(0, 1, 9)
    rows = {"wavelengths": WAVELENGTHS, "channel": [], "drive": [], "spectra": []}
    for i, g in enumerate(gammas):
        for d in drives:
            spec = true.black + d**g * true.primaries[i]
            rows["channel"].append(str(i)), rows["drive"].append(d)
            rows["spectra"].append(spec + noise * rng.standard_normal(spec.shape))
    if white:
        rows["channel"].append("white"), rows["drive"].append(1.0)
        rows["spectra"].append(true.black + true.primaries.sum(0))
    return true, gammas, drives, rows


def test_from_measurements_recovers_synthetic_display(tmp_path):
    true, gammas, drives, rows = _synthetic_measurements(np.random.default_rng(0))
    path = write_ramps_csv(tmp_path / "ramps.csv", rows)
    p = DisplayProfile.from_measurements(path, name="fitted")
    assert np.allclose(p.primaries, true.primaries, atol=FIT_TOL)
    assert np.allclose(p.black, true.black, atol=FIT_TOL)
    assert p.tone.kind == "lut" and p.additive
    assert np.allclose(p.tone.linear, drives[None, :] ** np.array(gammas)[:, None], atol=FIT_TOL)
    assert np.allclose(p.white, true.white, rtol=1e-6)


def test_from_measurements_noisy_is_close_and_monotonic():
    true, _, _, rows = _synthetic_measurements(np.random.default_rng(1), noise=1e-3)
    p = fit_profile(rows)
    assert np.all(np.diff(p.tone.linear, axis=1) >= 0)
    err = np.abs(spectra_to_XYZ(p.primaries) - spectra_to_XYZ(true.primaries)).max()
    assert err < 0.01 * spectra_to_XYZ(true.primaries).max()


def test_from_measurements_needs_full_drive(tmp_path):
    _, _, _, rows = _synthetic_measurements(np.random.default_rng(0), white=False)
    keep = [k for k, d in enumerate(rows["drive"]) if not (rows["channel"][k] == "1" and d == 1.0)]
    rows = {k: (v if k == "wavelengths" else [v[j] for j in keep]) for k, v in rows.items()}
    with pytest.raises(SpectralError, match="channel 1: no measurement at drive 1"):
        fit_profile(rows)


def test_read_ramps_csv_bad_header(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("a,b,380\n0,0,1\n")
    with pytest.raises(SpectralError, match="header"):
        read_ramps_csv(path)


def test_fitted_lut_profile_survives_json(tmp_path):
    _, _, _, rows = _synthetic_measurements(np.random.default_rng(2))
    p = fit_profile(rows, name="fitted")
    q = DisplayProfile.load(p.save(tmp_path / "fitted.json"))
    assert q.tone.kind == "lut" and np.allclose(q.tone.linear, p.tone.linear)
    assert np.allclose(q.white, p.white)
