"""The triangle mesh handed from tessellation to ray casting."""

from __future__ import annotations

from dataclasses import dataclass, field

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
