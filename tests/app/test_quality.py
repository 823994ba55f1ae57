"""Automatic "just enough" settings (app.quality): small views, tiny probes."""

from __future__ import annotations

import json

import pytest

from app import quality
from app.cli import main
from app.pipeline import Pipeline

SIZE = (128, 96)
PROBE = 64


@pytest.fixture(scope="module")
def demo_pipe(demo_path):
    return Pipeline.from_file(demo_path, size=SIZE, material="red-satin")


@pytest.fixture(scope="module")
def d65_choice(demo_pipe):
    return quality.choose(demo_pipe, 1.0, probe_width=PROBE)


def _rank(knob: str, value) -> int:
    return quality.KNOBS[knob].index(value)


def test_choice_is_a_candidate_and_meets_the_target(d65_choice):
    choice = d65_choice
    assert set(choice.changes) == set(quality.KNOBS)
    for knob, value in choice.changes.items():
        assert value in quality.KNOBS[knob]
    assert choice.combined_de <= 1.0
    assert len(choice.reasons) == len(quality.KNOBS) + 1  # knobs (wavelength step too), combined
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


@pytest.fixture(scope="module")
def fl11_pipe(demo_path):
    return Pipeline.from_file(demo_path, size=SIZE, material="red-satin", illuminant="FL11")


def test_the_wavelength_step_is_a_knob_it_applies(d65_choice, fl11_pipe):
    smooth = d65_choice
    spiky = quality.choose(fl11_pipe, 1.0, probe_width=PROBE)
    assert spiky.changes["wavelength_step"] <= quality.DEFAULT_STEP_NM
    assert smooth.changes["wavelength_step"] > spiky.changes["wavelength_step"]
    assert smooth.step_nm == smooth.changes["wavelength_step"]
    why_smooth, why_spiky = (next(r for r in c.reasons if r.startswith("wavelength_step"))
                             for c in (smooth, spiky))
    assert f"{smooth.step_nm:g} nm is enough for D65" in why_smooth
    assert f"FL11 needs {spiky.step_nm:g} nm" in why_spiky
    # the figures behind the reason: the coarser steps tried for FL11 were over budget
    budget = quality.SHARE * 1.0
    tried = spiky.figures["wavelength_step"]
    assert all(de > budget for step, (de, _) in tried.items() if step > spiky.step_nm)
    applied = spiky.apply(fl11_pipe.settings)
    assert applied.wavelength_step == spiky.step_nm
    assert Pipeline(fl11_pipe.scene, applied).wavelengths.size == round(400 / spiky.step_nm) + 1


def test_apply_takes_every_key_of_changes(demo_pipe, d65_choice):
    choice = d65_choice
    applied = choice.apply(demo_pipe.settings)
    assert {k: getattr(applied, k) for k in choice.changes} == choice.changes


def test_the_step_is_judged_by_relighting_only(demo_pipe):
    probe = quality._probe(demo_pipe, PROBE)
    probe.render()
    before = dict(probe.counters)
    errors = quality.step_errors(probe, quality._white(demo_pipe))
    assert set(errors) == set(quality.KNOBS["wavelength_step"][:-1])
    assert {k: probe.counters[k] - before[k] for k in ("tessellate", "raycast", "shade")} == {
        "tessellate": 0, "raycast": 0, "shade": 0}
    assert probe.settings.wavelength_step == demo_pipe.settings.wavelength_step  # set back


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
    assert report["wavelength_step_nm"] == report["quality"]["changes"]["wavelength_step"]
    out = capsys.readouterr().out
    assert "quality auto:" in out
    assert all(reason in out for reason in report["quality"]["reasons"])  # CLI and JSON agree
    assert set(report["quality"]["figures"]) == set(quality.KNOBS)
