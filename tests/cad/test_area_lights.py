"""Area lights: their point samples integrate the irradiance of a Lambertian emitter."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cad

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the helper module, any import mode
from raycast_meshes import grid_plane, top_camera  # noqa: E402

#: Relative error of the QMC irradiance estimate with 4096 samples (Halton: ~log²N/N).
QMC_RTOL = 5e-4
#: Relative error of a raycast irradiance image from 1024 samples (per pixel, worst case).
IMAGE_RTOL = 5e-3
#: Floating-point slack of sums and projections.
FP_TOL = 1e-9

#: A 100 × 80 mm panel 60 mm above the floor, facing down (u × v = -z).
PANEL = cad.RectLight(center=(0, 0, 60.0), u=(100.0, 0, 0), v=(0, -80.0, 0), radiance=2.0)


def irradiance(samples, x, n_receiver) -> float:
    """Σ intensity · cos θe · cos θi / r² (r in m) at the point x with unit normal n_receiver."""
    total = 0.0
    for light in samples:
        dirs, _, scale = light.towards(np.asarray([x], float))
        total += float(scale[0]) * max(0.0, float(dirs[0] @ n_receiver))
    return total


def corner_irradiance(a, b, h):
    """Irradiance from a Lambertian rectangle of unit radiance parallel to the receiver,
    the receiver at height h under one corner, the rectangle a × b (signed: odd in a, b):
    π F of the differential-area-to-rectangle form factor (Howell, A Catalog of Radiation
    Heat Transfer Configuration Factors, B-3)."""
    A, B = a / h, b / h
    return 0.5 * (A / np.hypot(1, A) * np.arctan(B / np.hypot(1, A))
                  + B / np.hypot(1, B) * np.arctan(A / np.hypot(1, B)))


def rect_irradiance(x0, x1, y0, y1, h):
    """Exact irradiance under the rectangle [x0, x1] × [y0, y1] (coordinates relative to
    the receiver), as signed corner rectangles."""
    return (corner_irradiance(x1, y1, h) - corner_irradiance(x0, y1, h)
            - corner_irradiance(x1, y0, h) + corner_irradiance(x0, y0, h))


def test_corner_formula_matches_a_quadrature():
    # midpoint rule over a 400 × 400 grid of the 100 × 80 mm panel, from (30, 10) mm
    s = (np.arange(400) + 0.5) / 400
    x, y = np.meshgrid(-50 + 100 * s - 30, -40 + 80 * s - 10)
    r2 = x**2 + y**2 + 60.0**2
    quad = np.sum(60.0**2 / r2**2) * (100 * 80 / 400**2)
    np.testing.assert_allclose(rect_irradiance(-80, 20, -50, 30, 60.0), quad, rtol=1e-5)


@pytest.mark.parametrize("x", [(30.0, 10.0, 0.0), (0.0, 0.0, 0.0), (120.0, -70.0, 0.0)])
def test_rect_samples_converge_to_the_exact_irradiance(x):
    exact = PANEL.radiance * rect_irradiance(-50 - x[0], 50 - x[0], -40 - x[1], 40 - x[1], 60.0)
    errors = [abs(irradiance(PANEL.samples(n), x, (0, 0, 1)) - exact) / exact
              for n in (16, 256, 4096)]
    assert errors[-1] < QMC_RTOL
    assert errors[-1] < errors[0]


def test_one_sample_per_pass_is_the_same_sequence():
    passes = [PANEL.samples(1, start=i)[0] for i in range(8)]
    assert [s.position for s in passes] == [s.position for s in PANEL.samples(8)]
    assert {s.intensity for s in passes} == {PANEL.radiance * PANEL.area_m2}
    assert PANEL.samples(4, start=4) == PANEL.samples(4, start=4)
    # averaging single-sample passes gives the same estimate as one set of N
    x = (30.0, 10.0, 0.0)
    per_pass = np.mean([irradiance(PANEL.samples(1, start=i), x, (0, 0, 1)) for i in range(64)])
    np.testing.assert_allclose(per_pass, irradiance(PANEL.samples(64), x, (0, 0, 1)), rtol=1e-12)


def test_rect_emits_on_its_normal_side_only():
    assert PANEL.normal == (0.0, 0.0, -1.0)
    assert irradiance(PANEL.samples(64), (0, 0, 120.0), (0, 0, -1)) == 0.0
    assert irradiance(PANEL.samples(64), (0, 0, 0.0), (0, 0, 1)) > 0.0


def test_sphere_far_field_is_its_projected_disc():
    bulb = cad.SphereLight(center=(0, 0, 0), radius=10.0, radiance=3.0)
    for d in (50.0, 200.0):
        x, n = (0, 0, d), (0, 0, -1)
        exact = bulb.radiance * np.pi * (bulb.radius / d) ** 2  # exact for a sphere, d > R
        np.testing.assert_allclose(irradiance(bulb.samples(4096), x, n), exact, rtol=QMC_RTOL)


def test_sphere_samples_are_outward_on_the_surface():
    bulb = cad.SphereLight(center=(5, -3, 2), radius=7.0)
    samples = bulb.samples(2000)
    p = np.array([s.position for s in samples]) - bulb.center
    n = np.array([s.normal for s in samples])
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 7.0, rtol=FP_TOL)
    np.testing.assert_allclose(p / 7.0, n, atol=FP_TOL)
    np.testing.assert_allclose(n.mean(axis=0), 0.0, atol=5e-3)  # uniform: no bias


def test_area_lights_are_hashable_and_typed():
    bulb = cad.SphereLight((0, 0, 0), 1.0)
    assert {PANEL: 1, bulb: 2}[cad.RectLight((0, 0, 60), (100, 0, 0), (0, -80, 0), 2.0)] == 1
    assert (PANEL.kind, bulb.kind) == ("rect", "sphere")
    assert cad.AREA_LIGHTS == (cad.RectLight, cad.SphereLight)
    with pytest.raises(AttributeError):
        PANEL.radiance = 3.0


@pytest.mark.parametrize("make", [
    lambda: cad.RectLight((0, 0, 0), (1, 0, 0), (2, 0, 0)),
    lambda: cad.RectLight((0, 0, 0), (1, 0, 0), (0, 1, 0), radiance=-1),
    lambda: cad.SphereLight((0, 0, 0), 0.0),
    lambda: cad.SphereLight((0, 0, 0), 1.0, group=""),
])
def test_bad_area_lights_are_refused(make):
    with pytest.raises(ValueError):
        make()


def test_bad_sample_ranges_are_refused():
    for count, start in [(-1, 0), (1, -1), (1.5, 0)]:
        with pytest.raises(ValueError, match="count and start"):
            PANEL.samples(count, start)


vectors = st.tuples(*[st.floats(-500, 500) for _ in range(3)])


@settings(max_examples=40, deadline=None)
@given(u=vectors, v=vectors, count=st.integers(1, 40), start=st.integers(0, 10_000),
       radiance=st.floats(0, 100))
def test_rect_samples_lie_inside_and_carry_the_power(u, v, count, start, radiance):
    area = np.linalg.norm(np.cross(u, v))
    if area < 1e-3 * max(np.linalg.norm(u) * np.linalg.norm(v), 1e-12):
        return  # (near) degenerate
    light = cad.RectLight((10, 20, 30), u, v, radiance)
    samples = light.samples(count, start)
    assert len(samples) == count
    p = np.array([s.position for s in samples]) - light.center
    st_coords = np.linalg.lstsq(np.array([u, v]).T, p.T, rcond=None)[0]
    assert np.all(np.abs(st_coords) <= 0.5 + 1e-7)
    total = sum(s.intensity for s in samples)
    np.testing.assert_allclose(total, radiance * light.area_m2, rtol=1e-9, atol=1e-300)
    assert all(s.normal == pytest.approx(light.normal) and s.group == "key" for s in samples)


@settings(max_examples=20, deadline=None)
@given(count=st.integers(1, 30), start=st.integers(0, 10_000), radius=st.floats(0.01, 1e4))
def test_sphere_sample_powers_sum_to_radiance_times_area(count, start, radius):
    bulb = cad.SphereLight((0, 0, 0), radius, radiance=1.5)
    total = sum(s.intensity for s in bulb.samples(count, start))
    np.testing.assert_allclose(total, 1.5 * 4 * np.pi * (radius / 1000) ** 2, rtol=1e-9)


@pytest.mark.parametrize("compiled", [True, False])
def test_raycast_passes_accumulate_the_panel_irradiance(compiled):
    # What the pipeline does: one sample per pass, light_scale · cos θi · visibility summed.
    cam = top_camera(300.0, fov=30.0, w=16, h=12)
    n_passes = 1024
    lights = [PANEL.samples(1, start=i)[0] for i in range(n_passes)]
    gb = cad.raycast(grid_plane(400.0), cam, lights, compiled=compiled)
    assert gb.hit.all()
    estimate = np.sum(gb.light_scale * np.cos(gb.theta_i) * gb.visibility, axis=0) / n_passes
    x, y = gb.position[..., 0].astype(float), gb.position[..., 1].astype(float)
    exact = PANEL.radiance * rect_irradiance(-50 - x, 50 - x, -40 - y, 40 - y, 60.0)
    np.testing.assert_allclose(estimate, exact, rtol=IMAGE_RTOL)
