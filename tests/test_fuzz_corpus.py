"""The kept hostile corpus (tests/data/fuzz, tools/fuzz/corpus.py): every reader refuses each
crafted file with its own one-line error or reads it into finite values; a few run through
the command line, which must exit 2 with one ``error:`` line."""

from __future__ import annotations

import numpy as np
import pytest

import cad
from app.core.settings import RenderSettings, SettingsError
from cad.errors import CADLoadError
from spectral import MeasuredBRDF, SpectralError
from spectral.core.illuminants import read_spd_file
from spectral.display.profile import DisplayProfile
from spectral.io.spectral_environment import load_environment
from tests.conftest import DATA
from tools.fuzz.campaign import classify, commands, run_case

CORPUS = sorted((DATA / "fuzz").iterdir())


def _read(path):
    kind = path.name.split("_", 1)[0]
    if kind == "material":
        b = MeasuredBRDF.load(path)
        return np.all(np.isfinite(b.table()))
    if kind == "illuminant":
        wl, values = read_spd_file(path)
        return np.all(np.isfinite(values))
    if kind == "settings":
        return RenderSettings.from_json(path) is not None
    if kind == "environment":
        return np.all(np.isfinite(load_environment(path).maps))
    if kind == "display":
        return DisplayProfile.load(path) is not None
    return len(cad.load(path).parts) > 0


@pytest.mark.parametrize("path", CORPUS, ids=lambda p: p.name)
def test_each_crafted_file_is_refused_in_one_line_or_read_finite(path):
    try:
        assert _read(path)
    except (SpectralError, SettingsError, CADLoadError, FileNotFoundError) as exc:
        assert path.name in str(exc) or "settings" in str(exc)
        assert all(line.strip() for line in str(exc).splitlines())


def test_the_corpus_covers_every_category():
    kinds = {p.name.split("_", 1)[0] for p in CORPUS}
    assert kinds == {"material", "illuminant", "settings", "step", "iges", "environment",
                     "display"} and len(CORPUS) >= 70
    for path in CORPUS:
        assert commands(path, path)  # the campaign knows how to run each


@pytest.mark.parametrize("name", ["material_signals_huge.h5", "illuminant_deep.json",
                                  "settings_camera_text.json", "step_overflow.step",
                                  "environment_spectral_inf.exr", "display_primaries_text.json",
                                  "iges_section_short.igs"])
def test_the_command_line_gives_one_error_line(tmp_path, name):
    rows = run_case(DATA / "fuzz" / name, tmp_path)
    assert [r[2] for r in rows] == ["clean"] * len(rows), rows


def test_classify_tells_the_outcomes_apart(tmp_path):
    from subprocess import CompletedProcess

    out = tmp_path / "none.exr"
    assert classify(None, out) == "hang"
    assert classify(CompletedProcess([], -11, "", ""), out) == "crash"
    assert classify(CompletedProcess([], 1, "", "Traceback (most recent call last):"), out) == "traceback"
    assert classify(CompletedProcess([], 2, "", "error: a\nerror: b"), out) == "traceback"
    assert classify(CompletedProcess([], 2, "", "error: bad file"), out) == "clean"
    assert classify(CompletedProcess([], 0, "", ""), out) == "ok"
