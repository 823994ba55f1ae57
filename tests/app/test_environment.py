"""Environment lighting through the pipeline: units, colour, glossy reflections, settings, CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import spectral
from app.core.pipeline import Pipeline
from app.core.settings import CameraSpec, LightSpec, RenderSettings
from app.core.stages import floor_material
from resources.environments import make_studio
from spectral.io.environment_maps import write_exr_rgb

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "resources" / "demo" / "demo_part.step"
STUDIO = ROOT / "resources" / "environments" / "studio.exr"
DEMO_MATERIALS = {"grip": "matte-paint", "button": "glossy-plastic", "lens_ring": "metal",
                  "lens": "glossy-plastic"}
#: passes of the constant-environment check and the agreement it must reach
FURNACE_PASSES, FURNACE_RTOL = 256, 0.01


def _white_plate(tmp_path) -> Path:
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.BRepTools import BRepTools

    path = tmp_path / "plate.brep"
    BRepTools.Write_s(BRepPrimAPI_MakeBox(100.0, 100.0, 2.0).Shape(), str(path))
    return path


def _plate_XYZ(plate, lights, spp) -> np.ndarray:
    p = Pipeline.from_file(plate, size=(9, 9), material="test-env-white", spp=spp)
    p.update(lights=lights, camera=CameraSpec(view="top"))
    return p.render().XYZ[4, 4].astype(np.float64)


def test_constant_grey_environment_equals_a_D65_light_of_irradiance_pi_L(tmp_path):
    """R = G = B = L everywhere: the upward white gets E = π L of D65 (the basis sum)."""
    plate = _white_plate(tmp_path)
    base = Pipeline.from_file(plate, size=(9, 9))
    spectral.register_material("test-env-white", floor_material(base.band_model(), 1.0))
    L = 0.2
    env = write_exr_rgb(tmp_path / "grey.exr", np.full((16, 32, 3), L, np.float32))
    got = _plate_XYZ(plate, ({"kind": "environment", "file": str(env)},), FURNACE_PASSES)
    ref = _plate_XYZ(plate, (LightSpec("directional", (0.0, 0.0, -1.0), np.pi * L),), 1)
    assert ref[1] == pytest.approx(100 * np.pi * L, rel=1e-3)  # Y = 100 · exposure · π L
    np.testing.assert_allclose(got, ref, rtol=FURNACE_RTOL)


@pytest.fixture(scope="module")
def studio():
    p = Pipeline.from_file(DEMO, size=(128, 96), spp=16, material_map=DEMO_MATERIALS)
    p.update(lights=(LightSpec(kind="environment", file=str(STUDIO), group="env"),))
    return p


def test_env_groups_are_light_groups_and_switching_is_a_relight(studio):
    frame = studio.render()
    assert set(frame.bands) == {"env:R", "env:G", "env:B"}
    assert studio.illuminant_of("env:G") == "mallett2019:G"
    before = dict(studio.counters)
    studio.update(group_scale={"env:R": 0.0})
    dimmer = studio.render()
    assert studio.counters["raycast"] == before["raycast"] and studio.counters["shade"] == before["shade"]
    assert dimmer.XYZ[..., 0].sum() < frame.XYZ[..., 0].sum()
    studio.update(group_scale={})


def test_glossy_metal_ring_shows_the_softbox(studio, tmp_path):
    """The ring's pixels are not uniform, and their highlights go with the softbox."""
    frame = studio.render()
    gb = studio.gbuffer()
    ring = gb.hit & (gb.part_id == gb.part_names.index("lens_ring"))
    Y = frame.XYZ[..., 1][ring]
    assert ring.sum() > 20
    assert Y.std() / Y.mean() > 0.3 and Y.max() > 2 * np.median(Y)
    rgb = make_studio.studio(64)
    # the generator's own panel mask on purpose: the softbox is painted out exactly where it is
    lit = make_studio._panel(*_az_el(64), *make_studio.PANELS[0][:4])
    no_softbox = write_exr_rgb(tmp_path / "dark.exr",
                               (rgb * (1 - lit[..., None]) + lit[..., None] * make_studio.WALL)
                               .astype(np.float32))
    dark = studio.derive(lights=(LightSpec(kind="environment", file=str(no_softbox)),)).render()
    bright = Y >= np.quantile(Y, 0.9)
    assert dark.XYZ[..., 1][ring][bright].mean() < 0.5 * Y[bright].mean()


def _az_el(h):
    from cad.environment import latlong_directions

    d = latlong_directions(h, 2 * h)
    return (np.degrees(np.arctan2(d[..., 1], d[..., 0])),
            np.degrees(np.arcsin(np.clip(d[..., 2], -1, 1))))


def test_environment_settings_parse_and_round_trip():
    s = RenderSettings().with_(lights=({"kind": "environment", "file": "studio.exr",
                                        "rotation_deg": 30, "intensity": 2.0},))
    spec = s.lights[0]
    assert (spec.group, spec.rotation_deg, spec.groups) == ("env", 30.0, ("env:R", "env:G", "env:B"))
    assert RenderSettings.from_json(s.to_json()) == s


@pytest.mark.parametrize("light, match", [
    ({"kind": "environment"}, "expected a file"),
    ({"kind": "environment", "file": "sky.png"}, "expected a file"),
    ({"kind": "environment", "file": "sky.hdr", "radius": 3}, "no radius"),
    ({"kind": "environment", "file": "sky.hdr", "group": "a:b"}, "prefix"),
    ({"kind": "directional", "file": "sky.hdr"}, "environment"),
])
def test_bad_environment_settings_are_refused(light, match):
    with pytest.raises(ValueError, match=match):
        RenderSettings().with_(lights=(light,))


def test_render_flags_add_the_environment():
    from app.cli import build_parser
    from app.cli.commands.render import settings_from_args

    parse = build_parser().parse_args
    s = settings_from_args(parse(["render", str(DEMO), "--environment", str(STUDIO),
                                  "--environment-rotation", "45"]))
    assert [spec.kind for spec in s.lights] == ["environment"] and s.lights[0].rotation_deg == 45.0
    s = settings_from_args(parse(["render", str(DEMO), "--light", "0,0,-1", "--environment", str(STUDIO)]))
    assert [spec.kind for spec in s.lights] == ["directional", "environment"]
