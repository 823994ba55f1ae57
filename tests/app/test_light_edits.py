"""Qt-free light edits: new lights around a part, rect width/height/facing, the removal rule."""

from __future__ import annotations

import numpy as np
import pytest

from app.core import light_edits as E
from app.core.booths import diffuser, rect_irradiance_factor
from app.core.settings import LightSpec
from cad.lights import MM_PER_M

#: float64 geometry through trigonometry and back (mm, degrees)
GEOM_TOL = 1e-9
BOUNDS = ((-60.0, -60.0, 0.0), (62.0, 60.0, 30.0))
SIZE, TOP = 122.0, 30.0


@pytest.mark.parametrize("angles", [(0.0, 0.0), (30.0, 45.0), (-120.0, -20.0), (180.0, 90.0), (45.0, -90.0)])
def test_rect_edges_face_the_given_way_and_round_trip(angles):
    u, v = E.rect_edges(40.0, 25.0, *angles)
    n = np.cross(u, v)
    np.testing.assert_allclose(n / np.linalg.norm(n), E.light_vector(*angles), atol=GEOM_TOL)
    assert abs(np.dot(u, v)) < GEOM_TOL and u[2] == 0.0  # a rectangle, u horizontal
    width, height, az, el = E.rect_shape(u, v)
    np.testing.assert_allclose((width, height, el), (40.0, 25.0, angles[1]), atol=GEOM_TOL)
    np.testing.assert_allclose(E.rect_edges(width, height, az, el), (u, v), atol=GEOM_TOL)


def test_facing_down_is_the_booth_diffusers_frame():
    _, u, v, _ = diffuser(BOUNDS)
    side = float(np.linalg.norm(u))
    np.testing.assert_allclose(E.rect_edges(side, side, 180.0, 90.0), (u, v), atol=GEOM_TOL)
    width, height, az, el = E.rect_shape(u, v)
    assert (width, height, az) == (side, side, 180.0) and el == pytest.approx(90.0)


def test_width_scales_u_only_and_facing_keeps_the_size():
    rect = LightSpec("rect", (0.0, 0.0, 100.0), 1.0, "key", u=(0.0, 30.0, 0.0), v=(20.0, 0.0, 0.0))
    wider = E.with_rect_size(rect, width=45.0)
    assert wider.u == (0.0, 45.0, 0.0) and wider.v == rect.v
    turned = E.with_rect_facing(rect, 0.0, 30.0)
    np.testing.assert_allclose(E.rect_shape(turned.u, turned.v), (30.0, 20.0, 0.0, 30.0), atol=GEOM_TOL)


def test_new_lights_sit_around_the_part_and_deliver_about_unit_irradiance():
    rect = E.new_light("rect", BOUNDS)
    assert rect.vector == (1.0, 0.0, TOP + E.RECT_HEIGHT * SIZE)
    width, height, _, el = E.rect_shape(rect.u, rect.v)
    assert (width, height) == (E.RECT_SIDE * SIZE,) * 2 and el == pytest.approx(90.0)  # faces down
    assert rect.intensity * rect_irradiance_factor(width, height, E.RECT_HEIGHT * SIZE) == pytest.approx(1.0)
    sphere = E.new_light("sphere", BOUNDS)
    offset = E.SPHERE_OFFSET * SIZE
    assert sphere.vector == (1.0 + offset, 0.0, TOP + offset) and sphere.radius == E.SPHERE_RADIUS * SIZE
    d_m, r_m = np.hypot(offset, offset) / MM_PER_M, sphere.radius / MM_PER_M
    assert sphere.intensity * np.pi * r_m**2 / d_m**2 == pytest.approx(1.0)
    point = E.new_light("point", BOUNDS)
    assert point.vector == (1.0 - E.POINT_OFFSET * SIZE, 0.0, TOP + E.POINT_OFFSET * SIZE)
    distance_m = np.linalg.norm(np.subtract(point.vector, (1.0, 0.0, TOP))) / MM_PER_M
    assert point.intensity / distance_m**2 == pytest.approx(1.0)  # at the top centre
    assert E.new_light("directional", None).kind == "directional"
    with pytest.raises(ValueError, match="environment"):
        E.new_light("environment", BOUNDS)


def test_added_lights_join_the_first_group_and_pass_the_schema():
    env = LightSpec("environment", group="sky", file="sky.exr", rotation_deg=0.0)
    sources = E.added((env, LightSpec(group="fill")), "sphere", BOUNDS)
    assert [s.kind for s in sources] == ["environment", "directional", "sphere"]
    assert sources[2].group == "fill"
    assert E.added((env,), "point", None)[0].group == "key"


def test_added_lights_go_before_the_environments():
    env = LightSpec("environment", file="sky.exr", rotation_deg=0.0)
    sources = E.added((LightSpec(), env), "rect", BOUNDS)
    assert [s.kind for s in sources] == ["directional", "rect", "environment"]
    assert [s.kind for s in E.added((env,), "point", None)] == ["point", "environment"]
    assert E.can_remove((LightSpec(), env)) and not E.can_remove((env,))  # it counts


def test_the_only_light_cannot_be_removed():
    one = (LightSpec(),)
    assert not E.can_remove(one)
    with pytest.raises(ValueError, match="last light"):
        E.removed(one, 0)
    two = (LightSpec(), LightSpec(kind="point", vector=(0.0, 0.0, 100.0)))
    assert E.removed(two, 0) == two[1:]


def test_replaced_checks_the_schema():
    with pytest.raises(ValueError, match="name"):
        E.replaced((LightSpec(),), 0, LightSpec(group=""))
