"""Sub-pixel camera jitter: rays through (column + ½ + dx, row + ½ + dy), in every path."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cad
from cad import coverage

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the helper module, any import mode
from raycast_meshes import box, grid_plane, merged, top_camera, uv_sphere  # noqa: E402

#: float32 hit positions on a plane 50 mm away, mm.
POSITION_TOL = 1e-4
LIGHTS = [cad.DirectionalLight((1, 0.3, -1)), cad.PointLight((30, -20, 40), 3.0, "fill")]


def test_pass_zero_is_the_pixel_centre_and_passes_stay_in_the_pixel():
    assert cad.pixel_jitter(0) == (0.0, 0.0)
    js = np.array([cad.pixel_jitter(i) for i in range(256)])
    assert np.all((js >= -0.5) & (js < 0.5))
    assert len({tuple(j) for j in js}) == 256
    np.testing.assert_allclose(js.mean(axis=0), 0.0, atol=0.01)  # low discrepancy: even cover
    assert cad.pixel_jitter(17) == cad.pixel_jitter(17)
    for bad in (-1, 1.5):
        with pytest.raises(ValueError, match="pass_index"):
            cad.pixel_jitter(bad)


@pytest.mark.parametrize("make", [cad.Camera, cad.OrthographicCamera])
def test_zero_jitter_is_the_old_camera(make):
    cam = make(eye=(3, -40, 20), target=(1, 2, 0), width=31, height=17)
    assert cam.jitter == (0.0, 0.0)
    for a, b in zip(cam.rays(), cam.jittered(0, 0).rays(), strict=True):
        np.testing.assert_array_equal(a, b)
    j = cam.jittered(0.25, -0.5)
    assert j.jitter == (0.25, -0.5) and j.resized(8, 4).jitter == (0.25, -0.5)
    assert j != cam and hash(j) != hash(cam)
    for bad in [(0.6, 0), (0, -0.51), (np.nan, 0), (0.1,)]:
        with pytest.raises(ValueError, match="jitter"):
            make(jitter=bad)


def expected_plane_hits(cam, distance, half_w, half_h):
    """Hit positions (H, W, 2) on the plane at ``distance`` below a top camera, computed
    directly from the pixel grid (``half_*``: image-plane half extents at that distance)."""
    dx, dy = cam.jitter
    c, r = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
    x = ((c + 0.5 + dx) / cam.width * 2 - 1) * half_w
    y = (1 - (r + 0.5 + dy) / cam.height * 2) * half_h
    return np.stack([x, y], axis=-1)


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("jitter", [(0.37, -0.21), (-0.5, 0.5)])
@pytest.mark.parametrize("ortho", [False, True])
def test_jittered_rays_hit_where_the_pixel_grid_says(jitter, compiled, ortho):
    if ortho:
        cam = cad.OrthographicCamera(eye=(0, 0, 50), target=(0, 0, 0), up=(0, 1, 0),
                                     view_height=6.0, width=40, height=30)
        half_h = 3.0
    else:
        cam = top_camera(50.0, fov=8.0, w=40, h=30)
        half_h = 50.0 * np.tan(np.radians(4.0))
    cam = cam.jittered(*jitter)
    gb = cad.raycast(grid_plane(100.0), cam, compiled=compiled)
    assert gb.hit.all()
    want = expected_plane_hits(cam, 50.0, half_h * 40 / 30, half_h)
    np.testing.assert_allclose(gb.position[..., :2], want, atol=POSITION_TOL)


def assert_same_gbuffer(a: cad.GBuffer, b: cad.GBuffer) -> None:
    for name, value in a.__dict__.items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(value, getattr(b, name), err_msg=name)


SCENE = merged(box((-5, -5, 0), (5, 5, 10)), uv_sphere(3.0, (12, 0, 3), 12, 24),
               grid_plane(0.4, z=12.0))  # a sub-pixel triangle pair: no slack in its box
CAMERAS = {
    "iso": cad.standard_view(SCENE.bounds, "iso", 90, 70),
    "ortho": cad.standard_view(SCENE.bounds, "top", 90, 70, orthographic=True),
    "far": cad.Camera(eye=(300, -300, 200), target=(3, 0, 5), fov_deg=6, width=80, height=60),
}


@pytest.mark.parametrize("jitter", [(0.49, 0.49), (-0.49, -0.49), (0.49, -0.49), (-0.49, 0.49)])
@pytest.mark.parametrize("view", list(CAMERAS))
def test_culling_keeps_every_pixel_a_jittered_ray_can_hit(view, jitter):
    cam = CAMERAS[view].jittered(*jitter)
    tracer = cad.Tracer(SCENE)
    culled = cad.raycast(tracer, cam, LIGHTS)
    full = cad.raycast(tracer, cam, LIGHTS, cull=False)
    assert culled.stats["n_primary_cast"] < full.stats["n_primary_cast"]
    assert_same_gbuffer(culled, full)
    # and jitter changes the image (the rays really moved)
    assert not np.array_equal(culled.position, cad.raycast(tracer, CAMERAS[view]).position)


@settings(max_examples=15, deadline=None)
@given(dx=st.floats(-0.5, 0.5), dy=st.floats(-0.5, 0.5))
def test_culled_hit_mask_equals_the_full_one_for_any_jitter(dx, dy):
    cam = CAMERAS["far"].jittered(dx, dy)
    tracer = cad.Tracer(SCENE)
    culled = cad.raycast(tracer, cam, shadows=False)
    full = cad.raycast(tracer, cam, shadows=False, cull=False)
    np.testing.assert_array_equal(culled.hit, full.hit)
    np.testing.assert_array_equal(culled.face_id, full.face_id)


@pytest.mark.parametrize("jitter", [(0.49, 0.49), (-0.49, -0.49)])
def test_coverage_boxes_move_with_the_jitter(monkeypatch, jitter):
    # With almost no pad the culled cast is exact only if the boxes follow the samples.
    monkeypatch.setattr(coverage, "PAD_PX", 0.01)
    cam = CAMERAS["far"].jittered(*jitter)
    tracer = cad.Tracer(SCENE)
    culled = cad.raycast(tracer, cam, shadows=False)
    np.testing.assert_array_equal(culled.hit, cad.raycast(tracer, cam, shadows=False, cull=False).hit)
    shifted = coverage.triangle_boxes(tracer, cam)
    centred = coverage.triangle_boxes(tracer, CAMERAS["far"])
    sign = np.sign(jitter[0])
    assert np.all(sign * (shifted[:, :2] - centred[:, :2]) <= 0)  # columns move against dx
    assert np.any(shifted != centred)
