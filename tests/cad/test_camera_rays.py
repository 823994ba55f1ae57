"""cad.Camera / cad.OrthographicCamera: rays, blocks of rays in a scaled frame, footprints."""

from __future__ import annotations

import numpy as np
import pytest

import cad

RAY_TOL = 1e-6  # float32 block rays against the float64 reference


@pytest.fixture(params=["perspective", "orthographic"])
def camera(request):
    common = dict(eye=(30.0, -40.0, 20.0), target=(1.0, 2.0, 3.0), up=(0, 0, 1), width=13, height=7)
    if request.param == "perspective":
        return cad.Camera(fov_deg=40.0, **common)
    return cad.OrthographicCamera(view_height=12.0, **common)


def test_rays_are_unit_and_centred(camera):
    o, d = camera.rays()
    assert o.shape == d.shape == (13 * 7, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    forward = camera.basis()[2]
    centre = d.reshape(7, 13, 3)[3, 6]  # odd sizes: the middle pixel looks straight ahead
    np.testing.assert_allclose(centre, forward, atol=1e-12)


def test_basis_is_right_handed_and_orthonormal(camera):
    r, u, f = camera.basis()
    np.testing.assert_allclose(np.cross(r, u), -f, atol=1e-12)  # right × up = backwards
    np.testing.assert_allclose([r @ u, r @ f, u @ f], 0.0, atol=1e-12)


@pytest.mark.parametrize("origin, scale", [((0, 0, 0), 1.0), ((1.0, 2.0, 3.0), 50.0),
                                           ((4e4, 0, 0), 1e-3)])
def test_ray_rows_match_rays_in_the_scaled_frame(camera, origin, scale):
    o_ref, d_ref = camera.rays()
    o, d = camera.ray_rows(2, 5, origin, scale)
    assert o.dtype == d.dtype == np.float32 and d.flags.c_contiguous
    rows = slice(2 * 13, 5 * 13)
    expect_o = (o_ref[rows] - np.asarray(origin, float)) / scale
    np.testing.assert_allclose(o, expect_o, rtol=RAY_TOL, atol=RAY_TOL * np.abs(expect_o).max())
    np.testing.assert_allclose(np.broadcast_to(d, (len(o), 3)), d_ref[rows], atol=RAY_TOL)


def test_pixel_footprint():
    cam = cad.Camera(fov_deg=90.0, width=200, height=100)
    assert cam.pixel_size_at(50.0) == pytest.approx(2 * 50.0 / 100)
    ortho = cad.OrthographicCamera(view_height=10.0, height=100)
    assert ortho.pixel_size_at(1.0) == ortho.pixel_size_at(1e6) == pytest.approx(0.1)


@pytest.mark.parametrize("kwargs", [dict(width=0), dict(fov_deg=180.0), dict(up=(0, 1, 0)),
                                    dict(eye=(0, 0, 0), target=(0, 0, 0))])
def test_bad_camera_is_refused(kwargs):
    base = dict(eye=(0, -100.0, 0), target=(0, 0, 0), up=(0, 0, 1))  # up=(0, 1, 0) is parallel
    with pytest.raises(ValueError):
        cad.Camera(**{**base, **kwargs})
