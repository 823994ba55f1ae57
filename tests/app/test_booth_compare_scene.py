"""The booth comparison's Mitsuba scene as plain data: geometry, orientation, radiance scale.

No Mitsuba needed: :mod:`bench.accuracy.booth_scene` builds its scene dict without it.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import spectral
from app.core import booths
from bench.accuracy import booth_compare
from bench.accuracy import booth_scene as bc
from cad.floor import floor_square, with_floor
from spectral import colorimetry

BOUNDS = ((-10.0, -20.0, 0.0), (30.0, 20.0, 25.0))
#: the emitter spectrum sits on the 5 nm grid, the scale on a 1 nm grid
SCALE_RTOL = 2e-3


def _apply(M, p):
    return (M @ np.append(p, 1.0))[:3]


def test_rect_to_world_maps_the_unit_rectangle_onto_ours():
    c, u, v = np.array([1.0, 2.0, 3.0]), np.array([0.0, 4.0, 0.0]), np.array([6.0, 0.0, 0.0])
    M = bc.rect_to_world(c, u, v)
    for s, t in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        np.testing.assert_allclose(_apply(M, (s, t, 0.0)), c + s / 2 * u + t / 2 * v)
    n = np.linalg.solve(M[:3, :3].T, [0.0, 0.0, 1.0])  # normals transform by M^-T
    np.testing.assert_allclose(n / np.linalg.norm(n), np.cross(u, v) / np.linalg.norm(np.cross(u, v)))


def test_booth_lights_tile_the_diffuser_facing_down():
    centre, u, v, _ = booths.diffuser(BOUNDS)
    lights = bc.booth_lights(BOUNDS)
    assert [spec.group for spec in lights] == list(bc.GROUPS)
    area = sum(np.linalg.norm(np.cross(spec.u, spec.v)) for spec in lights)
    assert area == pytest.approx(np.linalg.norm(np.cross(u, v)))
    assert np.mean([spec.vector for spec in lights], axis=0) == pytest.approx(centre)
    for spec in lights:
        assert np.cross(spec.u, spec.v)[2] < 0


def test_emitter_spectrum_gives_our_white_scale():
    """Our radiance L seen through Mitsuba's XYZ film (÷ ∫ȳ) × 100 π: Y = 100 π L, whatever
    the SPD (a white diffuser under a hemisphere of it: E = π L, Y = 100 E)."""
    wl = spectral.WAVELENGTHS
    ybar = colorimetry.cmfs(wl)[:, 1]
    for name in ("D65", "A"):
        L = bc.emitter_spectrum(name, 0.3)
        Y = 100.0 * np.pi * (ybar @ L) / ybar.sum()
        assert Y == pytest.approx(100.0 * np.pi * 0.3, rel=SCALE_RTOL)


def test_scene_dict_floor_part_and_lights():
    part = floor_square((0.0, 0.0, 5.0), 2.0, name="part")
    mesh, names = with_floor(part, ("part",))
    k = names.index("floor")
    centre, side = bc.floor_rect(mesh, k)
    np.testing.assert_allclose(centre, [0.0, 0.0, 5.0])
    assert side == pytest.approx(8.0)
    assert bc.part_only(mesh, k).n_triangles == part.n_triangles
    camera = SimpleNamespace(fov_deg=30.0, eye=(1, 2, 3), target=(0, 0, 0), up=(0, 0, 1),
                             width=32, height=24)
    emitters = bc.BoothLighting().emitters(None, bc.booth_lights(BOUNDS))
    d = bc.scene_dict("part.ply", (centre, side), camera, emitters, 4)
    F = d["floor"]["to_world"]
    np.testing.assert_allclose(_apply(F, (1.0, 1.0, 0.0)), [4.0, 4.0, 5.0])
    assert d["floor"]["bsdf"]["reflectance"]["value"] == bc.FLOOR_ALBEDO
    assert {"light_D65", "light_A"} <= set(d)
    assert d["sensor"]["fov_axis"] == "y" and d["sensor"]["film"]["rfilter"]["type"] == "box"


def test_results_files_per_lighting():
    assert booth_compare.results_path("booth", False).name == "booth_compare.json"
    assert booth_compare.results_path("booth", True).name == "booth_compare_accuracy.json"
    assert booth_compare.results_path("environment", False).name == "booth_compare_environment.json"
    assert booth_compare.results_path("environment", True, "mis").name == \
        "booth_compare_environment_mis_accuracy.json"
    with pytest.raises(ValueError, match="unknown lighting"):
        booth_compare.make_lighting("sun", None)
