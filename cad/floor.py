"""A floor under a part: the ground plane of a light booth, for its shadows and bounce."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cad.mesh import Mesh, concat_meshes


def floor_square(center, side: float, name: str = "floor") -> Mesh:
    """A square of 2 triangles centred at ``center`` (mm), edge ``side`` mm, facing +z.

    Normals +z, tangents +x (∂P/∂u), uv in [0, 1]; one part ``name``, one face (id 0).
    """
    cx, cy, z = (float(c) for c in center)
    h = side / 2.0
    vertices = np.array([[cx - h, cy - h, z], [cx + h, cy - h, z],
                         [cx + h, cy + h, z], [cx - h, cy + h, z]])
    return Mesh(vertices=vertices, triangles=np.array([[0, 1, 2], [0, 2, 3]], np.int32),
                normals=np.tile([0.0, 0.0, 1.0], (4, 1)),
                uv=np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),
                tangents=np.tile([1.0, 0.0, 0.0], (4, 1)), part_ids=np.zeros(2, np.int32),
                face_ids=np.zeros(2, np.int32), part_names=(name,), deflection=0.0)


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
