"""Hostile material files: every crafted or damaged file is refused with one SpectralError
line naming the file and the field, or read into finite, validated values; nothing else."""

from __future__ import annotations

import json
import os

import h5py
import numpy as np
import pytest
from brdf_testing import sampled
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spectral import AngleGrid, MeasuredBRDF, SpectralError


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    path = tmp_path_factory.mktemp("hostile") / "good.h5"
    sampled(AngleGrid.isotropic3d(30.0)).save(path)
    return path


def _edited(good, tmp_path, edit):
    path = tmp_path / "bad.h5"
    path.write_bytes(good.read_bytes())
    with h5py.File(path, "a") as f:
        edit(f)
    return path


def _replace(f, name, data, **kw):
    del f[name]
    f.create_dataset(name, data=data, **kw)


def _nested_json(depth):
    return "[" * depth + "]" * depth


CASES = {
    "calibration scale as an array": (lambda f: f.attrs.__setitem__("calibration_scale",
                                                                    np.ones(3)),
                                      "calibration_scale is an array"),
    "calibration scale as text": (lambda f: f.attrs.__setitem__("calibration_scale", "2"),
                                  "calibration_scale is str, expected a number"),
    "calibration scale infinite": (lambda f: f.attrs.__setitem__("calibration_scale", np.inf),
                                   "expected a finite number"),
    "signals as float16": (lambda f: _replace(f, "signals", f["signals"][()].astype(np.float16)),
                           "signals has dtype float16, expected float32 or float64"),
    "signals as a group": (lambda f: (f.__delitem__("signals"), f.create_group("signals")),
                           "/signals is a Group, expected a dataset"),
    "signals as text": (lambda f: _replace(f, "signals", np.array([b"a", b"b"])),
                        "expected float32 or float64"),
    "signals a soft link": (lambda f: (f.__delitem__("signals"),
                                       f.__setitem__("signals", h5py.SoftLink("/bands/H"))),
                            "SoftLink, expected a dataset stored in this file"),
    "provenance deeply nested": (lambda f: f.attrs.__setitem__("provenance",
                                                               _nested_json(100_000)),
                                 "provenance is JSON nested too deeply"),
    "provenance a list": (lambda f: f.attrs.__setitem__("provenance", json.dumps([1])),
                          "provenance must be a JSON object"),
    "isotropic as the string False": (lambda f: f.attrs.__setitem__("isotropic", "False"),
                                      "isotropic is 'False', expected a boolean"),
    "reciprocal as 7": (lambda f: f.attrs.__setitem__("reciprocal", 7),
                        "reciprocal is 7, expected a boolean"),
    "format as a number": (lambda f: f.attrs.__setitem__("format", 3),
                           "format is int, expected text"),
    "a 1000-cubed table": (lambda f: (f.__delitem__("signals"),
                                      f.create_dataset("signals", shape=(1000, 1000, 1000, 8),
                                                       dtype="f4", chunks=(10, 10, 10, 8))),
                           "over the limit"),
    "H zero": (lambda f: _replace(f, "bands/H", np.zeros_like(f["bands/H"][()])),
               "no sensitivity in the visible range"),
    "H negative": (lambda f: _replace(f, "bands/H", -f["bands/H"][()]),
                   "expected sensitivities >= 0"),
    "bands in the infrared": (lambda f: _replace(f, "bands/wavelengths",
                                                 f["bands/wavelengths"][()] + 600.0),
                              "no sensitivity in the visible range"),
    "grid node NaN": (lambda f: _replace(f, "grid/theta_i",
                                         np.where(np.arange(f["grid/theta_i"].shape[0]) == 1,
                                                  np.nan, f["grid/theta_i"][()])),
                      "theta_i"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_crafted_file_is_refused_with_one_line_naming_the_field(good, tmp_path, case):
    edit, expected = CASES[case]
    path = _edited(good, tmp_path, edit)
    with pytest.raises(SpectralError) as info:
        MeasuredBRDF.load(path)
    message = str(info.value)
    assert "bad.h5" in message and expected in message
    assert "\n" not in message


def test_the_size_limit_can_be_raised(good, tmp_path, monkeypatch):
    path = _edited(good, tmp_path, lambda f: None)
    monkeypatch.setenv("SPECTRACAD_MAX_MATERIAL_GB", "0.000001")  # ~1 kB: the table is larger
    with pytest.raises(SpectralError, match="raise it with SPECTRACAD_MAX_MATERIAL_GB"):
        MeasuredBRDF.load(path)
    monkeypatch.setenv("SPECTRACAD_MAX_MATERIAL_GB", "1")
    assert MeasuredBRDF.load(path).n_bands == 8


def test_external_storage_is_refused_without_reading_it(good, tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)  # reading it would block forever

    def edit(f):
        n = f["signals"].size
        del f["signals"]
        f.create_dataset("signals", shape=f["grid/theta_i"].shape, dtype="f4",
                         external=[(str(fifo), 0, n * 4)])

    with pytest.raises(SpectralError, match="external or virtual storage"):
        MeasuredBRDF.load(_edited(good, tmp_path, edit))


def test_a_fifo_or_directory_given_as_the_material_is_refused(tmp_path):
    fifo = tmp_path / "pipe.h5"
    os.mkfifo(fifo)
    for special in (fifo, tmp_path):
        with pytest.raises(SpectralError, match="not a regular file"):
            MeasuredBRDF.load(special)


def _finite_or_refused(path):
    try:
        brdf = MeasuredBRDF.load(path)
    except SpectralError as exc:
        assert str(path) in str(exc)
        return
    assert np.all(np.isfinite(brdf.table()))
    assert np.isfinite(brdf.calibration_scale) and brdf.calibration_scale > 0


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_damaged_bytes_are_refused_or_read_finite(good, tmp_path, data):
    """Flipped bytes and truncations anywhere in the file (fuzz)."""
    raw = bytearray(good.read_bytes())
    for _ in range(data.draw(st.integers(1, 8), label="flips")):
        at = data.draw(st.integers(0, len(raw) - 1), label="at")
        raw[at] = data.draw(st.integers(0, 255), label="byte")
    cut = data.draw(st.one_of(st.none(), st.integers(0, len(raw))), label="cut")
    path = tmp_path / "fuzz.h5"
    path.write_bytes(bytes(raw[:cut] if cut is not None else raw))
    _finite_or_refused(path)


def test_saving_is_atomic_and_refuses_a_full_disk(good, tmp_path, monkeypatch):
    brdf = MeasuredBRDF.load(good)
    out = tmp_path / "out.h5"
    brdf.save(out)
    before = out.read_bytes()
    import shutil

    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage",
                        lambda p: real(p)._replace(free=1000))  # a full disk, as the OS says it
    with pytest.raises(SpectralError, match="not enough free disk space"):
        brdf.with_signals(brdf.signals * 2).save(out)
    assert out.read_bytes() == before  # the previous file is untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.h5"]  # no temporary left


def test_saving_into_a_missing_folder_says_so(good, tmp_path):
    with pytest.raises(SpectralError, match="cannot write there"):
        MeasuredBRDF.load(good).save(tmp_path / "nowhere" / "m.h5")
