"""Illuminants: every name loads, reference shapes, formulas, files and their validation."""

from __future__ import annotations

import json
import warnings

import colour
import numpy as np
import pytest

import spectral
from spectral import SpectralError, SpectralWarning
from spectral.core.illuminants import DAYLIGHT_CCT_FACTOR, illuminant, illuminant_names

WL = spectral.WAVELENGTHS
REL_TOL = 1e-6
DAYLIGHT_TOL = 2e-3  # D65 table vs the D-series formula (rounding of M1, M2 and the table)


def test_every_listed_name_loads_normalised():
    names = illuminant_names()
    assert names[0] == "A" and "Kinoton 75P" in names and "D:6500" in names
    for name in names:
        spd = illuminant(name)
        assert spd.shape == WL.shape and np.all(np.isfinite(spd)) and spd.min() >= 0
        assert np.interp(560, WL, spd) == pytest.approx(1.0) or spd.max() == pytest.approx(1.0)


def test_truncated_builtin_warns_on_extrapolation():
    with pytest.warns(SpectralWarning, match="extrapolated"):
        illuminant("ISO 7589 Photographic Daylight")


def test_A_matches_blackbody_2856K_shape():
    a = illuminant("A")
    bb = colour.colorimetry.planck_law(WL * 1e-9, 2856.0)
    np.testing.assert_allclose(a, bb / np.interp(560, WL, bb), rtol=2e-3)
    np.testing.assert_allclose(illuminant("blackbody:2856"), a, rtol=2e-3)


def test_daylight_formula_reproduces_D65():
    d65 = illuminant("D65")
    np.testing.assert_allclose(illuminant("D:6500"), d65, rtol=DAYLIGHT_TOL, atol=DAYLIGHT_TOL)
    # the CIE's nominal 6500 K is 6504 K on the modern temperature scale
    assert 6500 * DAYLIGHT_CCT_FACTOR == pytest.approx(6504, abs=0.5)


@pytest.mark.parametrize(
    "bad", ["blackbody:50", "D:3000", "D:abc", "no-such-light", "blackbody:nan"]
)
def test_bad_specs_raise(bad):
    with pytest.raises(SpectralError):
        illuminant(bad)


def test_other_grids_and_copies():
    wl = spectral.make_grid(400, 700, 1)
    spd = illuminant("D65", wl)
    assert spd.shape == wl.shape and spd[160] == pytest.approx(1.0)
    spd[:] = 0  # a copy: the cache is not affected
    assert illuminant("D65", wl)[160] == pytest.approx(1.0)


def _write_csv(path, wl, values, header=True):
    lines = (["wavelength,value"] if header else []) + [
        f"{w},{v}" for w, v in zip(wl, values, strict=True)
    ]
    path.write_text("\n".join(lines))
    return path


@pytest.mark.parametrize("header", [True, False])
def test_csv_round_trip(tmp_path, header):
    ref = illuminant("FL11")
    path = _write_csv(tmp_path / "fl11.csv", WL, ref * 3.0, header)
    np.testing.assert_allclose(illuminant(path), ref, rtol=REL_TOL)


def test_json_forms_round_trip(tmp_path):
    ref = illuminant("A")
    a = tmp_path / "a.json"
    a.write_text(json.dumps({"wavelengths": WL.tolist(), "values": (ref * 7).tolist()}))
    b = tmp_path / "b.json"
    b.write_text(json.dumps(np.column_stack([WL, ref]).tolist()))
    np.testing.assert_allclose(illuminant(str(a)), ref, rtol=REL_TOL)
    np.testing.assert_allclose(illuminant(b), ref, rtol=REL_TOL)


def test_spdx_round_trip_with_colour_writer(tmp_path):
    ref = illuminant("D50")
    sd = colour.SpectralDistribution(dict(zip(WL, ref * 2.0, strict=True)))
    tm = colour.SpectralDistribution_IESTM2714(
        path=str(tmp_path / "d50.spdx"),
        header=colour.io.Header_IESTM2714(manufacturer="test"),
        spectral_quantity="relative",
        data=sd.values,
        domain=sd.wavelengths,
    )
    tm.write()
    np.testing.assert_allclose(illuminant(tmp_path / "d50.spdx"), ref, rtol=REL_TOL)


@pytest.mark.parametrize(
    ("wl", "values", "message"),
    [
        ([400, 500, 500, 600], [1, 1, 1, 1], "strictly increasing"),
        ([600, 500, 400, 300], [1, 1, 1, 1], "strictly increasing"),
        ([400, 500, 600, 700], [1, np.nan, 1, 1], "finite"),
        ([400, 500, 600, 700], [1, -0.5, 1, 1], "non-negative"),
        ([900, 1000, 1100, 1200], [1, 1, 1, 1], "overlap"),
    ],
)
def test_bad_files_raise_with_reason(tmp_path, wl, values, message):
    path = _write_csv(tmp_path / "bad.csv", wl, values)
    with pytest.raises(SpectralError, match=message):
        illuminant(path)


def test_partial_file_warns_on_extrapolation(tmp_path):
    path = _write_csv(tmp_path / "part.csv", [450, 560, 700], [1, 2, 3])
    with pytest.warns(SpectralWarning, match="extrapolated"):
        spd = illuminant(path)
    assert spd[0] == pytest.approx(0.5)


def test_malformed_files(tmp_path):
    (tmp_path / "x.json").write_text("{not json")
    (tmp_path / "y.spdx").write_text("<IESTM2714></IESTM2714>")
    (tmp_path / "z.csv").write_text("a,b\n400,1\nfoo,bar\n")
    for name, msg in (("x.json", "JSON"), ("y.spdx", "SpectralData"), ("z.csv", "line 3")):
        with pytest.raises(SpectralError, match=msg):
            illuminant(tmp_path / name)


def test_default_names_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in ("D65", "A", "Kinoton 75P", "FL11", "LED-B1"):
            illuminant(name)


def test_narrow_line_is_normalised_to_its_peak(tmp_path):
    # no power at 560 nm: fall back to peak 1 rather than dividing by ~0
    path = _write_csv(tmp_path / "laser.csv", [380, 630, 632, 634, 780], [0, 0, 5, 0, 0])
    spd = illuminant(path, spectral.make_grid(380, 780, 1))
    assert spd.max() == pytest.approx(1.0) and np.all(np.isfinite(spd))


def test_all_zero_file_raises(tmp_path):
    with pytest.raises(SpectralError, match="no power"):
        illuminant(_write_csv(tmp_path / "zero.csv", [380, 780], [0, 0]))


def test_edited_file_is_reread(tmp_path):
    path = _write_csv(tmp_path / "s.csv", WL, np.ones(WL.size))
    first = illuminant(path)
    _write_csv(path, WL, WL / 560.0)
    import os

    os.utime(path, (1, 1))  # a distinct modification time, without sleeping
    assert not np.allclose(illuminant(path), first)


@pytest.mark.parametrize("sep", [",", ";", "\t", " ", ", "])
def test_csv_separators_and_comments(tmp_path, sep):
    ref = illuminant("D65")
    lines = ["# measured with a spectroradiometer", f"nm{sep}W/m2/nm"]
    lines += [f"{w}{sep}{v}  # row" for w, v in zip(WL, ref, strict=True)]
    path = tmp_path / "d65.txt"
    path.write_text("\n".join(lines))
    np.testing.assert_allclose(illuminant(path), ref, rtol=REL_TOL)


# --- RGB basis (environment components) ----------------------------------------


def test_rgb_basis_sums_to_D65_and_loads_by_name():
    wl = spectral.WAVELENGTHS
    basis = spectral.rgb_basis(wl)
    d65 = colour.SDS_ILLUMINANTS["D65"]
    np.testing.assert_allclose(basis.sum(axis=0), np.interp(wl, d65.wavelengths, d65.values), rtol=1e-4)
    for k, c in enumerate("RGB"):
        spec = spectral.IlluminantSpec(f"mallett2019:{c}")
        assert spec.kind == "basis"
        got = illuminant(spec, wl)
        np.testing.assert_allclose(got / got.max(), basis[k] / basis[k].max(), rtol=1e-12)
    np.testing.assert_array_equal(illuminant("mallett2019:g", wl), illuminant("mallett2019:G", wl))


def test_rgb_basis_shares_are_the_luminance_of_each_component():
    shares = spectral.rgb_basis_shares()
    assert shares.sum() == pytest.approx(1.0)
    assert shares[1] > shares[0] > shares[2] > 0  # green carries most of the luminance
    # a white of linear sRGB (1, 1, 1) upsampled is D65: its RGB components have the sRGB Y weights
    np.testing.assert_allclose(shares, [0.2126, 0.7152, 0.0722], atol=0.01)


@pytest.mark.parametrize("bad", ["mallett2019:X", "mallett2019:"])
def test_bad_basis_components_raise(bad):
    with pytest.raises(SpectralError, match="component"):
        spectral.IlluminantSpec(bad)
    with pytest.raises(SpectralError, match="component"):
        illuminant(bad)


def test_sampled_illuminant_is_the_same_spd_as_its_file(tmp_path):
    wl = np.arange(370.0, 800.0, 7.0)
    values = np.exp(-0.5 * ((wl - 520.0) / 60.0) ** 2) + 0.1
    spec = spectral.SampledIlluminant("envspec:sky.exr#S0", wl, values)
    path = _write_csv(tmp_path / "s.csv", wl, values)
    for grid in (WL, WL[::2]):  # resampled and normalised as a file is
        np.testing.assert_allclose(illuminant(spec, grid), illuminant(path, grid), rtol=1e-12)
    assert str(spec).startswith("envspec:sky.exr#S0@") and len(str(spec)) == len(spec.name) + 17
    other = spectral.SampledIlluminant("envspec:sky.exr#S0", wl, values * 1.001)
    assert str(other) != str(spec) and other != spec
    assert spec == spectral.SampledIlluminant(spec.name, wl.tolist(), values.tolist())
    assert not spec.values.flags.writeable


@pytest.mark.parametrize("wl, values, message", [
    ([500.0], [1.0], "at least 2"),
    ([500.0, 400.0], [1.0, 1.0], "increasing"),
    ([400.0, 500.0], [1.0, -1.0], "non-negative"),
    ([400.0, 500.0], [np.nan, 1.0], "finite"),
])
def test_bad_sampled_illuminants_raise(wl, values, message):
    with pytest.raises(SpectralError, match=message):
        spectral.SampledIlluminant("bad", wl, values)
