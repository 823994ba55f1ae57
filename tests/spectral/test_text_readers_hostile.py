"""Spectrum text files (illuminants, band sets) from spreadsheets and from hostile users:
decimal commas, byte-order marks, special files, oversize and deeply nested documents."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spectral.core import text_io
from spectral.core.errors import SpectralError
from spectral.core.illuminants import read_spd_file
from spectral.core.spectra_io import read_multicolumn_csv

TABLE = [(380.0, 0.88), (500.0, 1.25), (780.0, 0.5)]


def _write(tmp_path, name, text, encoding="utf-8"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


@pytest.mark.parametrize("layout", ["semicolon", "tab", "comma", "space"])
def test_every_spreadsheet_layout_reads_the_same_values(tmp_path, layout):
    sep, decimal = {"semicolon": (";", ","), "tab": ("\t", ","), "comma": (",", "."),
                    "space": (" ", ".")}[layout]
    rows = [f"{w:g}{sep}{v:g}".replace(".", decimal) if decimal == "," else f"{w:g}{sep}{v:g}"
            for w, v in TABLE]
    path = _write(tmp_path, "spd.csv", "wavelength" + sep + "power\n" + "\n".join(rows) + "\n")
    wl, values = read_spd_file(path)
    assert np.array_equal(wl, [w for w, _ in TABLE])
    assert np.allclose(values, [v for _, v in TABLE])


def test_a_byte_order_mark_keeps_the_first_row(tmp_path):
    path = _write(tmp_path, "bom.csv", "380,0.88\n500,1.25\n780,0.5\n", encoding="utf-8-sig")
    wl, values = read_spd_file(path)
    assert wl[0] == 380.0 and values[0] == pytest.approx(0.88)


def test_decimal_commas_mixed_with_comma_separators_are_refused(tmp_path):
    path = _write(tmp_path, "mixed.csv", "380;0,88\n500;1,25,3\n")
    with pytest.raises(SpectralError, match="ambiguous"):
        read_multicolumn_csv(path)


@pytest.mark.parametrize("special", ["/dev/zero", "fifo", "directory"])
def test_special_files_are_refused_without_reading(tmp_path, special):
    path = {"/dev/zero": "/dev/zero", "fifo": tmp_path / "pipe.csv",
            "directory": tmp_path}[special]
    if special == "fifo":
        os.mkfifo(path)
    with pytest.raises(SpectralError, match="not a regular file"):
        read_spd_file(path)


def test_an_oversize_file_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(text_io, "MAX_TEXT_BYTES", 64)
    path = _write(tmp_path, "big.csv", "380,1\n" * 20)
    with pytest.raises(SpectralError, match="larger than"):
        read_spd_file(path)


@pytest.mark.parametrize("doc", ["[" * 100_000 + "]" * 100_000,
                                 json.dumps({"wavelengths": [[[1]]], "values": [2]}),
                                 json.dumps({"data": "x"}), "null", "{"])
def test_a_hostile_json_illuminant_is_one_line(tmp_path, doc):
    path = _write(tmp_path, "spd.json", doc)
    with pytest.raises(SpectralError) as info:
        read_spd_file(path)
    assert "spd.json" in str(info.value) and "\n" not in str(info.value)


def test_an_spdx_bomb_is_bounded(tmp_path):
    entities = "".join(f'<!ENTITY e{i} "{f"&e{i - 1};" * 10 if i else "x" * 10}">' for i in range(9))
    path = _write(tmp_path, "bomb.spdx", f'<?xml version="1.0"?><!DOCTYPE r [{entities}]><r>&e8;</r>')
    with pytest.raises(SpectralError):
        read_spd_file(path)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.text(alphabet=st.sampled_from("0123456789.,;\t -+eE#\nabc\ufeff"), max_size=200),
       suffix=st.sampled_from([".csv", ".json", ".spdx", ".txt"]))
def test_any_text_is_read_valid_or_refused(tmp_path, text, suffix):
    path = _write(tmp_path, "fuzz" + suffix, text)
    try:
        wl, values = read_spd_file(path)
    except SpectralError as exc:
        assert "\n" not in str(exc)
        return
    assert np.all(np.diff(wl) > 0) and np.all(np.isfinite(values)) and np.all(values >= 0)
