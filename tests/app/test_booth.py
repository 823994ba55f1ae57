"""Light booth: area lights in light groups, passes, the floor, and the relight promise (issue 12)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import spectral
from app.core import booths
from app.core.pipeline import Pipeline
from app.core.settings import CameraSpec, RenderSettings
from app.core.stages import FLOOR, floor_material

DEMO = Path(__file__).resolve().parents[2] / "resources" / "demo" / "demo_part.step"
SIZE = (96, 72)
#: the area lights' QMC estimate at the plate after this many passes (1 sample each)
LUX_PASSES, LUX_RTOL = 64, 0.02
#: the walls' bounce at the plate's centre, relative to the diffuser's light (7 % at 256
#: passes × 4 points, 9 % at the test's 64 × 1)
WALL_LUX_GAIN = (0.03, 0.12)


@pytest.fixture(scope="module")
def textile():
    p = Pipeline.from_file(DEMO, size=SIZE, spp=4)
    p.update(booths.apply_booth(p.settings, "textile", p.scene.bounds))
    p.update(booths.switch_groups(p.settings, {g: "on" for g in booths.BOOTHS["textile"].groups}))
    p.render()
    return p


def test_groups_decompose_exactly_and_switching_is_a_relight(textile):
    p = textile
    groups = list(booths.BOOTHS["textile"].groups)
    together = p.render().XYZ.astype(np.float64)
    before = dict(p.counters)
    parts = []
    for g in groups:
        p.update(booths.switch_groups(p.settings, {h: "on" if h == g else "off" for h in groups}))
        parts.append(p.render().XYZ.astype(np.float64))
    assert p.counters["raycast"] == before["raycast"] and p.counters["shade"] == before["shade"]
    assert p.counters["relight"] == before["relight"] + len(groups)
    np.testing.assert_allclose(sum(parts), together, rtol=1e-5, atol=1e-4 * together.max())
    assert all(part.max() > 0 for part in parts)  # every tube lights the part


def test_a_group_switched_off_gives_no_light(textile):
    p = textile
    groups = list(booths.BOOTHS["textile"].groups)
    p.update(booths.switch_groups(p.settings, {g: "off" for g in groups}))
    assert not p.render().XYZ.any()


def _white_plate(tmp_path) -> Path:
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.BRepTools import BRepTools

    path = tmp_path / "plate.brep"
    BRepTools.Write_s(BRepPrimAPI_MakeBox(100.0, 100.0, 2.0).Shape(), str(path))
    return path


def _lux_at_plate_centre(plate, name: str, **scene) -> float:
    p = Pipeline.from_file(plate, size=(33, 33), material="test-white", spp=LUX_PASSES)
    p.update(booths.apply_booth(p.settings, name, p.scene.bounds).with_(camera=CameraSpec(view="top"),
                                                                          **scene))
    p.render()
    Y = p.probe(16, 16)["XYZ"][1]
    return Y / (100 * p.settings.exposure) * booths.REFERENCE_LUX


@pytest.fixture(scope="module")
def white_plate(tmp_path_factory):
    plate = _white_plate(tmp_path_factory.mktemp("plate"))
    base = Pipeline.from_file(plate, size=(33, 33))
    spectral.register_material("test-white", floor_material(base.band_model(), 1.0))
    return plate


@pytest.mark.parametrize("name", ["iso3664-p1", "iso3664-p2"])
def test_booth_illuminance_at_the_sample_is_as_stated(name, white_plate):
    """A white Lambertian plate under the booth: its Y gives the stated lux at its centre."""
    lux = _lux_at_plate_centre(white_plate, name, floor=False)
    _, stated = booths.BOOTHS[name].groups["D50"]
    assert lux == pytest.approx(stated, rel=LUX_RTOL)


def test_stated_lux_is_the_diffusers_the_walls_add_to_it(white_plate):
    """The preset's lux is the diffuser's direct light: the floor's bounce lights lie below an
    upward sample's horizon (exactly nothing), the walls' bounce adds a few per cent."""
    _, stated = booths.BOOTHS["iso3664-p1"].groups["D50"]
    direct = _lux_at_plate_centre(white_plate, "iso3664-p1", floor=True)
    assert _lux_at_plate_centre(white_plate, "iso3664-p1", floor=True, bounce=True) == direct
    assert direct == pytest.approx(stated, rel=LUX_RTOL)
    walls = _lux_at_plate_centre(white_plate, "iso3664-p1", floor=True, walls=True, bounce=True)
    assert WALL_LUX_GAIN[0] < walls / direct - 1 < WALL_LUX_GAIN[1]


def test_rect_irradiance_factor_limits():
    # a huge diffuser close by: a hemisphere of radiance L gives E = π L
    assert booths.rect_irradiance_factor(1e6, 1e6, 1.0) == pytest.approx(np.pi, rel=1e-4)
    # far away: E = L A / h²
    assert booths.rect_irradiance_factor(1.0, 2.0, 1000.0) == pytest.approx(2.0 / 1e6, rel=1e-4)


def test_floor_catches_the_part_shadow():
    p = Pipeline.from_file(DEMO, size=SIZE)
    p.update(floor=True, camera=CameraSpec(view="front", fov_deg=40.0),
             lights=({"kind": "directional", "vector": (0.3, 0.2, -1.0)},))
    frame = p.render()
    gb = p.gbuffer()
    on_floor = gb.part_id == gb.part_names.index(FLOOR)
    assert on_floor.any() and (gb.visibility[0][on_floor] == 0).any()  # a contact shadow
    assert (gb.visibility[0][on_floor] == 1).any()
    assert frame.XYZ[on_floor].max() > 0


def test_passes_antialias_the_edges():
    one = Pipeline.from_file(DEMO, size=SIZE).render()
    many = Pipeline.from_file(DEMO, size=SIZE, spp=16).render()
    assert (many.hit | one.hit).sum() == many.hit.sum()  # every pass-0 pixel stays covered
    edge = many.hit & ~one.hit
    assert edge.any() and (many.XYZ[edge][:, 1] > 0).any()
    inside = one.hit & many.hit
    ratio = np.median(many.XYZ[inside][:, 1] / np.maximum(one.XYZ[inside][:, 1], 1e-9))
    assert ratio == pytest.approx(1.0, abs=0.05)  # jitter moves samples, not the exposure


def test_booth_settings_round_trip():
    p = Pipeline.from_file(DEMO, size=SIZE)
    s = booths.switch_groups(booths.apply_booth(p.settings, "textile", p.scene.bounds), {"TL84": "on"})
    again = RenderSettings.from_json(s.to_json())
    assert again == s
    assert {spec.kind for spec in again.lights} == {"rect"} and again.lights.scale_of("TL84") == 1.0


def test_unknown_booth_and_group_are_refused():
    p = Pipeline.from_file(DEMO, size=SIZE)
    with pytest.raises(ValueError, match="known: iso3664-p1"):
        booths.apply_booth(p.settings, "nope", p.scene.bounds)
    s = booths.apply_booth(p.settings, "textile", p.scene.bounds)
    with pytest.raises(ValueError, match="no light group 'UV'"):
        booths.switch_groups(s, {"UV": "on"})
    with pytest.raises(ValueError, match="on, off or a factor"):
        booths.switch_groups(s, {"A": "bright"})


def test_progressive_passes_continue_and_end_where_one_render_ends():
    direct = Pipeline.from_file(DEMO, size=SIZE, spp=8).render()
    p = Pipeline.from_file(DEMO, size=SIZE, spp=8)
    first = p.render(passes=2)
    assert first.stats["passes"] == 2 and p.counters["raycast"] == 2
    p.set_illuminant("A")  # a relight at any pass: the passes done are kept
    relit = p.render(passes=2)
    assert p.counters["raycast"] == 2 and relit.stats["passes"] == 2
    assert not np.array_equal(relit.XYZ, first.XYZ)
    p.set_illuminant("D65")
    final = p.render()
    assert final.stats["passes"] == 8 and p.counters["raycast"] == 8  # continued, not restarted
    np.testing.assert_array_equal(final.XYZ, direct.XYZ)
    np.testing.assert_array_equal(final.srgb, direct.srgb)


def test_render_service_shows_the_image_refining_step_by_step():
    from app.core.render_service import RenderService, pass_steps

    assert pass_steps(1) == [1] and pass_steps(8) == [1, 2, 4, 8] and pass_steps(6) == [1, 2, 4, 6]
    results, errors = [], []
    svc = RenderService(Pipeline.from_settings, lambda r, f: results.append((r, f)),
                        lambda r, e: errors.append(e), synchronous=True)
    try:
        settings = RenderSettings(part=str(DEMO), width=SIZE[0], height=SIZE[1], spp=4)
        svc.submit(settings, progressive=True)
        assert not errors
        assert [(r.scale, f.stats["passes"], r.final) for r, f in results] == [
            (0.25, 1, False), (1.0, 1, False), (1.0, 2, False), (1.0, 4, True)]
        results.clear()
        svc.submit(settings.with_(illuminant="A"))  # a relight of a finished view: one frame
        assert [(f.stats["passes"], r.final) for r, f in results] == [(4, True)]
    finally:
        svc.close()


def test_cli_booth_and_group_switches(tmp_path, capsys):
    import json

    from app.cli import main

    out, report = tmp_path / "x.png", tmp_path / "run.json"
    argv = ["render", str(DEMO), "--width", "64", "--height", "48", "--booth", "textile",
            "--group", "TL84=on,D65=off", "--spp", "2", "--out", str(out), "--json", str(report)]
    assert main(argv) == 0 and out.exists()
    s = json.loads(report.read_text())["settings"]
    assert s["lights"]["group_scale"]["TL84"] == 1.0 and s["lights"]["group_scale"]["D65"] == 0.0
    assert s["scene"]["floor"] and s["quality"]["spp"] == 2
    assert main([*argv[:-4], "--group", "UV=on", "--out", str(out)]) == 2
    assert "no light group 'UV'" in capsys.readouterr().err
