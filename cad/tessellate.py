"""``cad.tessellate``: B-rep faces to one triangle mesh with surface normals, uv and tangents.

BRepMesh meshes each part; per face the triangulation's nodes, uv and triangles are copied
out (OCP has no buffer access, so one Python call per node: about 4 µs) and the frame is
computed in numpy: normals ∂P/∂u × ∂P/∂v from the surface derivatives at each node's uv
(``ComputeNormals`` where they vanish), tangents from ∂P/∂u; reversed faces get their normals
negated and their winding swapped.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepLib import BRepLib_ToolTriangulatedShape
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.GeomAbs import GeomAbs_Plane
from OCP.GeomAdaptor import GeomAdaptor_Surface
from OCP.gp import gp_Pnt, gp_Vec
from OCP.IMeshTools import IMeshTools_Parameters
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
    brepmesh_ms: float = 0.0  # of time_ms, in BRepMesh (the rest: copying out, frames)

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


@dataclass
class _FaceNodes:
    """One face's triangulation in world coordinates, before the per-part frame arithmetic."""

    face: object
    tri: object
    rot: np.ndarray  # (3, 3) of the face's location
    pos: np.ndarray  # (n, 3)
    uv: np.ndarray  # (n, 2)
    du: np.ndarray  # (n, 3) ∂P/∂u, world
    dv: np.ndarray  # (n, 3) ∂P/∂v, world
    tris: np.ndarray  # (t, 3) local node indices, wound for the face's orientation
    reversed: bool  # the outside is against ∂P/∂u × ∂P/∂v (reversed face or mirrored)


def _face_nodes(face, tri, loc: TopLoc_Location) -> _FaceNodes:
    """Copy a face's nodes, uv and triangles out of OCCT and place them in the world."""
    n_nodes, n_tris = tri.NbNodes(), tri.NbTriangles()
    surface = BRep_Tool.Surface_s(face, TopLoc_Location())  # untransformed, like the nodes
    rows = np.array([(*tri.Node(i).Coord(), *tri.UVNode(i).Coord())
                     for i in range(1, n_nodes + 1)]).reshape(n_nodes, 5)
    derivs = _derivatives(surface, rows[:, 3:5])
    tris = np.array([tri.Triangle(i).Get() for i in range(1, n_tris + 1)], dtype=np.int32) - 1
    pos, du, dv = rows[:, :3], derivs[:, :3], derivs[:, 3:]
    rot = np.eye(3)
    if not loc.IsIdentity():
        rot, shift = _transform(loc)
        pos, du, dv = pos @ rot.T + shift, du @ rot.T, dv @ rot.T
    # The outside is along ∂P/∂u × ∂P/∂v of the placed surface, unless the face is reversed or
    # its location mirrors (a mirrored instance: the cross product then points inside).
    rev = (face.Orientation() == TopAbs_REVERSED) != (np.linalg.det(rot) < 0)
    return _FaceNodes(face, tri, rot, pos, rows[:, 3:5], du, dv,
                      tris[:, [0, 2, 1]] if rev else tris, rev)


def _fallback_normals(f: _FaceNodes, nodes: np.ndarray) -> np.ndarray:
    """World normals of the surface at some nodes of one face, from ``ComputeNormals``.

    ``ComputeNormals`` ignores the face orientation, like ∂P/∂u × ∂P/∂v; in the world the
    natural normal of a mirrored surface turns with det(R).
    """
    if not f.tri.HasNormals():
        BRepLib_ToolTriangulatedShape.ComputeNormals_s(f.face, f.tri)
    local = np.array([f.tri.Normal(int(i) + 1).Coord() for i in nodes]).reshape(-1, 3)
    return np.sign(np.linalg.det(f.rot)) * local @ f.rot.T


def _part_frames(faces: list[_FaceNodes]) -> tuple[np.ndarray, ...]:
    """Normals and tangents of all nodes of a part at once (numpy per call costs µs: batch).

    The normal is ∂P/∂u × ∂P/∂v in world coordinates, negated on reversed faces; where it
    vanishes (a sphere's poles, a cone's apex) ``ComputeNormals`` supplies it, falling back
    to higher derivatives and the neighbouring triangles.
    """
    du = np.concatenate([f.du for f in faces])
    dv = np.concatenate([f.dv for f in faces])
    n = np.cross(du, dv)
    length = np.linalg.norm(n, axis=1)
    scale = np.linalg.norm(du, axis=1) * np.linalg.norm(dv, axis=1)
    bad = length <= _DEGENERATE * np.maximum(scale, 1.0)
    if np.any(bad):
        start = 0
        for f in faces:
            stop = start + len(f.pos)
            local = np.flatnonzero(bad[start:stop])
            if len(local):
                n[start + local] = _fallback_normals(f, local)
            start = stop
        length[bad] = np.linalg.norm(n[bad], axis=1)
    n /= length[:, None]
    flip = np.concatenate([np.full(len(f.pos), -1.0 if f.reversed else 1.0) for f in faces])
    n *= flip[:, None]  # the outside is on the other side of a reversed face
    return n, _orthonormal_tangents(du, dv, n)


def _drop_degenerate(pos: np.ndarray, tris: np.ndarray, fids: np.ndarray):
    """Triangles of zero area (BRepMesh makes them at poles, between two nodes with the same
    position and different uv): no ray can hit them and their normal is undefined."""
    a, b, c = pos[tris[:, 0]], pos[tris[:, 1]], pos[tris[:, 2]]
    area2 = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    scale2 = np.maximum(np.sum((b - a) ** 2, axis=1), np.sum((c - a) ** 2, axis=1))
    keep = area2 > 1e-12 * scale2
    return tris[keep], fids[keep]


def tessellate_part(part: Part, part_index: int, face_offset: int, deflection: float,
                    angular_deflection: float = 0.5) -> PartMesh:
    """Mesh one part at ``deflection`` mm and copy the triangles out.

    BRepMesh stores its triangulation on the shape and by default keeps a finer one when asked
    for a coarser one; ``AllowQualityDecrease`` makes it re-mesh to the level asked for, and
    instances sharing one prototype (the bolts of an assembly) are meshed only once.
    """
    t0 = time.perf_counter()
    params = IMeshTools_Parameters()
    params.Deflection, params.Angle = float(deflection), float(angular_deflection)
    params.Relative, params.InParallel, params.AllowQualityDecrease = False, True, True
    BRepMesh_IncrementalMesh(part.shape, params)
    brepmesh_ms = (time.perf_counter() - t0) * 1e3
    faces, ids = [], []
    for k, face in enumerate(subshapes(part.shape, TopAbs_FACE)):
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(face, loc)
        if tri is None or tri.NbTriangles() == 0 or not BRep_Tool.IsGeometric_s(face):
            continue  # BRepMesh failed, or no surface: a hole rather than the part failing
        faces.append(_face_nodes(face, tri, loc))
        ids.append(face_offset + k)
    if not faces:
        e3 = np.empty((0, 3))
        return PartMesh(e3, np.empty((0, 3), np.int32), e3, np.empty((0, 2)), e3,
                        np.empty(0, np.int32), part_index, float(deflection), 0.0)
    starts = np.cumsum([0] + [len(f.pos) for f in faces[:-1]])
    pos = np.concatenate([f.pos for f in faces])
    tris = np.concatenate([f.tris + s for f, s in zip(faces, starts, strict=True)])
    fids = np.concatenate([np.full(len(f.tris), i, np.int32)
                           for f, i in zip(faces, ids, strict=True)])
    normals, tangents = _part_frames(faces)
    tris, fids = _drop_degenerate(pos, tris, fids)
    return PartMesh(vertices=pos, triangles=tris.astype(np.int32), normals=normals,
                    uv=np.concatenate([f.uv for f in faces]), tangents=tangents,
                    face_ids=fids.astype(np.int32), part_index=part_index,
                    deflection=float(deflection), time_ms=(time.perf_counter() - t0) * 1e3,
                    brepmesh_ms=brepmesh_ms)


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
            "brepmesh_ms": float(sum(p.brepmesh_ms for p in pieces)),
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
        ``stats`` holds ``triangles``, ``triangles_per_part`` (name -> count), ``time_ms``
        (wall time of the call), ``tessellate_ms`` (sum over parts) and ``brepmesh_ms`` (the
        part of it spent in BRepMesh).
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
