"""cad.standard_view: named directions (z up, front looks along +y) framing the bounds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cad
from cad.views import FILL, fit_bounds

BOUNDS = (np.array([-10.0, -3.0, 0.0]), np.array([30.0, 5.0, 12.0]))
EXPECTED_FORWARD = {
    "front": (0, 1, 0), "back": (0, -1, 0), "left": (1, 0, 0), "right": (-1, 0, 0),
    "top": (0, 0, -1), "bottom": (0, 0, 1), "iso": np.array([-1, 1, -1]) / np.sqrt(3),
}


def corners(bounds):
    lo, hi = bounds
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


def project(cam, points):
    """Pixel coordinates (column, row) of world points, and their depth along the view."""
    r, u, f = cam.basis()
    q = points - np.asarray(cam.eye)
    depth = q @ f
    if cam.orthographic:
        half_h = cam.view_height / 2
        x, y = q @ r / half_h, q @ u / half_h
    else:
        half_h = np.tan(np.radians(cam.fov_deg) / 2)
        x, y = q @ r / depth / half_h, q @ u / depth / half_h
    col = (x * cam.height / cam.width + 1) / 2 * cam.width
    row = (1 - y) / 2 * cam.height
    return col, row, depth


def test_view_names():
    assert set(cad.VIEW_NAMES) == set(EXPECTED_FORWARD)


@pytest.mark.parametrize("name", sorted(EXPECTED_FORWARD))
@pytest.mark.parametrize("orthographic", [False, True])
def test_view_direction_and_framing(name, orthographic):
    cam = cad.standard_view(BOUNDS, name, 320, 200, orthographic=orthographic)
    np.testing.assert_allclose(cam.basis()[2], EXPECTED_FORWARD[name], atol=1e-12)
    np.testing.assert_allclose(cam.target, (BOUNDS[0] + BOUNDS[1]) / 2, atol=1e-12)
    col, row, depth = project(cam, corners(BOUNDS))
    assert np.all(depth > 0), "the eye must be outside the box"
    assert np.all((col >= 0) & (col <= 320) & (row >= 0) & (row <= 200))
    # framed, not lost in the middle: the box spans most of one image dimension
    span = max((col.max() - col.min()) / 320, (row.max() - row.min()) / 200)
    assert span > 0.6


def test_front_view_has_x_right_and_z_up():
    cam = cad.standard_view(BOUNDS, "front")
    r, u, _ = cam.basis()
    np.testing.assert_allclose(r, (1, 0, 0), atol=1e-12)
    np.testing.assert_allclose(u, (0, 0, 1), atol=1e-12)


def test_view_frames_a_raycast_mesh():
    lo, hi = BOUNDS
    v = corners(BOUNDS)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    tris = np.array([[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads],
                    np.int32)
    zeros = np.zeros((8, 3))
    mesh = cad.Mesh(v, tris, zeros, np.zeros((8, 2)), zeros, np.zeros(12, np.int32),
                    np.zeros(12, np.int32))
    gb = cad.raycast(mesh, cad.standard_view(mesh.bounds, "iso", 64, 48))
    assert gb.hit.any() and not gb.hit[0].any() and not gb.hit[-1].any()  # margin all round


def test_degenerate_and_bad_bounds():
    point = (np.ones(3), np.ones(3))
    cam = cad.standard_view(point, "top")
    assert np.all(np.isfinite(cam.eye))
    with pytest.raises(ValueError, match="unknown view"):
        cad.standard_view(BOUNDS, "isometric")
    with pytest.raises(ValueError, match="bounds"):
        cad.standard_view((BOUNDS[1], BOUNDS[0]), "iso")


# --- fit_bounds: View ▸ Fit keeps the direction and frames the box again ----------------------

unit = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(d=st.tuples(unit, unit, unit), aspect=st.floats(0.4, 2.5), fov=st.floats(10.0, 80.0))
def test_fit_bounds_keeps_direction_and_frames_every_corner(d, aspect, fov):
    direction = np.asarray(d)
    if np.linalg.norm(direction) < 0.1 or np.linalg.norm(np.cross(direction, (0, 0, 1))) < 0.05:
        return  # no direction, or looking straight along the up vector
    width, height = int(400 * aspect), 400
    cam = fit_bounds(BOUNDS, direction, (0, 0, 1), width, height, fov)
    np.testing.assert_allclose(cam.basis()[2], direction / np.linalg.norm(direction), atol=1e-9)
    col, row, depth = project(cam, corners(BOUNDS))
    assert np.all(depth > 0)
    assert np.all((col >= -1e-6) & (col <= width + 1e-6) & (row >= -1e-6) & (row <= height + 1e-6))
    # framed, not lost in the middle: the outermost corner lands on the FILL border (in
    # perspective the far corners come closer to the centre, so the span can be small)
    reach = np.max(np.maximum(np.abs(col - width / 2) / (width / 2),
                              np.abs(row - height / 2) / (height / 2)))
    assert reach == pytest.approx(FILL, abs=1e-6)


def test_standard_view_is_fit_bounds_along_its_direction():
    for name, forward in EXPECTED_FORWARD.items():
        a = cad.standard_view(BOUNDS, name, 320, 200)
        b = fit_bounds(BOUNDS, forward, a.up, 320, 200)
        np.testing.assert_allclose(a.eye, b.eye, atol=1e-9)


def test_fit_bounds_refuses_a_zero_direction():
    with pytest.raises(ValueError, match="non-zero"):
        fit_bounds(BOUNDS, (0, 0, 0), (0, 0, 1))
