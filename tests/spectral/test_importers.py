"""Importers of foreign BRDF files: RGL tensor files (.bsdf) and NVIDIA MBSDF (.mbsdf)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from spectral import BandModel, MeasuredBRDF, SpectralError
from spectral.brdf.angles import angles_to_direction
from spectral.brdf.importers import IMPORTERS, import_brdf, load_mbsdf, load_rgl_bsdf
from spectral.brdf.importers.mbsdf import read_mbsdf
from spectral.brdf.importers.rgb_source import rgb_to_bands_matrix, srgb_sensitivities
from spectral.brdf.importers.rgl_warp import RGLBRDF
from spectral.brdf.importers.tensor_file import read_tensor_file

#: our vectorised warp vs Mitsuba 3.9.1's float32 evaluation
MITSUBA_RTOL, MITSUBA_ATOL = 1e-4, 1e-6
#: a neutral RGB maps to each band's white signal within this (prior + grey component)
GREY_TOL = 0.03
RGL_FILES = ("satin_rosaline_rgb.bsdf", "cardboard_rgb.bsdf")


@pytest.fixture(scope="module")
def brdf_dir(data_dir):
    return data_dir / "brdf"


@pytest.fixture(scope="module")
def bands():
    return BandModel.gaussian_set(8)


@pytest.fixture(scope="module")
def satin(brdf_dir, bands):
    return load_rgl_bsdf(brdf_dir / "satin_rosaline_rgb.bsdf", bands=bands, grid_step_deg=10)


@pytest.mark.parametrize("name", RGL_FILES)
def test_rgl_warp_matches_mitsuba(brdf_dir, name):
    ref = json.loads((brdf_dir / "rgl_mitsuba_reference.json").read_text())["files"][name]
    model = RGLBRDF(read_tensor_file(brdf_dir / name))
    wi = angles_to_direction(ref["theta_o"], ref["phi_o"])   # Mitsuba wi = viewer
    wo = angles_to_direction(ref["theta_i"], ref["phi_i"])   # Mitsuba wo = light
    np.testing.assert_allclose(model.eval(wi, wo), ref["rgb"], rtol=MITSUBA_RTOL,
                               atol=MITSUBA_ATOL)


def test_imported_table_evaluates_the_tensor_through_vmsc(brdf_dir, bands, satin):
    """At grid nodes the imported signals are T · (the tensor's RGB), T = H_v G_src."""
    ref = json.loads((brdf_dir / "rgl_mitsuba_reference.json").read_text())["files"][RGL_FILES[0]]
    model = RGLBRDF(read_tensor_file(brdf_dir / RGL_FILES[0]))
    ti, to, dphi = np.radians([30.0, 30.0, 40.0]), np.radians([30.0, 50.0, 60.0]), np.radians(
        [180.0, 180.0, 90.0])
    rgb = model.eval(angles_to_direction(to, dphi), angles_to_direction(ti, 0.0))
    expected = rgb @ rgb_to_bands_matrix(bands).T
    np.testing.assert_allclose(satin.evaluate(ti, 0.0, to, dphi), expected, rtol=1e-4, atol=1e-6)
    assert ref["rgb"][0][0] > 0.3   # the reference includes the bright specular direction


@pytest.mark.parametrize("name", RGL_FILES)
def test_rgl_albedo_is_plausible(brdf_dir, name):
    b = load_rgl_bsdf(brdf_dir / name, bands=BandModel.gaussian_set(8), grid_step_deg=10)
    albedo = b.albedo_estimate()
    assert np.all((albedo > 0) & (albedo < 1)), albedo
    assert b.isotropic and b.grid.kind == "isotropic3d"
    assert b.provenance["source_file"] == name and "sha256" in "".join(b.provenance)


def test_carpaint_albedo_is_plausible_and_red(brdf_dir, bands):
    b = load_mbsdf(brdf_dir / "carpaint_red.mbsdf", bands=bands)
    assert b.grid.shape == (45, 45, 90)
    albedo = b.albedo_estimate()
    assert np.all((albedo > 0) & (albedo < 1)), albedo
    centers = bands.centers_nm
    assert albedo[centers > 620].mean() > 2 * albedo[(centers > 480) & (centers < 580)].mean()


def test_small_mbsdf_layout(brdf_dir, bands):
    """The SDK's test file holds 0, 1, ..., 11 as [θin][θout][φ]: check indexing and grid."""
    table, channels = read_mbsdf(brdf_dir / "test_reflection_scalar_theta_2_phi_3.mbsdf")
    assert channels == 1
    np.testing.assert_array_equal(table[..., 0], np.arange(12.0).reshape(2, 2, 3))
    b = load_mbsdf(brdf_dir / "test_reflection_scalar_theta_2_phi_3.mbsdf", bands=bands)
    np.testing.assert_allclose(np.degrees(b.grid["theta_i"]), [22.5, 67.5])
    np.testing.assert_allclose(np.degrees(b.grid["dphi"]), [30.0, 90.0, 150.0])
    # grey: v cos θi times each band's white signal
    expected = 7.0 * np.cos(np.radians(67.5)) * bands.white_signal()
    np.testing.assert_allclose(b.signals[1, 0, 1], expected, rtol=1e-6)


def test_neutral_rgb_maps_to_white(bands):
    T = rgb_to_bands_matrix(bands)
    np.testing.assert_allclose(T.sum(axis=1), bands.white_signal(), rtol=GREY_TOL)
    H = srgb_sensitivities(bands.wavelengths)
    np.testing.assert_allclose(H.sum(axis=1), 1.0, rtol=1e-3)


def test_round_trip_through_hdf5(tmp_path, satin):
    satin.save(tmp_path / "satin.h5")
    r = MeasuredBRDF.load(tmp_path / "satin.h5")
    np.testing.assert_array_equal(r.signals, satin.signals)
    assert r.provenance == satin.provenance


@pytest.mark.parametrize("name, match", [
    ("test_file_format_error.mbsdf", "bad magic"),
])
def test_mbsdf_bad_magic(brdf_dir, name, match):
    with pytest.raises(SpectralError, match=match) as info:
        load_mbsdf(brdf_dir / name)
    assert name in str(info.value)


@pytest.mark.parametrize("cut", [30, 50, 1000])
def test_truncated_files_are_rejected(tmp_path, brdf_dir, cut):
    for name, loader in (("carpaint_red.mbsdf", load_mbsdf), ("cardboard_rgb.bsdf", load_rgl_bsdf)):
        bad = tmp_path / name
        bad.write_bytes((brdf_dir / name).read_bytes()[:cut])
        with pytest.raises(SpectralError, match="truncated|no reflection|not a tensor") as info:
            loader(bad)
        assert name in str(info.value)


@pytest.mark.parametrize("payload", [b"", b"tensor_file", b"\x00" * 400, b"hello world" * 50])
def test_garbage_is_rejected(tmp_path, payload):
    for suffix in IMPORTERS:
        bad = tmp_path / f"garbage{suffix}"
        bad.write_bytes(payload)
        with pytest.raises(SpectralError) as info:
            import_brdf(bad)
        assert bad.name in str(info.value)


def test_nan_in_mbsdf_is_rejected(tmp_path, brdf_dir):
    data = bytearray((brdf_dir / "test_reflection_scalar_theta_2_phi_3.mbsdf").read_bytes())
    data[-4:] = np.float32(np.nan).tobytes()
    bad = tmp_path / "nan.mbsdf"
    bad.write_bytes(bytes(data))
    with pytest.raises(SpectralError, match="NaN"):
        load_mbsdf(bad)


def test_rgl_missing_field_is_rejected(tmp_path, brdf_dir):
    data = (brdf_dir / "cardboard_rgb.bsdf").read_bytes().replace(b"rgb", b"xyz", 1)
    bad = tmp_path / "norgb.bsdf"
    bad.write_bytes(data)
    with pytest.raises(SpectralError, match="no field 'rgb'"):
        load_rgl_bsdf(bad)


def test_unknown_suffix(tmp_path):
    with pytest.raises(SpectralError, match="unknown BRDF file type"):
        import_brdf(tmp_path / "x.brdf")
