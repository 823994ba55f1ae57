"""MeasuredBRDF: HDF5 round trip, validation errors, albedo, isotropic reduction, reciprocity."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from brdf_testing import DIFFUSE, lobe_model, sampled

from spectral import AngleGrid, MeasuredBRDF, SpectralError

#: midpoint quadrature of a multilinear table: the diffuse part integrates to kd
ALBEDO_TOL = 0.01


@pytest.fixture()
def iso():
    return sampled(AngleGrid.isotropic3d(20.0))


@pytest.fixture()
def full():
    return sampled(AngleGrid.full4d(20.0), width=(0.1, 0.3))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_save_load_round_trip_is_exact(tmp_path, full, dtype):
    b = full.with_signals(full.signals.astype(dtype), calibration_scale=2.5,
                          provenance={"rig": "sim", "exposure_ms": [10, 20], "date": "2026-12-13"})
    path = tmp_path / "m.h5"
    b.save(path)
    r = MeasuredBRDF.load(path)
    assert r.signals.dtype == dtype
    np.testing.assert_array_equal(r.signals, b.signals)
    assert r.grid == b.grid and r.grid.kind == "full4d"
    np.testing.assert_array_equal(r.H, b.H)
    np.testing.assert_array_equal(r.band_wavelengths, b.band_wavelengths)
    np.testing.assert_array_equal(r.band_centers_nm, b.band_centers_nm)
    assert (r.calibration_scale, r.isotropic, r.reciprocal, r.name, r.format_version) == (
        2.5, False, True, "test-lobe", "1.0")
    assert r.provenance == b.provenance
    q = (0.3, 1.0, 0.7, 4.0)
    np.testing.assert_array_equal(r.evaluate(*q), b.evaluate(*q))


def test_isotropic_round_trip(tmp_path, iso):
    iso.save(tmp_path / "i.h5")
    r = MeasuredBRDF.load(tmp_path / "i.h5")
    assert r.grid == iso.grid and r.isotropic


def test_file_has_no_object_data(tmp_path, iso):
    iso.save(tmp_path / "i.h5")
    kinds = []
    with h5py.File(tmp_path / "i.h5") as f:
        f.visititems(lambda name, obj: kinds.append(obj.dtype.kind)
                     if isinstance(obj, h5py.Dataset) else None)
    assert kinds and set(kinds) <= {"f", "i", "u"}


def _bad(b, **changes):
    return b.with_signals(changes.pop("signals", b.signals), **changes)


@pytest.mark.parametrize("case, match", [
    ("nan", "NaN"),
    ("negative", "noise floor"),
    ("shape", "signals shape"),
    ("H", "H shape"),
    ("centers", "band_centers_nm"),
    ("scale", "calibration_scale"),
    ("int", "float32/float64"),
    ("iso_flag", "isotropic=True"),
    ("wavelengths", "strictly increasing"),
])
def test_validation_errors(iso, case, match):
    s = iso.signals.copy()
    bad = {
        "nan": lambda: _bad(iso, signals=np.where(s > 0.5, np.nan, s)),
        "negative": lambda: _bad(iso, signals=s - 0.5 * s.max()),
        "shape": lambda: _bad(iso, signals=s[:, :, :-1]),
        "H": lambda: _bad(iso, H=iso.H[:-1]),
        "centers": lambda: _bad(iso, band_centers_nm=iso.band_centers_nm[:3]),
        "scale": lambda: _bad(iso, calibration_scale=0.0),
        "int": lambda: _bad(iso, signals=(s * 100).astype(np.int32)),
        "iso_flag": lambda: _bad(iso, isotropic=False),
        "wavelengths": lambda: _bad(iso, band_wavelengths=iso.band_wavelengths[::-1]),
    }[case]()
    with pytest.raises(SpectralError, match=match):
        bad.validate()


def test_small_negative_noise_is_accepted(iso):
    noisy = iso.signals - 0.01 * iso.signals.max()
    _bad(iso, signals=noisy).validate()


def test_bad_grids_are_rejected():
    with pytest.raises(SpectralError, match="strictly increasing"):
        AngleGrid("isotropic3d", {"theta_i": [0, 0.5, 0.3], "theta_o": [0, 1], "dphi": [0, 1]})
    with pytest.raises(SpectralError, match="missing axes"):
        AngleGrid("full4d", {"theta_i": [0, 0.5]})
    with pytest.raises(SpectralError, match="must lie in"):
        AngleGrid("isotropic3d", {"theta_i": [0, 1.6], "theta_o": [0, 1], "dphi": [0, 1]})
    with pytest.raises(SpectralError, match="unknown angle grid kind"):
        AngleGrid("sphere", {})


@pytest.mark.parametrize("what, match", [
    ("not_hdf5", "not a readable HDF5"),
    ("missing_signals", "missing dataset /signals"),
    ("format", "format is"),
    ("version", "not supported"),
])
def test_load_errors(tmp_path, iso, what, match):
    path = tmp_path / "bad.h5"
    if what == "not_hdf5":
        path.write_bytes(b"garbage" * 10)
    else:
        iso.save(path)
        with h5py.File(path, "a") as f:
            if what == "missing_signals":
                del f["signals"]
            elif what == "format":
                f.attrs["format"] = "something-else"
            else:
                f.attrs["format_version"] = "7.0"
    with pytest.raises(SpectralError, match=match) as info:
        MeasuredBRDF.load(path)
    assert "bad.h5" in str(info.value)


def test_albedo_of_a_diffuse_table_is_its_reflectance():
    b = sampled(AngleGrid.isotropic3d(10.0), peak=0.0)
    np.testing.assert_allclose(b.albedo_estimate(), DIFFUSE, rtol=ALBEDO_TOL)


def test_to_isotropic_of_an_isotropic_model_matches_the_isotropic_table():
    full = sampled(AngleGrid.full4d(20.0), width=(0.3, 0.3), peak=0.5)
    iso = sampled(AngleGrid.isotropic3d(20.0), width=(0.3, 0.3), peak=0.5)
    red = full.to_isotropic()
    assert red.grid == iso.grid and red.isotropic
    np.testing.assert_allclose(red.signals, iso.signals, rtol=1e-4, atol=1e-6)


def test_to_isotropic_averages_an_anisotropic_lobe():
    full = sampled(AngleGrid.full4d(20.0), width=(0.1, 0.4), peak=1.0)
    red = full.to_isotropic()
    q = (np.radians(40.0), 0.0, np.radians(40.0), np.pi)
    phis = full.grid["phi_i"]
    mean = np.mean([full.evaluate(q[0], p, q[2], p + np.pi) for p in phis], axis=0)
    np.testing.assert_allclose(red.evaluate(*q), mean, rtol=1e-5)


def test_fold_reciprocity_symmetrises_f():
    b = sampled(AngleGrid.full4d(20.0), width=(0.2, 0.3))
    rng = np.random.default_rng(3)
    noisy = b.with_signals(b.signals * rng.uniform(0.9, 1.1, b.signals.shape).astype(np.float32))
    folded = noisy.fold_reciprocity()
    ti, pi, to, po = b.grid.nodes()
    f_io = folded.evaluate(ti, pi, to, po) / np.cos(ti)[..., None]
    f_oi = folded.evaluate(to, po, ti, pi) / np.cos(to)[..., None]
    np.testing.assert_allclose(f_io, f_oi, rtol=1e-5, atol=1e-6)


def test_reciprocal_swap_fills_missing_incidence():
    """A table measured for θi ≤ 40° only answers θi = 60° from c(o, i) cos θi / cos θo."""
    theta_o = np.radians(np.arange(0, 81, 20.0))
    grid = AngleGrid("isotropic3d", {"theta_i": theta_o[:3], "theta_o": theta_o,
                                     "dphi": np.radians(np.arange(0, 181, 20.0))})
    b = sampled(grid, width=(0.3, 0.3), peak=0.5)
    ti, to = np.radians(60.0), np.radians(20.0)
    np.testing.assert_allclose(b.evaluate(ti, 0.0, to, np.pi)[0],
                               lobe_model(ti, 0.0, to, np.pi, width=(0.3, 0.3), peak=0.5)[0],
                               rtol=1e-5)


def test_evaluation_is_counted(iso):
    iso.evaluate(np.zeros(5), 0.0, 0.3, 0.0)
    assert (iso.n_evaluations, iso.n_samples) == (1, 5)


def test_repr_is_short(full):
    text = repr(full)
    assert "full4d" in text and "8 bands" in text and len(text) < 300
