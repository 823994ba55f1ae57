"""One-sided point lights (emitter patches): light_scale = intensity · cos θe / r²."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import cad
from cad import kernels

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the helper module, any import mode
from raycast_meshes import box_on_plane, grid_plane, top_camera  # noqa: E402

#: float32 positions and directions: relative agreement of light_scale between paths.
SCALE_RTOL = 1e-5
#: absolute slack of light_scale near the emitter's horizon (cos θe ~ 0).
SCALE_ATOL = 1e-6


def expected_scale(light: cad.PointLight, points: np.ndarray) -> np.ndarray:
    """intensity · max(0, n·(x − p)/|x − p|) / r², r in metres, in float64."""
    delta = points - np.asarray(light.position)
    r = np.linalg.norm(delta, axis=1)
    cos_e = 1.0 if light.normal is None else np.maximum(delta @ light.normal / r, 0.0)
    return light.intensity * cos_e / (r / 1000.0) ** 2


def test_normal_is_stored_unit_and_bad_normals_are_refused():
    assert cad.PointLight((0, 0, 5), normal=(0, 0, -3)).normal == (0.0, 0.0, -1.0)
    assert cad.PointLight((0, 0, 5)).normal is None
    for bad in [(0, 0, 0), (1, 2), (np.nan, 0, 1)]:
        with pytest.raises(ValueError, match="normal"):
            cad.PointLight((0, 0, 5), normal=bad)


def test_towards_follows_the_cosine_lobe():
    light = cad.PointLight((0, 0, 100.0), intensity=2.0, normal=(1, 0, -1))
    rng = np.random.default_rng(3)
    points = rng.uniform(-200, 200, (500, 3))
    dirs, r, scale = light.towards(points.astype(np.float64))
    np.testing.assert_allclose(scale, expected_scale(light, points), rtol=1e-12, atol=1e-12)
    assert np.any(scale == 0) and np.any(scale > 0)  # both sides present
    # the frame transform used by the tracer changes nothing
    origin, s = np.array([10.0, -5.0, 3.0]), 7.0
    _, _, scale_frame = light.towards((points - origin) / s, origin, s)
    np.testing.assert_allclose(scale_frame, scale, rtol=1e-9, atol=1e-12)


def test_isotropic_light_is_unchanged_by_the_new_field():
    points = np.random.default_rng(1).uniform(-50, 50, (100, 3)).astype(np.float32)
    a, b = cad.PointLight((1, 2, 30.0), 3.0), cad.PointLight((1, 2, 30.0), 3.0, normal=None)
    for x, y in zip(a.towards(points), b.towards(points), strict=True):
        np.testing.assert_array_equal(x, y)
    row = kernels.light_table([a], np.zeros(3), 1.0)[0]
    assert row[0] == kernels.POINT and np.all(row[5:] == 0)


@pytest.mark.parametrize("compiled", [True, False])
def test_raycast_light_scale_follows_cos_over_r2(compiled):
    # A lamp 20 mm over a floor, tilted 60° off straight down: part of the floor lies
    # behind its emitting side.
    tilt = np.radians(60.0)
    light = cad.PointLight((0, 0, 20.0), 5.0, normal=(np.sin(tilt), 0, -np.cos(tilt)))
    gb = cad.raycast(grid_plane(100.0), top_camera(200.0, fov=30.0, w=80, h=60), [light],
                     compiled=compiled)
    p = gb.position[gb.hit].astype(float)
    want = expected_scale(light, p)
    np.testing.assert_allclose(gb.light_scale[0][gb.hit], want, rtol=SCALE_RTOL, atol=SCALE_ATOL)
    behind = want == 0
    assert behind.sum() > 100 and (~behind).sum() > 100
    # behind the patch: no light, and no shadow ray (visibility 0)
    assert np.all(gb.visibility[0][gb.hit][behind] == 0)
    assert np.all(gb.visibility[0][gb.hit][want > 1e-3] == 1)


def test_compiled_and_numpy_paths_agree_with_a_patch_among_other_lights():
    lights = [cad.DirectionalLight((1, 0.3, -1)),
              cad.PointLight((30, -20, 40), 3.0, "fill", normal=(-1, 0.5, -1)),
              cad.PointLight((-20, 10, 30), 1.0)]
    mesh, cam = box_on_plane(), cad.standard_view(box_on_plane().bounds, "iso", 96, 72)
    fast, ref = cad.raycast(mesh, cam, lights), cad.raycast(mesh, cam, lights, compiled=False)
    np.testing.assert_array_equal(fast.hit, ref.hit)
    hit = fast.hit
    np.testing.assert_allclose(fast.light_scale[:, hit], ref.light_scale[:, hit],
                               rtol=SCALE_RTOL, atol=SCALE_ATOL)
    agree = np.mean(fast.visibility[:, hit] == ref.visibility[:, hit])
    assert agree > 0.999  # pixels exactly on a horizon may round either way
    # the isotropic lights are untouched by the patch next to them
    alone = cad.raycast(mesh, cam, [lights[0], lights[2]])
    np.testing.assert_array_equal(alone.light_scale, fast.light_scale[[0, 2]])
    np.testing.assert_array_equal(alone.visibility, fast.visibility[[0, 2]])
