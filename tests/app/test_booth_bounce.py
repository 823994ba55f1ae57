"""One bounce off the booth's floor and walls in the pipeline: still a relight, exactly (issue 12)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.core import booths
from app.core.pipeline import Pipeline
from app.core.settings import RenderSettings, SettingsError
from app.core.stages import FLOOR, WALL

DEMO = Path(__file__).resolve().parents[2] / "resources" / "demo" / "demo_part.step"
SIZE, SPP = (64, 40), 2
GROUPS = list(booths.BOOTHS["textile"].groups)
#: float32 images relit in another order: the same sums to a few ulps
RELIGHT_RTOL = 1e-5


def booth(**changes) -> Pipeline:
    p = Pipeline.from_file(DEMO, size=SIZE, spp=SPP)
    s = booths.apply_booth(p.settings, "textile", p.scene.bounds)
    p.update(booths.switch_groups(s, {g: "on" for g in GROUPS}).with_(**changes))
    return p


@pytest.fixture(scope="module")
def lit():
    p = booth(bounce=True, walls=True)
    p.render()
    return p


def test_bounce_lights_join_their_groups(lit):
    gb = lit.gbuffer()
    assert gb.light_groups == (*GROUPS, *GROUPS)  # the diffuser's samples, then one bounce point each
    assert {FLOOR, WALL} <= set(gb.part_names)
    frame = lit.render()
    assert all(np.isfinite(b).all() for b in frame.bands.values()) and np.isfinite(frame.XYZ).all()


def test_switching_and_changing_a_group_stays_an_exact_relight(lit):
    p = lit
    before = dict(p.counters)
    p.update(booths.switch_groups(p.settings, {"TL84": "off"}).with_(
        group_illuminants={**p.settings.group_illuminants, "D65": "D50"}))
    relit = p.render().XYZ.astype(np.float64)
    assert p.counters["raycast"] == before["raycast"] and p.counters["shade"] == before["shade"]
    at_once = Pipeline.from_file(DEMO, size=SIZE)
    at_once.update(p.settings)
    np.testing.assert_allclose(at_once.render().XYZ, relit, rtol=RELIGHT_RTOL,
                               atol=RELIGHT_RTOL * relit.max())
    assert at_once.counters["raycast"] == SPP  # a render of its own, not a cached one


def test_groups_with_their_bounce_sum_to_all_of_them(lit):
    p = lit
    p.update(booths.switch_groups(p.settings, {g: "on" for g in GROUPS}))
    together = p.render().XYZ.astype(np.float64)
    casts = p.counters["raycast"]
    parts = []
    for g in GROUPS:
        p.update(booths.switch_groups(p.settings, {h: "on" if h == g else "off" for h in GROUPS}))
        parts.append(p.render().XYZ.astype(np.float64))
    assert p.counters["raycast"] == casts
    np.testing.assert_allclose(sum(parts), together, rtol=RELIGHT_RTOL, atol=RELIGHT_RTOL * together.max())


def test_the_floor_lights_the_part_and_never_itself():
    off, on = booth(bounce=False), booth(bounce=True)
    f_off, f_on = off.render(), on.render()
    gb = on.gbuffer()
    floor = gb.hit & (gb.part_id == gb.part_names.index(FLOOR))
    part = gb.hit & ~floor
    np.testing.assert_array_equal(f_on.XYZ[floor], f_off.XYZ[floor])  # no walls: nothing lights it
    gain = f_on.XYZ[part][:, 1] - f_off.XYZ[part][:, 1]
    assert np.all(gain >= 0)
    sides = part & (np.abs(gb.shading_normal[..., 2]) < 0.3)  # the part's flanks face the floor
    assert sides.sum() > 30 and np.mean(f_on.XYZ[sides][:, 1] > f_off.XYZ[sides][:, 1]) > 0.5


def test_walls_light_the_floor():
    plain, walled = booth(bounce=False, walls=True), booth(bounce=True, walls=True)
    a, b = plain.render(), walled.render()
    gb = walled.gbuffer()
    floor = gb.hit & (gb.part_id == gb.part_names.index(FLOOR))
    assert floor.sum() > 100 and np.all(b.XYZ[floor][:, 1] >= a.XYZ[floor][:, 1])
    assert np.median(b.XYZ[floor][:, 1] / np.maximum(a.XYZ[floor][:, 1], 1e-9)) > 1.02


def test_bounce_settings_re_cast_and_need_the_floor():
    p = booth(bounce=False)
    p.render()
    n = p.counters["raycast"]
    p.update(bounce=True)
    with_bounce = p.render().XYZ.copy()
    assert p.counters["raycast"] == n + SPP
    p.update(floor_albedo=0.3)  # the bounce lights carry the albedo: a ray cast
    darker = p.render().XYZ
    assert p.counters["raycast"] == n + 2 * SPP
    fresh = booth(bounce=True, floor_albedo=0.3)
    np.testing.assert_array_equal(fresh.render().XYZ, darker)
    assert darker[..., 1].sum() < with_bounce[..., 1].sum()
    p.update(bounce_samples=3)
    assert len(p.gbuffer().light_groups) == len(GROUPS) * 4
    no_floor = booth(floor=False, bounce=True, walls=True)  # walls and bounce need the floor
    assert no_floor.gbuffer().part_names == no_floor.scene.part_names
    assert len(no_floor.gbuffer().light_groups) == len(GROUPS)


def test_bounce_settings_round_trip_and_check_their_ranges():
    s = RenderSettings(walls=True, bounce=True, bounce_samples=4)
    assert RenderSettings.from_json(s.to_json()) == s
    assert s.scene.walls and s.bounce and s.scene.bounce_samples == 4
    assert not RenderSettings().bounce and not RenderSettings().walls  # older files: as before
    for bad in ({"bounce_samples": 0}, {"bounce_samples": 65}, {"walls": "yes"}, {"bounce": 1}):
        with pytest.raises(SettingsError, match="scene"):
            RenderSettings(**bad)


def test_cli_flags_reach_the_settings(tmp_path):
    import json

    from app.cli import main

    out, report = tmp_path / "x.png", tmp_path / "run.json"
    common = ["render", str(DEMO), "--width", "32", "--height", "24", "--spp", "1", "--out", str(out),
              "--json", str(report)]
    assert main([*common, "--booth", "textile", "--walls", "--bounce", "--bounce-samples", "2"]) == 0
    scene = json.loads(report.read_text())["settings"]["scene"]
    assert scene["floor"] and scene["walls"] and scene["bounce"] and scene["bounce_samples"] == 2
    assert main([*common, "--floor", "--bounce"]) == 0  # without a booth: the default light
    scene = json.loads(report.read_text())["settings"]["scene"]
    assert scene["floor"] and scene["bounce"] and not scene["walls"]
