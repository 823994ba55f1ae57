"""cad.raycast against analytic geometry: depth, light angles, point lights, shadows."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cad

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the helper module, any import mode
from raycast_meshes import assert_no_nan, box, box_on_plane, grid_plane, merged, scaled, top_camera  # noqa: E402

DEPTH_RTOL = 1e-5  # float32 ray distances in the unit-size frame
ANGLE_TOL = 1e-4  # rad, float32 frame arithmetic


# -- depth, position, misses ----------------------------------------------------------------

@pytest.mark.parametrize("distance", [7.5, 50.0, 400.0])
def test_plane_depth_is_exact(distance):
    cam = top_camera(distance, fov=2 * np.degrees(np.arctan(6.0 / distance)))
    gb = cad.raycast(grid_plane(10.0), cam)
    o, d = cam.rays()
    expected = (distance / -d[:, 2]).reshape(gb.shape)
    foot = (o + expected.reshape(-1, 1) * d).reshape(*gb.shape, 3)
    inside = np.all(np.abs(foot[..., :2]) < 5.0, axis=-1)
    assert np.array_equal(gb.hit, inside) and 0 < gb.hit.sum() < gb.hit.size
    np.testing.assert_allclose(gb.depth[gb.hit], expected[gb.hit], rtol=DEPTH_RTOL)
    np.testing.assert_allclose(gb.position[..., 2], 0.0, atol=distance * DEPTH_RTOL)
    assert_no_nan(gb)


def test_missed_pixels_have_documented_values():
    gb = cad.raycast(grid_plane(2.0), top_camera(50.0), [cad.DirectionalLight()])
    miss = ~gb.hit
    assert 0 < miss.sum() < miss.size
    assert np.all(np.isinf(gb.depth[miss])) and np.all(gb.part_id[miss] == -1)
    assert np.all(gb.face_id[miss] == -1)
    for arr in (gb.position, gb.shading_normal, gb.tangent, gb.uv, gb.theta_o):
        assert np.all(arr[miss] == 0)
    assert np.all(gb.visibility[:, miss] == 0) and np.all(gb.light_scale[:, miss] == 0)


def test_orthographic_depth_and_area():
    cam = cad.OrthographicCamera(eye=(0, 0, 30), target=(0, 0, 0), up=(0, 1, 0),
                                 view_height=20.0, width=200, height=200)
    gb = cad.raycast(grid_plane(10.0, z=-2.0), cam)
    np.testing.assert_allclose(gb.depth[gb.hit], 32.0, rtol=DEPTH_RTOL)
    assert gb.hit.sum() == 100 * 100  # 10 mm square at 0.1 mm pixels, aligned to the grid
    np.testing.assert_allclose(gb.theta_o[gb.hit], 0.0, atol=1e-3)


def test_ids_and_uv_come_from_the_hit_triangle():
    mesh = merged(grid_plane(10.0), box((-1, -1, 0), (1, 1, 2)))
    gb = cad.raycast(mesh, top_camera(50.0, w=96, h=96))
    on_box = gb.hit & (gb.position[..., 2] > 1.0)
    assert np.all(gb.part_id[on_box] == 1) and np.all(gb.part_id[gb.hit & ~on_box] == 0)
    assert gb.part_names == ("part0", "part1")
    plane = gb.hit & ~on_box & (gb.part_id == 0)
    np.testing.assert_allclose(gb.uv[plane], gb.position[plane][:, :2], atol=1e-4)


# -- light angles -------------------------------------------------------------------------------

@pytest.mark.parametrize("incidence_deg", [0.0, 20.0, 45.0, 80.0])
def test_directional_theta_i_is_the_incidence_angle(incidence_deg):
    a = np.radians(incidence_deg)
    light = cad.DirectionalLight(direction=(np.sin(a), 0.0, -np.cos(a)))
    gb = cad.raycast(grid_plane(10.0), top_camera(50.0), [light])
    np.testing.assert_allclose(gb.theta_i[0][gb.hit], a, atol=ANGLE_TOL)
    if incidence_deg > 0:  # towards the light is −x: φ = π from the +x tangent
        np.testing.assert_allclose(gb.phi_i[0][gb.hit], np.pi, atol=ANGLE_TOL)
    assert np.all(gb.visibility[0][gb.hit] == 1)
    assert np.all(gb.light_scale[0][gb.hit] == 1)


@pytest.mark.parametrize("hair", [1e-4, 1e-9])
@pytest.mark.parametrize("compiled", [True, False])
def test_phi_wraps_into_zero_two_pi(hair, compiled):
    # Towards the light: +x with a hair of −y, so φ is just below 2π (not −ε), and for
    # the finest hair so close that float32 would round it up to 2π itself.
    light = cad.DirectionalLight(direction=(-1.0, hair, -1.0))
    gb = cad.raycast(grid_plane(10.0), top_camera(50.0), [light], compiled=compiled)
    phi = gb.phi_i[0][gb.hit]
    assert np.all((phi >= 0) & (phi < 2 * np.pi))
    expected = 2 * np.pi - hair * np.sqrt(2)
    circular = np.minimum(np.abs(phi - expected), 2 * np.pi - np.abs(phi - expected))
    assert circular.max() < ANGLE_TOL


@settings(max_examples=25, deadline=None)
@given(st.floats(0.05, 3.1), st.floats(0.0, 2 * np.pi))
def test_angles_reconstruct_the_light_direction(theta, phi):
    towards = np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
    gb = cad.raycast(grid_plane(10.0), top_camera(50.0, w=8, h=6), [cad.DirectionalLight(-towards)])
    th, ph = gb.theta_i[0][gb.hit], gb.phi_i[0][gb.hit]
    assert np.all((ph >= 0) & (ph < 2 * np.pi)) and np.all((th >= 0) & (th <= np.pi))
    local = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    np.testing.assert_allclose(local, np.broadcast_to(towards, local.shape), atol=ANGLE_TOL)
    assert np.all(gb.visibility[0][gb.hit] == (theta < np.pi / 2))


def test_point_light_falls_off_as_inverse_square_metres():
    lights = [cad.PointLight((0, 0, 1000.0), intensity=2.0), cad.PointLight((0, 0, 500.0))]
    gb = cad.raycast(grid_plane(10.0), top_camera(50.0), lights)
    p = gb.position[gb.hit].astype(float)
    for k, light in enumerate(lights):
        r_m = np.linalg.norm(np.asarray(light.position) - p, axis=1) / 1000.0
        np.testing.assert_allclose(gb.light_scale[k][gb.hit], light.intensity / r_m**2, rtol=1e-5)
    centre = gb.light_scale[:, 24, 32]
    np.testing.assert_allclose(centre, [2.0, 4.0], rtol=1e-4)


def test_point_light_below_surface_and_between_is_dark():
    gb = cad.raycast(grid_plane(10.0), top_camera(50.0), [cad.PointLight((0, 0, -10.0))])
    assert np.all(gb.visibility[0][gb.hit] == 0)


@pytest.mark.parametrize("compiled", [True, False])
def test_point_light_shadows_stop_at_the_light(compiled):
    # A lamp 5 mm over the floor under a 2×2 mm tile at 3 mm, and a big roof beyond the
    # lamp at 8 mm: the roof must not shadow anything (shadow rays end at the lamp), the
    # tile throws the central projection of itself: a 5×5 mm square (similar triangles).
    floor, tile = grid_plane(40.0), grid_plane(2.0, z=3.0)
    roof = cad.Mesh(grid_plane(60.0, z=8.0).vertices, grid_plane(60.0).triangles[:, ::-1],
                    -grid_plane(60.0).normals, grid_plane(60.0).uv, grid_plane(60.0).tangents,
                    np.zeros(2, np.int32), np.zeros(2, np.int32))
    cam = cad.OrthographicCamera(eye=(0, 0, 7), target=(0, 0, 0), up=(0, 1, 0),
                                 view_height=20.0, width=200, height=200)
    gb = cad.raycast(merged(floor, tile, roof), cam, [cad.PointLight((0, 0, 5.0))],
                     compiled=compiled)
    on_floor = gb.hit & (np.abs(gb.position[..., 2]) < 1e-3)
    x, y = gb.position[..., 0], gb.position[..., 1]
    inside = np.maximum(np.abs(x), np.abs(y)) < 2.5 - 0.15
    outside = np.maximum(np.abs(x), np.abs(y)) > 2.5 + 0.15
    assert on_floor[outside].sum() > 1000 and np.all(gb.visibility[0][on_floor & outside] == 1)
    assert np.all(gb.visibility[0][on_floor & inside] == 0)


# -- shadows --------------------------------------------------------------------------------

def test_box_shadow_covers_the_projected_area():
    # 45° light travelling +x: the 10 mm box throws a 10 mm shadow beyond its +x face.
    cam = cad.OrthographicCamera(eye=(0, 0, 50), target=(0, 0, 0), up=(0, 1, 0),
                                 view_height=40.0, width=400, height=400)
    light = cad.DirectionalLight(direction=(1.0, 0.0, -1.0))
    gb = cad.raycast(box_on_plane(), cam, [light])
    ground = gb.hit & (gb.position[..., 2] < 1e-3)
    shadow = ground & (gb.visibility[0] == 0)
    pixel_area = (40.0 / 400) ** 2
    area = shadow.sum() * pixel_area
    assert area == pytest.approx(10.0 * 10.0, rel=0.03)
    x, y = gb.position[shadow][:, 0], gb.position[shadow][:, 1]
    assert x.min() > 5 - 0.2 and x.max() < 15 + 0.2 and np.abs(y).max() < 5 + 0.2
    top = gb.hit & (gb.position[..., 2] > 10 - 1e-3)
    assert top.sum() > 0 and np.all(gb.visibility[0][top] == 1)


def test_shadows_off_keeps_only_the_horizon():
    light = cad.DirectionalLight(direction=(1.0, 0.0, -1.0))
    gb = cad.raycast(box_on_plane(), top_camera(80.0, fov=30), [light], shadows=False)
    assert np.all(gb.visibility[0][gb.hit & (gb.position[..., 2] < 1e-3)] == 1)


@pytest.mark.parametrize("elevation_deg", [1.0, 0.1])
def test_grazing_light_gives_no_acne_on_a_flat_plane(elevation_deg):
    e = np.radians(elevation_deg)
    for mesh in (grid_plane(10.0, n=40), scaled(grid_plane(10.0, n=40), 3800.0)):
        light = cad.DirectionalLight(direction=(np.cos(e), 0.3, -np.sin(e)))
        lo, hi = mesh.bounds
        cam = cad.views.standard_view((lo, hi), "iso", 96, 72)
        gb = cad.raycast(mesh, cam, [light])
        assert gb.hit.sum() > 1000
        assert np.all(gb.visibility[0][gb.hit] == 1)
