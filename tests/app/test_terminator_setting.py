"""The ``quality.terminator`` knob: schema, CLI flag and the product pipeline (issue 15.2).

Through the product: a BRep sphere tessellated coarsely by the pipeline (chord error 4 px),
a Lambertian grey material, a directional light at 90° to the view; the frame's XYZ against
the analytic sphere's (Y = 100 ρ cos θi at each pixel centre), ΔE00 in the terminator band.
"""

from __future__ import annotations

import numpy as np
import pytest

import spectral
from app.core.pipeline import Pipeline
from app.core.settings import CameraSpec, LightSpec, RenderSettings, SettingsError
from app.core.stages import floor_material
from bench.accuracy import terminator as T
from spectral import colorimetry

ALBEDO = 0.8
SIZE = (160, 160)
#: coarse on purpose: a few hundred triangles on the sphere, where the terminator shows most
PIXEL_FRACTION = 4.0
BAND_P95, BAND_MAX = 1.0, 5.0
#: the product's own floor on a flat grey (band model + Wiener), away from the terminator
FLOOR_P95 = 1.0


def test_the_knob_defaults_on_and_is_validated():
    s = RenderSettings()
    assert s.terminator is True and s.quality.terminator is True
    assert s.with_(terminator=False).quality.terminator is False
    with pytest.raises(SettingsError, match=r"quality\.terminator: expected true or false"):
        s.with_(terminator="off")
    back = RenderSettings.from_json(s.with_(terminator=False).to_json())
    assert back.terminator is False


def test_the_cli_flag_reaches_the_settings():
    import argparse

    from app.cli.commands import render

    ap = argparse.ArgumentParser()
    render.register(ap.add_subparsers())
    for flag, want in (("--no-terminator", False), ("--terminator", True)):
        args = ap.parse_args(["render", "part.step", flag])
        assert render.settings_from_args(args).terminator is want
    assert render.settings_from_args(ap.parse_args(["render", "part.step"])).terminator is True


def _sphere_file(tmp_path) -> str:
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeSphere
    from OCP.BRepTools import BRepTools
    from OCP.gp import gp_Pnt

    path = tmp_path / "sphere.brep"
    BRepTools.Write_s(BRepPrimAPI_MakeSphere(gp_Pnt(0.0, 0.0, 0.0), T.RADIUS).Shape(), str(path))
    return str(path)


@pytest.fixture(scope="module")
def pipe(tmp_path_factory):
    path = _sphere_file(tmp_path_factory.mktemp("terminator"))
    base = Pipeline.from_file(path, size=SIZE)
    spectral.register_material("terminator-grey", floor_material(base.band_model(), ALBEDO))
    cam = T.view(SIZE[0])
    p = Pipeline.from_file(path, size=SIZE, material="terminator-grey", illuminant="D65")
    p.update(pixel_fraction=PIXEL_FRACTION,
             lights=(LightSpec(kind="directional", vector=tuple(T.LIGHT.direction)),),
             camera=CameraSpec(view="custom", eye=cam.eye, target=cam.target, up=cam.up,
                               fov_deg=cam.fov_deg))
    return p


def _band_delta_E(p) -> tuple[np.ndarray, np.ndarray]:
    frame = p.render()
    hit_a, cos_a = T.analytic_cos(p.camera())
    white = colorimetry.illuminant_white_XYZ(spectral.illuminant("D65"))
    truth = ALBEDO * np.clip(cos_a, 0, None)[..., None] * white
    both = frame.hit & hit_a
    d = colorimetry.delta_E00_XYZ(frame.XYZ[both].astype(float), truth[both], white)
    return d, np.abs(cos_a[both]) < T.BAND_COS


def test_the_pipeline_renders_the_terminator_of_the_smooth_sphere(pipe):
    pipe.update(terminator=True)
    d, band = _band_delta_E(pipe)
    assert pipe.gbuffer().stats["terminator"] is True
    assert pipe._last_mesh.n_triangles < 2000  # coarse, as meant
    assert np.percentile(d[band], 95) <= BAND_P95 and d[band].max() <= BAND_MAX
    assert np.percentile(d[~band], 95) <= FLOOR_P95


def test_switched_off_the_flat_triangles_blacken_it(pipe):
    raycasts = pipe.counters["raycast"]
    pipe.update(terminator=False)
    d, band = _band_delta_E(pipe)
    assert pipe.counters["raycast"] == raycasts + 1  # the knob invalidates the ray cast
    assert pipe.gbuffer().stats["terminator"] is False
    assert d[band].max() > BAND_MAX
    pipe.update(terminator=True)
