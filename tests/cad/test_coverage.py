"""cad.coverage: casting only the covered pixels gives the same G-buffer as casting all."""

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
from raycast_meshes import box, box_on_plane, merged, uv_sphere  # noqa: E402

LIGHTS = [cad.DirectionalLight((1, 0.3, -1)), cad.PointLight((30, -20, 40), 3.0, "fill")]


def small_scene() -> cad.Mesh:
    return merged(box((-5, -5, 0), (5, 5, 10)), uv_sphere(3.0, (12, 0, 3), 12, 24))


def assert_same_gbuffer(a: cad.GBuffer, b: cad.GBuffer) -> None:
    for name, value in a.__dict__.items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(value, getattr(b, name), err_msg=name)


def cast_both(mesh, cam, compiled=True):
    tracer = cad.Tracer(mesh)
    culled = cad.raycast(tracer, cam, LIGHTS, compiled=compiled)
    full = cad.raycast(tracer, cam, LIGHTS, compiled=compiled, cull=False)
    return culled, full


CAMERAS = {
    "iso": lambda m: cad.standard_view(m.bounds, "iso", 90, 70),
    "ortho": lambda m: cad.standard_view(m.bounds, "top", 90, 70, orthographic=True),
    "half off-screen": lambda m: cad.Camera(eye=(40, -40, 30), target=(20, 10, 0), fov_deg=25,
                                            width=80, height=60),
    "close": lambda m: cad.Camera(eye=(9, -9, 8), target=(0, 0, 5), fov_deg=60, width=80,
                                  height=60),
}


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("view", list(CAMERAS))
def test_culled_cast_equals_the_full_cast(view, compiled):
    mesh = small_scene()
    culled, full = cast_both(mesh, CAMERAS[view](mesh), compiled)
    assert_same_gbuffer(culled, full)
    s = culled.stats
    assert s["n_hits"] <= s["n_primary_cast"] < s["n_primary_rays"] == full.stats["n_primary_cast"]


def test_camera_among_the_triangles_casts_every_pixel():
    # The eye inside the plane's extent: its triangles cross the eye plane, their projection
    # is unbounded, so every pixel is cast (and the result is still the full cast's).
    mesh = box_on_plane()
    cam = cad.Camera(eye=(20, -20, 3), target=(0, 0, 3), fov_deg=40, width=64, height=48)
    assert coverage.triangle_boxes(cad.Tracer(mesh), cam) is None
    culled, full = cast_both(mesh, cam)
    assert culled.stats["n_primary_cast"] == 64 * 48
    assert_same_gbuffer(culled, full)


def test_geometry_behind_the_eye_is_skipped():
    mesh = merged(box((-5, -5, 0), (5, 5, 10)), box((-5, 95, 0), (5, 105, 10)))
    cam = cad.Camera(eye=(0, 60, 5), target=(0, 0, 5), fov_deg=30, width=64, height=48)
    boxes = coverage.triangle_boxes(cad.Tracer(mesh), cam)
    assert boxes is not None and len(boxes) == 12  # the box behind the eye is dropped
    culled, full = cast_both(mesh, cam)
    assert_same_gbuffer(culled, full)


@settings(max_examples=25, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(-1.2, 1.4), st.floats(12.0, 80.0),
       st.floats(10.0, 70.0))
def test_culling_is_exact_from_any_view(azimuth, elevation, distance, fov):
    mesh = small_scene()
    eye = distance * np.array([np.cos(elevation) * np.cos(azimuth),
                               np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
    cam = cad.Camera(eye=tuple(eye + (3, 0, 4)), target=(3, 0, 4), fov_deg=fov, width=48,
                     height=36)
    culled, full = cast_both(mesh, cam)
    assert_same_gbuffer(culled, full)


def test_boxes_are_binned_into_every_block_they_meet():
    rng = np.random.default_rng(3)
    r0 = rng.integers(0, 100, 200)
    boxes = np.column_stack([np.zeros(200), np.ones(200), r0,
                             np.minimum(r0 + rng.integers(0, 30, 200), 99)]).astype(np.int64)
    rows, n_blocks = 16, 7  # 100 rows
    order, starts = coverage.bin_boxes(boxes, rows, n_blocks)
    for k in range(n_blocks):
        got = set(order[starts[k]:starts[k + 1]].tolist())
        want = {i for i, b in enumerate(boxes) if b[2] < (k + 1) * rows and b[3] >= k * rows}
        assert got == want
