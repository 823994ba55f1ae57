"""cad.bounce: irradiance at points, bounce lights off Lambertian reflectors, the falloff clamp."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import cad
from cad import kernels
from cad.bounce import LIFT, bounce_square_samples, clamped_plane_fraction, reflector_samples
from cad.emitters import unit_square_samples
from cad.floor import floor_square

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the helper module, any import mode
from raycast_meshes import box, grid_plane, merged, top_camera  # noqa: E402

#: the bounce's QMC estimate against its closed form (2048 points, a receiver as high as a
#: quarter of the floor's edge: -0.3 .. +0.2 % seen at 1024 .. 4096 points)
BOUNCE_RTOL = 0.015
#: the same with the clamp, 4096 points (the bounce is concentrated within r_min: -0.6 % seen)
CLAMPED_RTOL = 0.02
#: the light scale of the compiled kernel against the numpy reference (float32 positions)
SCALE_RTOL = 1e-5
SUN = (0.3, 0.0, -1.0)


def rect_factor(a: float, b: float, h: float) -> float:
    """E / L at a point a height h below the centre of a parallel a × b Lambertian rectangle
    (four corner form factors × π; Howell, C-14)."""
    x, y = a / (2 * h), b / (2 * h)
    sx, sy = math.sqrt(1 + x * x), math.sqrt(1 + y * y)
    return 2.0 * (x / sx * math.atan(y / sx) + y / sy * math.atan(x / sy))


def floor_setup(side: float, albedo: float):
    floor = floor_square((0.0, 0.0, 0.0), side, "floor")
    return cad.Tracer(floor), cad.reflectors(floor, {"floor": albedo})


def bounce_under_sun(side, height, albedo, count, min_distance_mm=0.0) -> tuple[float, float]:
    """(estimate, radiance L of the floor) of the bounce at a downward receiver over the centre."""
    tracer, refl = floor_setup(side, albedo)
    sun = [cad.DirectionalLight(SUN, intensity=2.0, group="k")]
    vpls = cad.bounce_lights(tracer, refl, sun, count, min_distance_mm=min_distance_mm)
    got = cad.irradiance_at(tracer, [[0.0, 0.0, height]], [[0.0, 0.0, -1.0]], vpls).sum()
    E_floor = 2.0 / np.linalg.norm(SUN)  # irradiance of the tilted sun on the floor
    return float(got), albedo * E_floor / math.pi


def test_bounce_under_a_floor_converges_to_the_form_factor():
    """A uniformly lit Lambertian square of radiance L = ρE/π lights a downward-facing point
    over its centre with L · (π × form factor); an infinite floor would give ρE exactly."""
    side, height, albedo = 200.0, 50.0, 0.7
    got, L = bounce_under_sun(side, height, albedo, 2048)
    h = height - LIFT * side  # the bounce lights sit LIFT × the extent above the floor
    assert got == pytest.approx(L * rect_factor(side, side, h), rel=BOUNCE_RTOL)
    assert rect_factor(1e7, 1e7, 1.0) == pytest.approx(math.pi, rel=1e-6)  # the ρE limit


def test_clamped_bounce_keeps_the_stated_fraction():
    side, height, albedo, r_min = 200.0, 5.0, 0.7, 20.0
    got, L = bounce_under_sun(side, height, albedo, 4096, min_distance_mm=r_min)
    h = height - LIFT * side
    want = L * (rect_factor(side, side, h) - math.pi * (1.0 - clamped_plane_fraction(h, r_min)))
    assert got == pytest.approx(want, rel=CLAMPED_RTOL)
    unclamped = L * rect_factor(side, side, h)
    assert want < 0.5 * unclamped  # the clamp matters here: the test sees it


def test_clamped_plane_fraction_reference_values_and_broadcasting():
    np.testing.assert_allclose(clamped_plane_fraction([0.5, 1.0, 2.0], 1.0),
                               [0.25 * (1 + 2 * math.log(2)), 1.0, 1.0], rtol=1e-12)
    assert clamped_plane_fraction(3.0, 0.0) == 1.0  # no clamp
    assert clamped_plane_fraction(0.0, 1.0) == 0.0
    assert clamped_plane_fraction(np.array([[1.0], [2.0]]), [1.0, 4.0]).shape == (2, 2)
    assert np.isnan(clamped_plane_fraction([np.nan], 1.0)).all()
    q = np.linspace(1e-3, 1, 200)
    assert np.all(np.diff(clamped_plane_fraction(q, 1.0)) > 0)  # monotone up to 1 at r_min


# -- irradiance at points ----------------------------------------------------------------

def test_irradiance_at_follows_the_lights_and_the_shadows():
    mesh = merged(grid_plane(100.0), box((-10, -10, 0), (10, 10, 20)))
    tracer = cad.Tracer(mesh)
    lights = [cad.DirectionalLight((0, 0, -1), intensity=3.0), cad.PointLight((30, 0, 40), 2.0),
              cad.PointLight((0, 0, 60), 1.0, normal=(0, 0, -1))]
    points = np.array([[0, 0, 0], [40, 0, 0], [-40, 30, 0], [0, 0, 20.0]])
    up = np.tile([0, 0, 1.0], (4, 1))
    E = cad.irradiance_at(tracer, points, up, lights)
    assert E.shape == (3, 4)
    assert np.all(E[:, 0] == 0)  # under the box: every light blocked
    for k, light in enumerate(lights):
        dirs, _, scale = light.towards(points[1:])
        want = scale * np.maximum(np.broadcast_to(dirs, (3, 3)) @ [0, 0, 1.0], 0)
        np.testing.assert_allclose(E[k, 1:], want, rtol=1e-9)
    assert np.all(cad.irradiance_at(tracer, points, -up, lights)[:, 1:3] == 0)  # one-sided
    free = cad.irradiance_at(tracer, points, up, lights, shadows=False)
    assert np.all(free[:, 0] > 0) and np.array_equal(free[:, 1:], E[:, 1:])
    with pytest.raises(TypeError, match="point-like"):
        cad.irradiance_at(tracer, points, up, [cad.RectLight((0, 0, 50), (10, 0, 0), (0, -10, 0))])


# -- bounce lights -----------------------------------------------------------------------------

def test_bounce_lights_per_group_in_order_with_their_weights():
    side, albedo, count = 100.0, 0.5, 8
    part = box((-5, -5, 0), (5, 5, 10))
    mesh, _ = cad.with_floor(part, ("part0",), size_factor=side / 10)
    tracer, refl = cad.Tracer(mesh), cad.reflectors(mesh, {"floor": albedo})
    lights = [cad.DirectionalLight((0, 0, -1), 1.0, group="a"),
              cad.DirectionalLight((0, 0.5, -1), 2.0, group="b"),
              cad.DirectionalLight((0, 0, -1), 0.5, group="a")]
    vpls = cad.bounce_lights(tracer, refl, lights, count, start=3, min_distance_mm=2.5)
    assert [v.group for v in vpls] == ["a"] * count + ["b"] * count
    points, normals, rho = reflector_samples(refl, count, 3)
    E = cad.irradiance_at(tracer, points, normals, lights)
    area = side * side / 1e6
    for k, rows in enumerate(((0, 2), (1,))):
        got = np.array([v.intensity for v in vpls[k * count:(k + 1) * count]])
        np.testing.assert_allclose(got, rho / np.pi * E[list(rows)].sum(0) * area / count, rtol=1e-12)
    pos = np.array([v.position for v in vpls[:count]])
    np.testing.assert_allclose(pos, points + LIFT * tracer.scale * normals)
    assert all(v.normal == (0.0, 0.0, 1.0) and v.min_distance_mm == 2.5 for v in vpls)
    again = cad.bounce_lights(tracer, refl, lights, count, start=3, min_distance_mm=2.5)
    assert again == vpls  # reproducible: the same points for the same indices


def test_points_under_the_part_give_dark_bounce_lights():
    part = box((-20, -20, 0), (20, 20, 10))
    mesh, _ = cad.with_floor(part, ("part0",), size_factor=1.5)  # the part covers 44 % of it
    tracer, refl = cad.Tracer(mesh), cad.reflectors(mesh, {"floor": 1.0})
    vpls = cad.bounce_lights(tracer, refl, [cad.DirectionalLight((0, 0, -1))], 256)
    pos = np.array([v.position for v in vpls])
    under = np.all(np.abs(pos[:, :2]) < 20 - 1e-6, axis=1)
    intensity = np.array([v.intensity for v in vpls])
    assert under.sum() > 50 and np.all(intensity[under] == 0) and np.all(intensity[~under] > 0)


def test_reflector_points_are_uniform_by_area():
    small = floor_square((0, 0, 0), 10.0, "a")
    large = floor_square((100, 0, 0), 10.0 * math.sqrt(3), "b")
    mesh = cad.concat_meshes(small, large)
    refl = cad.reflectors(mesh, {"a": 0.2, "b": 0.8})
    points, normals, rho = reflector_samples(refl, 4000)
    on_b = points[:, 0] > 50
    assert on_b.mean() == pytest.approx(0.75, abs=0.005)  # areas 1 : 3 (QMC: well within)
    np.testing.assert_array_equal(rho, np.where(on_b, 0.8, 0.2))
    assert np.all(np.abs(points[~on_b, :2]) <= 5.0) and np.all(normals[:, 2] == 1.0)
    # the larger square: its two triangles equally often, uniform inside (mean at the centre)
    np.testing.assert_allclose(points[on_b, :2].mean(0), [100.0, 0.0], atol=0.2)
    assert refl.area_m2 == pytest.approx(400e-6)


def test_bounce_points_are_not_correlated_with_the_light_samples():
    """Bases 5 and 7: the pair (light sample p, bounce point p) fills the 4-D cube; a base-2
    point paired with another base-2 point would lock their first digits together."""
    n = 1024
    light, vpl = unit_square_samples(n), bounce_square_samples(n)
    corr = np.corrcoef(np.concatenate([light, vpl], axis=1).T)[:2, 2:]
    assert np.all(np.abs(corr) < 0.05)
    halves = (light[:, 0] < 0.5) * 2 + (vpl[:, 0] < 0.5)
    assert np.all(np.abs(np.bincount(halves, minlength=4) / n - 0.25) < 0.02)


def test_bad_reflectors_are_refused():
    floor = floor_square((0, 0, 0), 10.0, "floor")
    with pytest.raises(ValueError, match="no reflecting part"):
        cad.reflectors(floor, {"wall": 0.5})
    with pytest.raises(ValueError, match=r"albedo must lie in \[0, 1\]"):
        cad.reflectors(floor, {"floor": 1.5})
    with pytest.raises(ValueError, match="count and start"):
        bounce_square_samples(-1)


# -- the falloff clamp of point lights ---------------------------------------------------------

def test_min_distance_is_checked_and_clamps_the_falloff():
    for bad in (-1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="min_distance_mm"):
            cad.PointLight((0, 0, 5), min_distance_mm=bad)
    light = cad.PointLight((0, 0, 10.0), 1.0, normal=(0, 0, -1), min_distance_mm=20.0)
    points = np.array([[0, 0, 0], [0, 0, -30.0]])
    dirs, dist, scale = light.towards(points)
    np.testing.assert_allclose(dist, [10.0, 40.0])  # shadow rays still end at the light
    np.testing.assert_allclose(scale, [1.0 / 0.02**2, 1.0 / 0.04**2])
    assert kernels.light_table([light], np.zeros(3), 1.0)[0, 8] == 20.0


@pytest.mark.parametrize("compiled", [True, False])
def test_raycast_clamps_the_falloff_as_the_reference(compiled):
    light = cad.PointLight((0, 0, 4.0), 2.0, normal=(0.3, 0, -1), min_distance_mm=15.0)
    gb = cad.raycast(grid_plane(100.0), top_camera(200.0, fov=30.0, w=80, h=60), [light],
                     compiled=compiled)
    p = gb.position[gb.hit].astype(float)
    delta = p - light.position
    r = np.linalg.norm(delta, axis=1)
    want = 2.0 * np.maximum(delta @ light.normal / r, 0) / (np.maximum(r, 15.0) / 1e3) ** 2
    np.testing.assert_allclose(gb.light_scale[0][gb.hit], want, rtol=SCALE_RTOL, atol=1e-6)
    assert np.sum(r < 15.0) > 20  # the clamp is in play
