"""Automatic "just enough" settings (app.quality): small views, tiny probes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app import quality
from app.cli import main
from app.pipeline import Pipeline

SIZE = (128, 96)
PROBE = 64


@pytest.fixture(scope="module")
def demo_pipe(demo_path):
    return Pipeline.from_file(demo_path, size=SIZE, material="red-satin")


def _rank(knob: str, value) -> int:
    return quality.KNOBS[knob].index(value)


def test_choice_is_a_candidate_and_meets_the_target(demo_pipe):
    choice = quality.choose(demo_pipe, 1.0, probe_width=PROBE)
    assert set(choice.changes) == set(quality.KNOBS)
    for knob, value in choice.changes.items():
        assert value in quality.KNOBS[knob]
    assert choice.combined_de <= 1.0
    assert len(choice.reasons) == len(quality.KNOBS) + 2  # knobs, wavelength, combined
    assert all(k in choice.report() for k in quality.KNOBS)


def test_a_tighter_target_never_picks_cheaper_settings(demo_pipe):
    loose = quality.choose(demo_pipe, 20.0, probe_width=PROBE)
    tight = quality.choose(demo_pipe, 0.01, probe_width=PROBE)
    for knob in quality.KNOBS:
        assert _rank(knob, tight.changes[knob]) >= _rank(knob, loose.changes[knob])
    # the loosest target takes the cheapest candidate of every knob
    assert all(_rank(k, v) == 0 for k, v in loose.changes.items())


def test_a_spiky_illuminant_needs_a_finer_grid(demo_pipe):
    white = quality._white(demo_pipe)
    errors = {}
    for illum in ("D65", "FL11"):
        probe = quality._probe(demo_pipe, PROBE, illuminant=illum)
        errors[illum] = quality.step_errors(probe, white)
    assert errors["FL11"][20.0] > 3 * errors["D65"][20.0]
    step, why = quality._step_reason(errors["FL11"], 0.3, "FL11")
    assert step <= 5.0 and "FL11" in why


def test_resampled_band_matrix_keeps_the_signal_of_a_flat_spectrum(demo_pipe):
    H5, wl5 = demo_pipe.band_model().H, demo_pipe.wavelengths
    wl1 = np.arange(380.0, 781.0, 1.0)
    H1 = quality._resampled_H(H5, wl5, wl1)
    np.testing.assert_allclose(H1.sum(axis=1), H5.sum(axis=1), rtol=0.02)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_bad_target_is_refused(demo_pipe, bad):
    with pytest.raises(ValueError, match="target-de"):
        quality.choose(demo_pipe, bad, probe_width=PROBE)


def test_render_quality_auto_reports_its_choice(tmp_path, demo_path, capsys, monkeypatch):
    monkeypatch.setattr(quality, "PROBE_WIDTH", PROBE)
    js = tmp_path / "r.json"
    code = main(["render", str(demo_path), "--out", str(tmp_path / "a.png"), "--width", "96",
                 "--height", "72", "--quality", "auto", "--target-de", "1.0", "--json", str(js)])
    assert code == 0
    report = json.loads(js.read_text())
    assert set(report["quality"]["changes"]) == set(quality.KNOBS)
    assert "quality auto:" in capsys.readouterr().out
