"""Automatic "just enough" settings (app.core.quality): small views, tiny probes."""

from __future__ import annotations

import json

import pytest

import cad
import cad.lod
from app.cli import main
from app.core import quality, stages
from app.core.pipeline import Pipeline

SIZE = (128, 96)
PROBE = 64
#: the same renders through shared or fresh caches: equal but for float summation order
SAME_DE = 1e-9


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
    # a directional light only: the passes anti-alias, and a tiny target needs them all
    assert loose.changes["spp"] == 1
    assert tight.changes["spp"] == quality.CONVERGED_SPP["sharp"] > loose.changes["spp"]


def test_a_spiky_illuminant_needs_a_finer_grid(demo_pipe):
    white = quality.white_XYZ(demo_pipe)
    errors = {}
    for illum in ("D65", "FL11"):
        probe = quality.probe_pipeline(demo_pipe, PROBE, illuminant=illum)
        errors[illum] = quality.step_errors(probe, white)
    assert errors["FL11"][20.0] > 3 * errors["D65"][20.0]
    step, why = quality.step_reason(errors["FL11"], 0.3, "FL11")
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


def test_the_step_is_judged_by_relighting_only(demo_pipe, monkeypatch):
    probe = quality.probe_pipeline(demo_pipe, PROBE)
    probe.render()
    before, calls = dict(probe.counters), _count_calls(monkeypatch)
    errors = quality.step_errors(probe, quality.white_XYZ(demo_pipe))
    assert set(errors) == set(quality.KNOBS["wavelength_step"][:-1])
    assert calls == {"tessellate": 0, "raycast": 0, "shade": 0}  # in the derived probes too
    assert probe.counters == before
    assert probe.settings.wavelength_step == demo_pipe.settings.wavelength_step  # not changed


def _count_calls(monkeypatch) -> dict:
    """Count tessellations, ray casts and shadings from now on, in any pipeline."""
    calls = {"tessellate": 0, "raycast": 0, "shade": 0}
    for owner, attr, key in ((cad.lod, "tessellate_part", "tessellate"), (cad, "raycast", "raycast"),
                             (stages, "shade", "shade")):
        monkeypatch.setattr(owner, attr, _counting(getattr(owner, attr), calls, key))
    return calls


def _counting(real, calls: dict, key: str):
    def counted(*args, **kwargs):
        calls[key] += 1
        return real(*args, **kwargs)
    return counted


def _fresh_probe_render(pipe, width: int, **knobs):
    """A probe render the slow way: a new pipeline (own meshes, BVH and caches), knobs in
    probe pixels."""
    s = pipe.settings
    p = Pipeline(pipe.scene, s.with_(width=width, height=max(2, round(width * s.height / s.width)),
                                     **knobs))
    p.set_camera(pipe.camera())
    return p.render()


def _unshared_choice(pipe, target: float, width: int) -> tuple[dict, dict, float]:
    """(ΔE per knob and candidate, picks, combined ΔE) with nothing shared between probes: each
    pass count rendered apart against the converged render; each other knob's candidates at
    one pass against the converged render's first pass, every other knob converged."""
    scale = width / pipe.settings.width
    finest = quality.converged(pipe.settings)
    converged = {k: quality.knob_in_probe(k, v, scale) for k, v in finest.items()}
    refs = {"passes": _fresh_probe_render(pipe, width, **converged)}
    refs["one pass"] = _fresh_probe_render(pipe, width, **{**converged, "spp": 1})
    white, budget = quality.white_XYZ(pipe), quality.SHARE * target
    figures, picks = {}, {}
    for name, candidates in quality.KNOBS.items():
        figures[name], picks[name] = {}, finest[name]
        passes = quality.STAGE[name] == "passes"
        ref, one = (refs["passes"], {}) if passes else (refs["one pass"], {"spp": 1})
        for value in candidates[:candidates.index(finest[name])]:
            knob = {name: quality.knob_in_probe(name, value, scale)}
            frame = _fresh_probe_render(pipe, width, **{**converged, **one, **knob})
            figures[name][value] = quality.mean_de(frame.XYZ, frame.hit, ref.XYZ, ref.hit, white)
            if figures[name][value] <= budget:
                picks[name] = value
                break
    chosen = _fresh_probe_render(pipe, width, **{k: quality.knob_in_probe(k, v, scale)
                                                 for k, v in picks.items()})
    ref = refs["passes"]
    return _flat(figures), picks, quality.mean_de(chosen.XYZ, chosen.hit, ref.XYZ, ref.hit, white)


def _flat(figures: dict) -> dict:
    return {(k, c): v[0] if isinstance(v, tuple) else v for k, vs in figures.items() for c, v in vs.items()}


def _dE(choice) -> dict:
    """{(knob, candidate): ΔE} of a choice's figures."""
    return _flat(choice.figures)


@pytest.fixture(scope="module")
def bottle_pipe(data_dir):
    return Pipeline.from_file(data_dir / "cad" / "bottle.brep", size=SIZE, material="metal",
                              illuminant="A")


@pytest.mark.parametrize("scene, target", [("demo_pipe", 1.0), ("fl11_pipe", 1.0),
                                           ("bottle_pipe", 1.0), ("demo_pipe", 0.01)])
def test_shared_probes_measure_what_unshared_ones_do(request, scene, target):
    pipe = request.getfixturevalue(scene)
    choice = quality.choose(pipe, target, probe_width=PROBE, mesh_cache=quality.probe_mesh_cache())
    figures, picks, combined = _unshared_choice(pipe, target, PROBE)
    assert choice.changes == picks
    assert _dE(choice) == pytest.approx(figures, abs=SAME_DE)
    assert choice.combined_de == pytest.approx(combined, abs=SAME_DE)


def test_each_knob_is_judged_with_the_others_converged(demo_pipe, d65_choice):
    # the view's own knob values must not matter: every probe sets all knobs but the judged one
    coarse = Pipeline(demo_pipe.scene, demo_pipe.settings.with_(
        pixel_fraction=8.0, interpolation="nearest", wavelength_step=20.0, spp=4))
    choice = quality.choose(coarse, 1.0, probe_width=PROBE)
    assert choice.changes == d65_choice.changes
    assert _dE(choice) == pytest.approx(_dE(d65_choice), abs=SAME_DE)
    assert choice.combined_de == pytest.approx(d65_choice.combined_de, abs=SAME_DE)


def test_the_probe_scales_the_views_chord_error(demo_pipe):
    scale = PROBE / demo_pipe.settings.width
    assert quality.probe_pipeline(demo_pipe, PROBE).settings.pixel_fraction == pytest.approx(
        demo_pipe.settings.pixel_fraction * scale)
    assert quality.probe_pipeline(demo_pipe, PROBE, pixel_fraction=2.0).settings.pixel_fraction == (
        pytest.approx(2.0 * scale))


def test_probes_share_meshes_and_cast_only_new_geometry(demo_pipe, monkeypatch):
    cache = quality.probe_mesh_cache()
    monkeypatch.setattr(cad, "load", _no_reload)
    meshed, tracers = [], []
    real_part, real_tracer = cad.lod.tessellate_part, cad.Tracer
    monkeypatch.setattr(cad.lod, "tessellate_part",
                        lambda part, i, *a, **k: meshed.append((i, a[1])) or real_part(part, i, *a, **k))
    monkeypatch.setattr(cad, "Tracer",
                        lambda mesh, *a, **k: tracers.append(id(mesh)) or real_tracer(mesh, *a, **k))
    calls = _count_calls(monkeypatch)
    choice = quality.choose(demo_pipe, 0.01, probe_width=PROBE, mesh_cache=cache)
    n_geometry = 1 + len(choice.figures["pixel_fraction"])  # the converged probe + each candidate
    assert len(meshed) == len(set(meshed)) == cache.stats["tessellations"]  # each level once
    assert len(set(meshed)) <= n_geometry * len(demo_pipe.scene.part_names)
    assert len(tracers) == len(set(tracers)) <= n_geometry  # one BVH per mesh
    # ray casts: the converged probe's passes (the spp candidates are their means), one per
    # other mesh (interpolation and step probes reuse the first pass), and the chosen
    # render's passes after its first (its G-buffer is the chosen mesh's) unless it is the
    # converged render itself
    finest = quality.converged(demo_pipe.settings)
    converged = finest["spp"]
    new_passes = any(choice.changes[k] != finest[k] for k in ("pixel_fraction", "interpolation", "spp"))
    chosen_casts = choice.changes["spp"] - 1 if new_passes else 0
    assert calls["raycast"] == converged + len(tracers) - 1 + chosen_casts
    # shading: each pass, the one-pass reference, each geometry and interpolation candidate
    assert calls["shade"] <= (converged + 1 + n_geometry + len(choice.figures["interpolation"])
                              + choice.changes["spp"])
    again = quality.choose(demo_pipe, 0.01, probe_width=PROBE, mesh_cache=cache)
    assert cache.stats["tessellations"] == len(meshed)  # the second choice meshes nothing
    assert again.changes == choice.changes and _dE(again) == _dE(choice)


def test_spp_is_judged_from_one_accumulation(demo_pipe):
    passes = quality.converged_spp(demo_pipe.settings)
    probe = quality.probe_pipeline(demo_pipe, PROBE, spp=passes)
    white = quality.white_XYZ(demo_pipe)
    errors, ref = quality.spp_errors(probe, white)
    assert list(errors) == [k for k in quality.KNOBS["spp"] if k < passes]
    # every candidate is the mean of the first k passes: the ray casts are the converged
    # passes, once (rendering each candidate apart would cast sum(errors) more)
    assert probe.counters["raycast"] == passes
    assert ref.stats["passes"] == passes
    for k in (1, 4, max(errors)):  # what a render with k passes gives, exactly
        frame = _fresh_probe_render(demo_pipe, PROBE, spp=k, pixel_fraction=probe.settings.pixel_fraction)
        de = quality.mean_de(frame.XYZ, frame.hit, ref.XYZ, ref.hit, white)
        assert errors[k][0] == pytest.approx(de, abs=SAME_DE)
    # the ms are cumulative: what each count costs from the first pass
    assert [ms for _, ms in errors.values()] == sorted(ms for _, ms in errors.values())


def test_the_converged_passes_follow_the_lights(demo_pipe):
    from app.core import booths

    assert quality.converged_spp(demo_pipe.settings) == quality.CONVERGED_SPP["sharp"]
    booth = booths.apply_booth(demo_pipe.settings, "iso3664-p1", demo_pipe.scene.bounds)
    assert quality.converged_spp(booth) == quality.CONVERGED_SPP["sampled"]
    assert quality.converged(booth)["spp"] == quality.KNOBS["spp"][-1]
    off = booth.with_(lights=(*booth.lights.sources, *demo_pipe.settings.lights.sources),
                      group_scale={"D50": 0.0})  # the panel switched off: a directional light
    assert quality.converged_spp(off) == quality.CONVERGED_SPP["sharp"]


@pytest.fixture(scope="module")
def booth_pipe(demo_path):
    from app.core import booths

    p = Pipeline.from_file(demo_path, size=SIZE, material="red-satin")
    p.update(booths.apply_booth(p.settings, "iso3664-p1", p.scene.bounds))
    return p


def test_an_area_light_needs_more_passes_than_a_directional_one(booth_pipe, d65_choice):
    booth = quality.choose(booth_pipe, 1.0, probe_width=PROBE)
    assert booth.changes["spp"] > d65_choice.changes["spp"]
    assert booth.combined_de <= 1.0
    why = next(r for r in booth.reasons if r.startswith("spp = "))
    assert f"against {quality.CONVERGED_SPP['sampled']} passes" in why
    assert f"spp = {booth.changes['spp']}: the cheapest within ΔE 0.30" in why
    # the figures behind it: every cheaper count was over budget, the pick within it
    tried = booth.figures["spp"]
    assert list(tried)[-1] == booth.changes["spp"] and tried[booth.changes["spp"]][0] <= 0.3
    assert all(de > 0.3 for k, (de, _) in tried.items() if k < booth.changes["spp"])


def test_kept_knobs_are_not_chosen(demo_pipe):
    view = Pipeline(demo_pipe.scene, demo_pipe.settings.with_(spp=3))
    choice = quality.choose(view, 1.0, probe_width=PROBE, keep=("spp",))
    assert "spp" not in choice.changes and choice.figures["spp"] == {}
    assert "spp = 3: kept as set (not chosen)" in choice.reasons
    assert choice.apply(view.settings).spp == 3
    with pytest.raises(ValueError, match="unknown knobs"):
        quality.choose(view, 1.0, probe_width=PROBE, keep=("samples",))


def _no_reload(*args, **kwargs):
    raise AssertionError("a probe re-loaded the CAD file")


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
    assert report["settings"]["quality"]["spp"] == report["quality"]["changes"]["spp"]  # applied
    assert "spp = " in out


@pytest.mark.parametrize("flag, knob, value, section", [("--spp", "spp", 3, "quality"),
                                                         ("--wavelength-step", "wavelength_step", 1.0,
                                                          "spectral")])
def test_an_explicit_flag_wins_over_auto(tmp_path, demo_path, capsys, monkeypatch, flag, knob,
                                         value, section):
    monkeypatch.setattr(quality, "PROBE_WIDTH", PROBE)
    js = tmp_path / "r.json"
    code = main(["render", str(demo_path), "--out", str(tmp_path / "a.png"), "--width", "96",
                 "--height", "72", "--quality", "auto", "--target-de", "1.0", flag, f"{value:g}",
                 "--json", str(js)])
    assert code == 0
    report = json.loads(js.read_text())
    assert report["settings"][section][knob] == value  # 3 passes: no candidate of auto's
    assert knob not in report["quality"]["changes"]
    assert f"{knob} = {value}: kept as set (not chosen)" in capsys.readouterr().out
    others = set(quality.KNOBS) - {knob}
    assert set(report["quality"]["changes"]) == others  # the other knobs are still chosen


def test_probes_leave_out_switched_off_groups_and_render_the_same(demo_pipe):
    from app.core import booths

    s = booths.apply_booth(demo_pipe.settings, "textile", demo_pipe.scene.bounds).with_(spp=4)
    view = Pipeline(demo_pipe.scene, s)
    lean = quality.probe_pipeline(view, PROBE)
    full = quality.probe_pipeline(view, PROBE, lights=s.lights.sources)
    assert [spec.group for spec in lean.settings.lights] == ["D65"]  # the one tube on
    assert len(full.settings.lights) == len(booths.BOOTHS["textile"].groups)
    a, b = lean.render(), full.render()
    assert (a.hit == b.hit).all()
    assert a.XYZ == pytest.approx(b.XYZ, abs=1e-4)  # off groups add nothing
    dark = s.with_(group_scale={g: 0.0 for g in booths.BOOTHS["textile"].groups})
    assert quality.lit_sources(dark) == dark.lights.sources  # all off: all kept
