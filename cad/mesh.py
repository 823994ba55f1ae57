"""The triangle mesh handed from tessellation to ray casting."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np


@dataclass(frozen=True, eq=False)
class Mesh:
    """A tessellated scene, all parts in one set of arrays (millimetres).

    Attributes
    ----------
    vertices : (V, 3) float64
        Positions in mm.
    triangles : (T, 3) int32
        Vertex indices, counter-clockwise seen from outside (the side the normals point to).
    normals : (V, 3) float64
        Unit surface normals evaluated on the CAD surface (not face-averaged).
    uv : (V, 2) float64
        Parameters of the vertex in its face's surface parameter space.
    tangents : (V, 3) float64
        Unit ∂P/∂u, orthonormalised against the normal.
    part_ids : (T,) int32
        Index into ``part_names`` of the part each triangle belongs to.
    face_ids : (T,) int32
        Index of the CAD face (unique over the whole scene) of each triangle.
    part_names : tuple of str
        Names of the parts, indexed by ``part_ids``.
    deflection : float
        Chordal deflection (mm) the mesh was made with.
    """

    vertices: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray
    uv: np.ndarray
    tangents: np.ndarray
    part_ids: np.ndarray
    face_ids: np.ndarray
    part_names: tuple[str, ...] = ()
    deflection: float = float("nan")
    stats: dict = field(default_factory=dict)

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (lo, hi), each (3,) mm."""
        return self.vertices.min(axis=0), self.vertices.max(axis=0)


def part_count(mesh: Mesh) -> int:
    """Number of parts ``part_ids`` index: ``max(part_ids) + 1`` (0 for no triangles)."""
    ids = np.asarray(mesh.part_ids)
    return int(ids.max()) + 1 if len(ids) else 0


def _named(mesh: Mesh, which: str) -> tuple[str, ...]:
    names = tuple(mesh.part_names)
    if len(names) < part_count(mesh):
        raise ValueError(f"mesh {which} has part ids up to {part_count(mesh) - 1} but "
                         f"{len(names)} part names")
    return names


def concat_meshes(a: Mesh, b: Mesh) -> Mesh:
    """One mesh of ``a`` and then ``b``: b's parts become parts ``len(a.part_names) + k``.

    b's face ids follow a's (``+ max(a.face_ids) + 1``) so they stay unique; the
    deflection and stats are a's. Both meshes must name every part their ids index
    (:class:`ValueError` otherwise).
    """
    names_a, names_b = _named(a, "a"), _named(b, "b")
    faces_a = np.asarray(a.face_ids)
    face_offset = int(faces_a.max()) + 1 if len(faces_a) else 0
    cat = lambda name: np.concatenate([np.asarray(getattr(a, name), float),  # noqa: E731
                                       np.asarray(getattr(b, name), float)])
    return replace(
        a, vertices=cat("vertices"), normals=cat("normals"), uv=cat("uv"), tangents=cat("tangents"),
        triangles=np.concatenate([a.triangles, np.asarray(b.triangles) + a.n_vertices])
        .astype(np.int32),
        part_ids=np.concatenate([a.part_ids, np.asarray(b.part_ids) + len(names_a)])
        .astype(np.int32),
        face_ids=np.concatenate([faces_a, np.asarray(b.face_ids) + face_offset]).astype(np.int32),
        part_names=names_a + names_b, stats=dict(a.stats))
