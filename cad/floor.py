"""A floor under a part, and the walls around it: a light booth's cabin, for shadows and bounce.

The floor is a square under the part (:func:`with_floor`); the walls (:func:`with_booth_walls`)
stand on its back (+y) and side (±x) edges facing inwards, open towards −y, where the front
view's eye is (:mod:`cad.views`). All are one-sided Lambertian rectangles as far as the bounce
is concerned (:mod:`cad.bounce`); the ray caster sees both sides of every triangle, so a view
from behind a wall sees its unlit back.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cad.mesh import Mesh, concat_meshes


def rectangle(center, u, v, name: str = "floor") -> Mesh:
    """The rectangle ``center + s u + t v``, s, t in [-½, ½], as 2 triangles facing ``u × v``.

    Normals ``u × v / |u × v|``, tangents ``u / |u|`` (∂P/∂u), uv in [0, 1]; one part
    ``name``, one face (id 0). Vertices in the order (s, t) = (-, -), (+, -), (+, +), (-, +).
    """
    c, u, v = (np.asarray(a, float) for a in (center, u, v))
    n = np.cross(u, v)
    if not np.linalg.norm(n) > 0:
        raise ValueError(f"u and v must span a rectangle, got {u}, {v}")
    vertices = np.array([c - u / 2 - v / 2, c + u / 2 - v / 2, c + u / 2 + v / 2, c - u / 2 + v / 2])
    return Mesh(vertices=vertices, triangles=np.array([[0, 1, 2], [0, 2, 3]], np.int32),
                normals=np.tile(n / np.linalg.norm(n), (4, 1)),
                uv=np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),
                tangents=np.tile(u / np.linalg.norm(u), (4, 1)), part_ids=np.zeros(2, np.int32),
                face_ids=np.zeros(2, np.int32), part_names=(name,), deflection=0.0)


def floor_square(center, side: float, name: str = "floor") -> Mesh:
    """A square of 2 triangles centred at ``center`` (mm), edge ``side`` mm, facing +z.

    Normals +z, tangents +x (∂P/∂u), uv in [0, 1]; one part ``name``, one face (id 0).
    """
    return rectangle(center, (side, 0.0, 0.0), (0.0, side, 0.0), name)


def with_floor(mesh: Mesh, part_names, *, size_factor: float = 4.0,
               name: str = "floor") -> tuple[Mesh, tuple[str, ...]]:
    """``mesh`` standing on a square floor, and the part names with the floor's appended.

    Parameters
    ----------
    mesh : cad.Mesh, not empty
    part_names : sequence of str
        Names of the mesh's parts (indexed by ``mesh.part_ids``); ``name`` must not be one.
    size_factor : float, > 0
        Floor edge = ``size_factor`` × the larger horizontal (x, y) extent of the mesh.
    name : str
        Part name of the floor.

    Returns
    -------
    mesh : cad.Mesh
        The floor at z = the mesh's minimum z, centred under its bounding box, is part
        ``len(part_names)`` (the last), a face with id ``max(face_ids) + 1``.
    part_names : tuple of str, ``(*part_names, name)``; also ``mesh.part_names``.
    """
    names = tuple(part_names)
    if mesh.n_triangles == 0:
        raise ValueError("with_floor needs a mesh with triangles (its bounds place the floor)")
    if name in names:
        raise ValueError(f"floor name {name!r} is already a part name: {names}")
    lo, hi = mesh.bounds
    side = float(size_factor) * float(max(hi[0] - lo[0], hi[1] - lo[1]))
    if not (np.isfinite(side) and side > 0):
        raise ValueError(f"floor edge must be finite and > 0 mm (size_factor {size_factor!r} × "
                         f"extent {hi[:2] - lo[:2]}), got {side}")
    centre = ((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, lo[2])
    out = concat_meshes(replace(mesh, part_names=names), floor_square(centre, side, name))
    return out, out.part_names


#: wall height over the floor's larger edge (a viewing booth's cabin is about half as high
#: as it is wide)
WALL_HEIGHT_FACTOR = 0.5


def booth_walls(lo, hi, height: float, name: str = "wall") -> Mesh:
    """Back and side walls on the edges of the floor rectangle ``lo``–``hi`` (x, y, z mm).

    One part ``name`` of 6 triangles: the back wall at y = hi[1] facing −y (face 0), the
    left at x = lo[0] facing +x (face 1), the right at x = hi[0] facing −x (face 2), each
    from z = lo[2] up ``height`` mm; tangents horizontal, uv in [0, 1].
    """
    (x0, y0, z0), (x1, y1, _) = (tuple(map(float, b)) for b in (lo, hi))
    cx, cy, zc, up = (x0 + x1) / 2, (y0 + y1) / 2, z0 + height / 2, (0.0, 0.0, height)
    walls = [rectangle((cx, y1, zc), (x1 - x0, 0.0, 0.0), up, name),   # u × up = −y
             rectangle((x0, cy, zc), (0.0, y1 - y0, 0.0), up, name),   # +x
             rectangle((x1, cy, zc), (0.0, y0 - y1, 0.0), up, name)]   # −x
    out = concat_meshes(concat_meshes(walls[0], walls[1]), walls[2])  # faces 0, 1, 2
    return replace(out, part_ids=np.zeros(out.n_triangles, np.int32), part_names=(name,))


def with_booth_walls(mesh: Mesh, part_names, *, floor: str = "floor",
                     height_factor: float = WALL_HEIGHT_FACTOR,
                     name: str = "wall") -> tuple[Mesh, tuple[str, ...]]:
    """``mesh`` (with a floor part) inside booth walls, and the part names with the walls'.

    Parameters
    ----------
    mesh : cad.Mesh
        Must hold a part named ``floor`` (:func:`with_floor`); the walls stand on the edges
        of its bounding rectangle.
    part_names : sequence of str
        Names of the mesh's parts; ``name`` must not be one.
    height_factor : float, > 0
        Wall height = ``height_factor`` × the floor's larger edge.
    floor, name : str
        Part names of the floor (looked up) and of the walls (appended).

    Returns
    -------
    mesh : cad.Mesh
        The walls (:func:`booth_walls`) are part ``len(part_names)``, faces following the
        mesh's.
    part_names : tuple of str, ``(*part_names, name)``; also ``mesh.part_names``.
    """
    names = tuple(part_names)
    if floor not in names:
        raise ValueError(f"booth walls stand on the floor: no part {floor!r} in {names}")
    if name in names:
        raise ValueError(f"wall name {name!r} is already a part name: {names}")
    on_floor = np.asarray(mesh.part_ids) == names.index(floor)
    v = np.asarray(mesh.vertices)[np.unique(np.asarray(mesh.triangles)[on_floor])]
    if not len(v):
        raise ValueError(f"the floor part {floor!r} has no triangles")
    lo, hi = v.min(axis=0), v.max(axis=0)
    height = float(height_factor) * float(max(hi[:2] - lo[:2]))
    if not (np.isfinite(height) and height > 0):
        raise ValueError(f"wall height must be finite and > 0 mm (height_factor {height_factor!r} × "
                         f"floor extent {hi[:2] - lo[:2]}), got {height}")
    out = concat_meshes(replace(mesh, part_names=names), booth_walls(lo, hi, height, name))
    return out, out.part_names
