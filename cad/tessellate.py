"""``cad.tessellate``: B-rep faces to one triangle mesh with surface normals, uv and tangents.

BRepMesh meshes each part; per face the triangulation's nodes, uv and triangles are copied
out (OCP has no buffer access, so one Python call per node: about 4 µs) and the frame is
computed in numpy: normals from the surface (``ComputeNormals`` evaluates the surface at
each node's uv; reversed faces get them negated and their winding swapped), tangents from ∂P/∂u.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepLib import BRepLib_ToolTriangulatedShape
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.BRepTools import BRepTools
from OCP.GeomAbs import GeomAbs_Plane
from OCP.GeomAdaptor import GeomAdaptor_Surface
from OCP.gp import gp_Pnt, gp_Vec
from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED
from OCP.TopLoc import TopLoc_Location

from cad.mesh import Mesh
from cad.repair import subshapes
from cad.scene import Part, Scene

# |∂P/∂u| below this (relative to |∂P/∂v|, or absolute in mm) counts as degenerate (poles).
_DEGENERATE = 1e-9


@dataclass(frozen=True)
class PartMesh:
    """The triangles of one part; ``face_ids`` already offset to be unique in the scene."""

    vertices: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray
    uv: np.ndarray
    tangents: np.ndarray
    face_ids: np.ndarray
    part_index: int
    deflection: float
    time_ms: float

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])


def _transform(loc: TopLoc_Location) -> tuple[np.ndarray, np.ndarray]:
    """(3, 3) rotation-scale and (3,) translation of a location."""
    trsf = loc.Transformation()
    m = np.array([[trsf.Value(r, c) for c in range(1, 5)] for r in range(1, 4)])
    return m[:, :3], m[:, 3]


def _orthonormal_tangents(du: np.ndarray, dv: np.ndarray, n: np.ndarray) -> np.ndarray:
    """∂P/∂u made orthogonal to n and unit; ∂P/∂v, then any perpendicular, where it vanishes.

    At a sphere's pole ∂P/∂u is zero (the u lines meet in a point), so its direction says
    nothing; ∂P/∂v still gives a well-defined frame there.
    """
    t = du - np.sum(du * n, axis=1, keepdims=True) * n
    tn = np.linalg.norm(t, axis=1)
    bad = tn <= _DEGENERATE * np.maximum(1.0, np.linalg.norm(dv, axis=1))
    if np.any(bad):
        alt = dv[bad] - np.sum(dv[bad] * n[bad], axis=1, keepdims=True) * n[bad]
        an = np.linalg.norm(alt, axis=1)
        still = an <= _DEGENERATE
        if np.any(still):  # no usable derivative at all: any vector perpendicular to n
            nn = n[bad][still]
            axis = np.where(np.abs(nn[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
            alt[still] = np.cross(nn, axis)
            an[still] = np.linalg.norm(alt[still], axis=1)
        t[bad], tn[bad] = alt, an
    return t / tn[:, None]


def _derivatives(surface, uv: np.ndarray) -> np.ndarray:
    """(N, 6) ∂P/∂u and ∂P/∂v at each uv; evaluated once for a plane, where they are constant."""
    p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
    if GeomAdaptor_Surface(surface).GetType() == GeomAbs_Plane:
        surface.D1(0.0, 0.0, p, du, dv)
        return np.broadcast_to([*du.Coord(), *dv.Coord()], (len(uv), 6))
    out = np.empty((len(uv), 6))
    for i, (u, v) in enumerate(uv.tolist()):
        surface.D1(u, v, p, du, dv)
        out[i] = (*du.Coord(), *dv.Coord())
    return out


def _face_arrays(face, tri, loc: TopLoc_Location):
    """Positions, normals, uv, tangents (world frame) and triangles (0-based) of one face."""
    n_nodes, n_tris = tri.NbNodes(), tri.NbTriangles()
    if not tri.HasNormals():
        BRepLib_ToolTriangulatedShape.ComputeNormals_s(face, tri)
    surface = BRep_Tool.Surface_s(face, TopLoc_Location())  # untransformed, like the nodes
    rows = np.array([(*tri.Node(i).Coord(), *tri.Normal(i).Coord(), *tri.UVNode(i).Coord())
                     for i in range(1, n_nodes + 1)]).reshape(n_nodes, 8)
    derivs = _derivatives(surface, rows[:, 6:8])
    tris = np.array([tri.Triangle(i).Get() for i in range(1, n_tris + 1)], dtype=np.int32) - 1
    rot, shift = _transform(loc)
    pos = rows[:, 0:3] @ rot.T + shift
    # Locations are rigid in practice; normalising after the rotation also absorbs a scale.
    nrm = rows[:, 3:6] @ rot.T
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    tangents = _orthonormal_tangents(derivs[:, :3] @ rot.T, derivs[:, 3:] @ rot.T, nrm)
    if face.Orientation() == TopAbs_REVERSED:  # the material is on the other side
        tris, nrm = tris[:, [0, 2, 1]], -nrm
    return pos, nrm, rows[:, 6:8].copy(), tangents, _drop_degenerate(pos, tris)


def _drop_degenerate(pos: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Triangles of zero area (BRepMesh makes them at poles, between two nodes with the same
    position and different uv): no ray can hit them and their normal is undefined."""
    a, b, c = pos[tris[:, 0]], pos[tris[:, 1]], pos[tris[:, 2]]
    area2 = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    scale2 = np.maximum(np.sum((b - a) ** 2, axis=1), np.sum((c - a) ** 2, axis=1))
    return tris[area2 > 1e-12 * scale2]


def tessellate_part(part: Part, part_index: int, face_offset: int, deflection: float,
                    angular_deflection: float = 0.5) -> PartMesh:
    """Mesh one part at ``deflection`` mm (its old triangulation is discarded first).

    BRepMesh keeps a finer triangulation already stored on the shape when asked for a coarser
    one, so the shape is cleaned before meshing: the level asked for is the level made.
    """
    t0 = time.perf_counter()
    BRepTools.Clean_s(part.shape)
    BRepMesh_IncrementalMesh(part.shape, float(deflection), False, float(angular_deflection), True)
    chunks, n_vertices = [], 0
    for k, face in enumerate(subshapes(part.shape, TopAbs_FACE)):
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(face, loc)
        if tri is None or tri.NbTriangles() == 0:
            continue  # BRepMesh failed on this face: it stays a hole rather than the part failing
        pos, nrm, uv, tan, tris = _face_arrays(face, tri, loc)
        chunks.append((pos, nrm, uv, tan, tris + n_vertices,
                       np.full(len(tris), face_offset + k, np.int32)))
        n_vertices += len(pos)
    if not chunks:
        empty = np.empty((0, 3))
        chunks = [(empty, empty, np.empty((0, 2)), empty, np.empty((0, 3), np.int32),
                   np.empty(0, np.int32))]
    pos, nrm, uv, tan, tris, fids = (np.concatenate(c) for c in zip(*chunks, strict=True))
    return PartMesh(vertices=pos, triangles=tris.astype(np.int32), normals=nrm, uv=uv,
                    tangents=tan, face_ids=fids.astype(np.int32), part_index=part_index,
                    deflection=float(deflection), time_ms=(time.perf_counter() - t0) * 1e3)


def face_offsets(scene: Scene) -> list[int]:
    """Scene-wide index of each part's first face (face ids stay stable for any part subset)."""
    counts = [len(subshapes(p.shape, TopAbs_FACE)) for p in scene.parts]
    return [int(x) for x in np.concatenate([[0], np.cumsum(counts)[:-1]])] if counts else []


def combine(pieces: list[PartMesh], scene: Scene, deflection: float, **stats) -> Mesh:
    """Concatenate part meshes into one :class:`Mesh`; ``stats`` adds to the mesh's stats."""
    offsets = np.concatenate([[0], np.cumsum([len(p.vertices) for p in pieces])[:-1]])
    mesh = Mesh(
        vertices=np.concatenate([p.vertices for p in pieces]),
        triangles=np.concatenate([p.triangles + o for p, o in zip(pieces, offsets, strict=True)])
        .astype(np.int32),
        normals=np.concatenate([p.normals for p in pieces]),
        uv=np.concatenate([p.uv for p in pieces]),
        tangents=np.concatenate([p.tangents for p in pieces]),
        part_ids=np.concatenate([np.full(p.n_triangles, p.part_index, np.int32) for p in pieces]),
        face_ids=np.concatenate([p.face_ids for p in pieces]).astype(np.int32),
        part_names=scene.part_names,
        deflection=float(deflection),
        stats={
            "triangles": int(sum(p.n_triangles for p in pieces)),
            "triangles_per_part": {scene.parts[p.part_index].name: p.n_triangles for p in pieces},
            "tessellate_ms": float(sum(p.time_ms for p in pieces)),
            **stats,
        },
    )
    return mesh


def select_parts(scene: Scene, parts) -> list[int]:
    """Indices of the parts asked for: None (all), or part indices and/or names."""
    if parts is None:
        return list(range(len(scene.parts)))
    names = {n: i for i, n in enumerate(scene.part_names)}
    out = []
    for p in parts:
        if isinstance(p, str):
            if p not in names:
                raise KeyError(f"no part named {p!r}; parts are {list(names)}")
            out.append(names[p])
        elif not 0 <= int(p) < len(scene.parts):
            raise IndexError(f"part index {p} outside 0..{len(scene.parts) - 1}")
        else:
            out.append(int(p))
    return out


def tessellate(scene: Scene, deflection: float, angular_deflection: float = 0.5, *,
               parts=None) -> Mesh:
    """Triangulate the scene's parts into one mesh.

    Parameters
    ----------
    scene : Scene
    deflection : float
        Maximum chordal deviation between triangles and surface, mm (see
        :func:`cad.deflection_for` for the value a camera needs).
    angular_deflection : float
        Maximum angle between neighbouring triangles' normals along a curve, radians.
    parts : iterable of int or str, optional
        Part indices or names to mesh (default all). ``part_ids`` always index
        ``scene.part_names``, so ids are the same whatever subset is meshed.

    Returns
    -------
    Mesh
        ``stats`` holds ``triangles``, ``triangles_per_part`` (name -> count), ``time_ms``.
    """
    if not (np.isfinite(deflection) and deflection > 0):
        raise ValueError(f"deflection must be a positive finite length in mm, got {deflection}")
    t0 = time.perf_counter()
    offsets = face_offsets(scene)
    pieces = [tessellate_part(scene.parts[i], i, offsets[i], deflection, angular_deflection)
              for i in select_parts(scene, parts)]
    if not pieces:
        raise ValueError("no parts to tessellate")
    return combine(pieces, scene, deflection, time_ms=(time.perf_counter() - t0) * 1e3)
