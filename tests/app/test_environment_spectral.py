"""Spectral environment EXRs through the pipeline: the split relights as the exact components, a
relight stays a relight, the absolute scale, the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import spectral
from app.cli import main
from app.core.pipeline import Pipeline
from app.core.settings import CameraSpec, LightSpec
from app.core.stages import floor_material
from cad.environment import latlong_directions
from spectral.core.colorimetry import cmfs
from spectral.io.environment_maps import write_exr_rgb
from spectral.io.images import write_spectral_exr
from spectral.io.spectral_environment import trapezoid_widths

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "resources" / "demo" / "demo_part.step"
DEMO_MATERIALS = {"grip": "matte-paint", "button": "glossy-plastic", "lens_ring": "metal",
                  "lens": "glossy-plastic"}
WL = spectral.WAVELENGTHS
#: the split's render against the exact components': float32 band images and relight rows,
#: summed over passes and groups, agree to a few ulps (the split itself is exact to 1e-7)
FLOAT_RTOL = 1e-5


def _sky_and_sun(h=16):
    """Two known components: a blue-ish sky above the horizon and a warm sun patch with its
    own pixels (both maps non-negative, each with pixels where it is alone)."""
    d = latlong_directions(h, 2 * h)
    sky = np.clip(d[..., 2], 0.0, None) * 0.5 + 0.05 * (d[..., 2] > 0)
    sun = np.exp(-(((d - np.array([0.3, -0.4, 0.87])) ** 2).sum(-1)) / 0.05) * 8.0
    sun[sun < 0.05] = 0.0
    sky[sun > 1.0] = 0.0  # the sun's core covers the sky: pure sun pixels
    spectra = np.stack([np.exp(-0.5 * ((WL - 460.0) / 60.0) ** 2) + 0.1,
                        np.exp(-0.5 * ((WL - 620.0) / 70.0) ** 2) + 0.2])
    return np.stack([sky, sun], axis=-1), spectra


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The spectral EXR of the two components, and the same light as exact components: an RGB
    file whose R, G channels are the maps (band-mean scaled, B = 0) and CSVs of the spectra."""
    tmp = tmp_path_factory.mktemp("specenv")
    maps, spectra = _sky_and_sun()
    dl = trapezoid_widths(WL)
    mean = spectra @ dl / dl.sum()
    spd = spectra / mean[:, None]
    exact = maps * mean
    rgb = np.concatenate([exact, np.zeros(exact.shape[:2] + (1,))], axis=-1).astype(np.float32)
    csvs = []
    for k, s in enumerate(spd):
        path = tmp / f"s{k}.csv"
        path.write_text("\n".join(f"{w!r},{v!r}" for w, v in zip(WL, s, strict=True)))
        csvs.append(str(path))
    ybar = cmfs(WL)[:, 1]
    return {"spectral": write_spectral_exr(tmp / "sky.exr", (maps @ spectra).astype(np.float32), WL),
            "rgb": write_exr_rgb(tmp / "exact.exr", rgb), "csv": csvs,
            "factors": spd @ ybar / ybar.sum()}  # each component's luminance per unit map value


@pytest.fixture(scope="module")
def demo():
    return Pipeline.from_file(DEMO, size=(48, 36), spp=4, material_map=DEMO_MATERIALS)


def test_split_renders_as_the_exact_components(demo, files):
    fit = demo.derive(lights=(LightSpec(kind="environment", file=str(files["spectral"]), group="env"),))
    frame = fit.render()
    assert set(frame.bands) == {"env:S0", "env:S1"} and fit.light_groups() == ["env:S0", "env:S1"]
    assert isinstance(fit.illuminant_of("env:S0"), spectral.SampledIlluminant)
    shares = spectral.rgb_basis_shares(WL)
    ref = demo.derive(
        lights=(LightSpec(kind="environment", file=str(files["rgb"]), group="env"),),
        group_illuminants={"env:R": files["csv"][0], "env:G": files["csv"][1]},
        group_scale={"env:R": files["factors"][0] / shares[0], "env:G": files["factors"][1] / shares[1],
                     "env:B": 0.0}).render()
    assert frame.XYZ.shape == ref.XYZ.shape and frame.XYZ[..., 1].max() > 0
    np.testing.assert_allclose(frame.XYZ, ref.XYZ, rtol=FLOAT_RTOL, atol=FLOAT_RTOL * ref.XYZ.max())


def test_changing_a_component_is_a_relight(demo, files):
    p = demo.derive(lights=(LightSpec(kind="environment", file=str(files["spectral"]), group="env"),))
    base = p.render().XYZ.copy()
    before = dict(p.counters)
    p.update(group_scale={"env:S1": 0.5})
    dimmer = p.render().XYZ.copy()
    p.update(group_illuminants={"env:S0": "D65"})
    other = p.render().XYZ
    assert (p.counters["raycast"], p.counters["shade"]) == (before["raycast"], before["shade"])
    assert dimmer[..., 1].sum() < base[..., 1].sum() and not np.allclose(other, dimmer)


def _white_plate(tmp_path) -> Path:
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.BRepTools import BRepTools

    path = tmp_path / "plate.brep"
    BRepTools.Write_s(BRepPrimAPI_MakeBox(100.0, 100.0, 2.0).Shape(), str(path))
    return path


def test_flat_spectrum_of_value_L_has_the_luminance_of_an_rgb_grey_L_and_the_colour_of_E(tmp_path):
    plate = _white_plate(tmp_path)
    base = Pipeline.from_file(plate, size=(9, 9), spp=2)
    spectral.register_material("test-specenv-white", floor_material(base.band_model(), 1.0))
    base.update(material="test-specenv-white", camera=CameraSpec(view="top"))
    L = 0.2
    flat = write_spectral_exr(tmp_path / "flat.exr", np.full((8, 16, WL.size), L, np.float32), WL)
    grey = write_exr_rgb(tmp_path / "grey.exr", np.full((8, 16, 3), L, np.float32))
    XYZ = {name: base.derive(lights=(LightSpec(kind="environment", file=str(f), group="env"),))
           .render().XYZ[4, 4] for name, f in (("flat", flat), ("grey", grey))}
    sun = (LightSpec("directional", (0.0, 0.0, -1.0), 1.0),)
    E, D65 = (base.derive(lights=sun, illuminant=ill).render().XYZ[4, 4] for ill in ("E", "D65"))
    # the same summed map shape, so the same directions and irradiance: the white's Y differs
    # only as its estimated reflectance does under E and D65 (a grey RGB map is D65)
    assert XYZ["flat"][1] / XYZ["grey"][1] == pytest.approx(E[1] / D65[1], rel=FLOAT_RTOL)
    xy = lambda v: np.asarray(v[:2], float) / float(np.sum(v))  # noqa: E731
    np.testing.assert_allclose(xy(XYZ["flat"]), xy(E), atol=1e-6)


def test_cli_renders_a_spectral_environment_and_switches_its_groups(tmp_path, files):
    out, js = tmp_path / "x.png", tmp_path / "x.json"
    code = main(["render", str(DEMO), "--environment", str(files["spectral"]), "--width", "32",
                 "--height", "24", "--spp", "2", "--group", "env:S1=0.5", "--out", str(out),
                 "--json", str(js)])
    assert code == 0 and out.stat().st_size > 0 and json.loads(js.read_text())
    assert main(["render", str(DEMO), "--environment", str(files["spectral"]), "--width", "32",
                 "--height", "24", "--group", "env:R=off", "--out", str(out)]) != 0
