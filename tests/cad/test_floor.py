"""cad.with_floor / cad.concat_meshes: a ground plane as one more part of the G-buffer."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cad

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the helper module, any import mode
from raycast_meshes import box, merged, uv_sphere  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "data" / "cad"
#: Floor pixels whose analytic shadow disagrees with the G-buffer (edge pixels: offsets).
SHADOW_MISMATCH = 0.01
LIGHT = cad.DirectionalLight((0.6, 0.4, -1.0))


@pytest.fixture(scope="module")
def part() -> cad.Mesh:
    return cad.tessellate(cad.load(DATA / "red_cube_blue_cylinder.step"), deflection=0.05)


def test_floor_square_geometry(part):
    mesh, names = cad.with_floor(part, part.part_names, size_factor=3.0)
    lo, hi = part.bounds
    assert names == (*part.part_names, "floor") == mesh.part_names
    floor = mesh.part_ids == len(part.part_names)
    assert floor.sum() == 2 and np.all(mesh.part_ids[: part.n_triangles] == part.part_ids)
    v = mesh.vertices[np.unique(mesh.triangles[floor])]
    side = 3.0 * max(hi[:2] - lo[:2])
    np.testing.assert_allclose(v[:, 2], lo[2])
    np.testing.assert_allclose(v[:, :2].min(0), (lo[:2] + hi[:2]) / 2 - side / 2)
    np.testing.assert_allclose(v[:, :2].max(0), (lo[:2] + hi[:2]) / 2 + side / 2)
    a, b, c = (mesh.vertices[mesh.triangles[floor][:, k]] for k in range(3))
    winding = np.cross(b - a, c - a)
    assert np.all(winding[:, 2] > 0) and np.allclose(winding[:, :2], 0)  # faces +z
    idx = np.unique(mesh.triangles[floor])
    np.testing.assert_array_equal(mesh.normals[idx], np.tile([0, 0, 1.0], (4, 1)))
    np.testing.assert_array_equal(mesh.tangents[idx], np.tile([1.0, 0, 0], (4, 1)))
    assert mesh.uv[idx].min() == 0 and mesh.uv[idx].max() == 1
    assert set(mesh.face_ids[floor]) == {part.face_ids.max() + 1}
    np.testing.assert_array_equal(mesh.vertices[: part.n_vertices], part.vertices)


def test_bad_floors_are_refused(part):
    with pytest.raises(ValueError, match="already a part name"):
        cad.with_floor(part, part.part_names, name="red_cube")
    with pytest.raises(ValueError, match="part names"):
        cad.with_floor(part, part.part_names[:1])
    with pytest.raises(ValueError, match="size_factor"):
        cad.with_floor(part, part.part_names, size_factor=0.0)
    empty = cad.Mesh(*(np.empty((0, k)) for k in (3,)), np.empty((0, 3), np.int32),
                     np.empty((0, 3)), np.empty((0, 2)), np.empty((0, 3)),
                     np.empty(0, np.int32), np.empty(0, np.int32))
    with pytest.raises(ValueError, match="triangles"):
        cad.with_floor(empty, ())


def test_concat_meshes_offsets_parts_and_faces():
    a = merged(box((0, 0, 0), (1, 1, 1)), box((2, 0, 0), (3, 1, 1)))  # parts 0, 1
    b = merged(uv_sphere(1.0, (5, 0, 1), 6, 8))
    c = cad.concat_meshes(a, b)
    assert c.part_names == ("part0", "part1", "part0")
    np.testing.assert_array_equal(c.part_ids[a.n_triangles:], 2)
    assert c.face_ids[a.n_triangles:].min() == a.face_ids.max() + 1
    assert len(np.unique(c.face_ids)) == len(np.unique(a.face_ids)) + len(np.unique(b.face_ids))
    np.testing.assert_array_equal(c.triangles[a.n_triangles:], b.triangles + a.n_vertices)
    assert c.n_vertices == a.n_vertices + b.n_vertices
    assert c.triangles.dtype == c.part_ids.dtype == c.face_ids.dtype == np.int32


@settings(max_examples=25, deadline=None)
@given(size_factor=st.floats(1.0, 50.0), shift=st.tuples(*[st.floats(-1e4, 1e4)] * 3))
def test_floor_covers_the_footprint(size_factor, shift):
    mesh = merged(box(np.add((0, 0, 2), shift), np.add((4, 1, 3), shift)))
    out, _ = cad.with_floor(mesh, mesh.part_names, size_factor=size_factor)
    v = out.vertices[-4:]
    lo, hi = mesh.bounds
    assert np.all(v[:, :2].min(0) <= lo[:2] + 1e-9) and np.all(v[:, :2].max(0) >= hi[:2] - 1e-9)
    np.testing.assert_allclose(v[:, 2], lo[2])


def floor_shadow_truth(part, points) -> np.ndarray:
    """1 where a ray from a floor point towards LIGHT misses the part (its own BVH)."""
    tracer = cad.Tracer(part)
    origins = (tracer.to_frame(points) + [0, 0, 1e-5]).astype(np.float32)
    dirs = np.broadcast_to(-np.asarray(LIGHT.direction, np.float32), origins.shape).copy()
    return (tracer.scene.run(origins, dirs, query="OCCLUDED") < 0).astype(np.float32)


@pytest.mark.parametrize("compiled", [True, False])
def test_floor_in_the_gbuffer_takes_the_parts_shadow(part, compiled):
    mesh, names = cad.with_floor(part, part.part_names)
    cam = cad.Camera(eye=(50, 40, 60), target=(2.5, 5, 0), fov_deg=50, width=160, height=120)
    alone = cad.raycast(part, cam, [LIGHT], compiled=compiled)
    gb = cad.raycast(mesh, cam, [LIGHT], compiled=compiled)
    floor_id = names.index("floor")
    assert gb.part_names == names and floor_id == len(part.part_names)
    on_floor = gb.hit & (gb.part_id == floor_id)
    assert on_floor.sum() > 0.5 * gb.hit.size, on_floor.mean()
    np.testing.assert_allclose(gb.position[on_floor][:, 2], part.bounds[0][2], atol=1e-4)
    np.testing.assert_allclose(gb.geometric_normal[on_floor], [[0, 0, 1]] * on_floor.sum(),
                               atol=1e-6)
    # parts: the same pixels, the same parts
    np.testing.assert_array_equal(gb.part_id[alone.hit], alone.part_id[alone.hit])
    assert set(np.unique(gb.part_id[~alone.hit])) <= {-1, floor_id}
    # shadows: the part shades the floor where a ray towards the light meets it
    vis = gb.visibility[0][on_floor]
    truth = floor_shadow_truth(part, gb.position[on_floor].astype(float))
    assert (truth == 0).sum() > 100  # a real shadow in view
    assert np.mean(vis != truth) < SHADOW_MISMATCH
    lo, hi = part.bounds
    xy = gb.position[on_floor][:, :2]
    far = np.any((xy < lo[:2] - 15.0) | (xy > hi[:2] + 15.0), axis=1)  # beyond any shadow
    assert far.sum() > 100 and np.all(vis[far] == 1)
    near = (truth == 0) & ~np.any((xy < lo[:2] - 1) | (xy > hi[:2] + 8), axis=1)
    assert near.sum() > 50 and np.mean(vis[near] == 0) > 1 - SHADOW_MISMATCH


# -- booth walls ------------------------------------------------------------------------------

def test_booth_walls_stand_on_the_floor_edges_facing_in(part):
    floored, names = cad.with_floor(part, part.part_names, size_factor=3.0)
    mesh, names = cad.with_booth_walls(floored, names, height_factor=0.5)
    assert names == (*part.part_names, "floor", "wall") == mesh.part_names
    walls = mesh.part_ids == len(names) - 1
    assert walls.sum() == 6 and set(mesh.face_ids[walls]) == {floored.face_ids.max() + k for k in (1, 2, 3)}
    lo, hi = (np.asarray(b) for b in floored.bounds)
    v = mesh.vertices[np.unique(mesh.triangles[walls])]
    side = hi[0] - lo[0]
    np.testing.assert_allclose([v[:, 2].min(), v[:, 2].max()], [lo[2], lo[2] + 0.5 * side])
    np.testing.assert_allclose(v[:, :2].min(0), lo[:2])
    np.testing.assert_allclose(v[:, :2].max(0), hi[:2])
    centre = (lo + hi) / 2
    tri = mesh.vertices[mesh.triangles[walls]]
    winding = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    inward = centre - tri.mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", winding, inward) > 0)  # every wall faces the cabin
    assert not np.any(np.all(tri[:, :, 1] < centre[1] - 1e-9, axis=1))  # open towards -y
    idx = np.unique(mesh.triangles[walls])
    n = mesh.normals[idx]
    assert np.allclose(np.linalg.norm(n, axis=1), 1) and np.allclose(n[:, 2], 0)
    assert np.allclose(mesh.tangents[idx][:, 2], 0)  # tangents horizontal
    np.testing.assert_array_equal(mesh.vertices[: floored.n_vertices], floored.vertices)


def test_bad_walls_are_refused(part):
    with pytest.raises(ValueError, match="stand on the floor"):
        cad.with_booth_walls(part, part.part_names)
    floored, names = cad.with_floor(part, part.part_names)
    with pytest.raises(ValueError, match="already a part name"):
        cad.with_booth_walls(floored, names, name="red_cube")
    with pytest.raises(ValueError, match="height_factor"):
        cad.with_booth_walls(floored, names, height_factor=0.0)


@pytest.mark.parametrize("compiled", [True, False])
def test_walls_in_the_gbuffer_take_and_cast_shadows(part, compiled):
    floored, names = cad.with_floor(part, part.part_names)
    mesh, names = cad.with_booth_walls(floored, names)
    lo, hi = mesh.bounds
    centre = (lo + hi) / 2
    cam = cad.Camera(eye=(centre[0], lo[1] - 10.0, hi[2] * 0.8), target=tuple(centre), fov_deg=60,
                     width=160, height=120)
    low_sun = cad.DirectionalLight((1.0, 0.6, -0.6))  # over the left wall onto the floor
    gb = cad.raycast(mesh, cam, [low_sun], compiled=compiled)
    floor_id, wall_id = names.index("floor"), names.index("wall")
    on_wall = gb.hit & (gb.part_id == wall_id)
    on_floor = gb.hit & (gb.part_id == floor_id)
    assert on_wall.sum() > 0.2 * gb.hit.size and on_floor.sum() > 0.1 * gb.hit.size
    x = gb.position[..., 0]
    near_left = on_floor & (x < lo[0] + 0.2 * (hi[0] - lo[0]))
    vis = gb.visibility[0]
    assert near_left.sum() > 50 and np.mean(vis[near_left] == 0) > 0.95  # the left wall's shadow
    back = on_wall & (gb.position[..., 1] > hi[1] - 1e-3)
    assert back.any() and (vis[back] == 1).any()  # the sun reaches the back wall's inside
    assert np.all(np.isfinite(gb.light_scale)) and np.all(np.isfinite(gb.theta_i))
