"""Meshes built with numpy for the ray-casting tests (exact normals, no tessellator)."""

from __future__ import annotations

import numpy as np

import cad

UNIT_TOL = 1e-5  # length / orthogonality of float32 frame vectors


def mesh_from(vertices, triangles, normals, tangents, uv=None, part=0, face=0) -> cad.Mesh:
    v = np.asarray(vertices, float)
    t = np.asarray(triangles, np.int32)
    uv = v[:, :2].copy() if uv is None else np.asarray(uv, float)
    return cad.Mesh(v, t, np.asarray(normals, float), uv, np.asarray(tangents, float),
                    np.full(len(t), part, np.int32), np.full(len(t), face, np.int32),
                    tuple(f"part{i}" for i in range(part + 1)))


def grid_plane(size=10.0, z=0.0, n=1) -> cad.Mesh:
    """A square of edge ``size`` at height z, normal +z, tangent +x; n×n cells, 2 triangles each."""
    s = np.linspace(-size / 2, size / 2, n + 1)
    x, y = np.meshgrid(s, s)
    v = np.stack([x.ravel(), y.ravel(), np.full(x.size, z)], axis=1)
    i = np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]
    i = i.ravel()
    tris = np.concatenate([np.stack([i, i + 1, i + n + 2], 1),
                           np.stack([i, i + n + 2, i + n + 1], 1)])
    return mesh_from(v, tris, np.tile([0, 0, 1.0], (len(v), 1)), np.tile([1.0, 0, 0], (len(v), 1)))


def box(lo, hi, part=0) -> cad.Mesh:
    """An axis-aligned box, 4 vertices per face (flat normals), outward winding."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    verts, tris, normals, tangents = [], [], [], []
    for axis in range(3):
        for sign in (-1, 1):
            n = np.zeros(3)
            n[axis] = sign
            a, b = (axis + 1) % 3, (axis + 2) % 3
            if sign < 0:
                a, b = b, a  # keep (a, b, n) right-handed so the winding faces outward
            centre = (lo + hi) / 2 + n * (hi - lo) / 2
            ea, eb = np.zeros(3), np.zeros(3)
            ea[a], eb[b] = (hi - lo)[a] / 2, (hi - lo)[b] / 2
            base = len(verts)
            verts += [centre - ea - eb, centre + ea - eb, centre + ea + eb, centre - ea + eb]
            tris += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
            normals += [n] * 4
            tangents += [ea / np.linalg.norm(ea)] * 4
    return mesh_from(verts, tris, normals, tangents, part=part)


def uv_sphere(radius=5.0, centre=(0, 0, 0), n_theta=48, n_phi=96) -> cad.Mesh:
    """A UV sphere with exact normals (p - c)/r and tangents ∂P/∂φ (degenerate at the poles)."""
    th = np.linspace(0, np.pi, n_theta + 1)
    ph = np.linspace(0, 2 * np.pi, n_phi + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1).reshape(-1, 3)
    tang = np.stack([-np.sin(P), np.cos(P), np.zeros_like(P)], -1).reshape(-1, 3)
    tang[np.isclose(np.sin(T).ravel(), 0)] = 0  # the poles: let the tracer fall back
    i = (np.arange(n_theta)[:, None] * (n_phi + 1) + np.arange(n_phi)[None, :]).ravel()
    tris = np.concatenate([np.stack([i, i + n_phi + 1, i + n_phi + 2], 1),
                           np.stack([i, i + n_phi + 2, i + 1], 1)])
    v = np.asarray(centre, float) + radius * n
    uv = np.stack([P.ravel(), T.ravel()], 1)
    return mesh_from(v, tris, n, tang, uv=uv)


def merged(*meshes) -> cad.Mesh:
    offsets = np.cumsum([0] + [m.n_vertices for m in meshes[:-1]])
    cat = lambda name: np.concatenate([getattr(m, name) for m in meshes])  # noqa: E731
    tris = np.concatenate([m.triangles + o for m, o in zip(meshes, offsets, strict=True)])
    parts = np.concatenate([np.full(m.n_triangles, k, np.int32) for k, m in enumerate(meshes)])
    faces = np.arange(len(tris), dtype=np.int32)
    return cad.Mesh(cat("vertices"), tris.astype(np.int32), cat("normals"), cat("uv"),
                    cat("tangents"), parts, faces, tuple(f"part{k}" for k in range(len(meshes))))


def scaled(mesh: cad.Mesh, factor: float, shift=(0, 0, 0)) -> cad.Mesh:
    return cad.Mesh(mesh.vertices * factor + shift, mesh.triangles, mesh.normals, mesh.uv,
                    mesh.tangents, mesh.part_ids, mesh.face_ids, mesh.part_names)


def top_camera(distance=50.0, fov=10.0, w=64, h=48, target=(0, 0, 0)):
    t = np.asarray(target, float)
    return cad.Camera(eye=tuple(t + (0, 0, distance)), target=tuple(t), up=(0, 1, 0),
                      fov_deg=fov, width=w, height=h)


def box_on_plane() -> cad.Mesh:
    return merged(grid_plane(100.0, n=4), box((-5, -5, 0), (5, 5, 10)))


def assert_no_nan(gb: cad.GBuffer) -> None:
    for name, arr in gb.__dict__.items():
        if isinstance(arr, np.ndarray) and arr.dtype.kind == "f":
            values = arr[..., gb.hit] if name in ("theta_i", "phi_i", "visibility",
                                                   "light_scale") else arr[gb.hit]
            assert np.all(np.isfinite(values)), name


def assert_orthonormal_right_handed(gb):
    n, t, b = (a[gb.hit].astype(float) for a in (gb.shading_normal, gb.tangent, gb.bitangent))
    for v in (n, t, b, gb.geometric_normal[gb.hit]):
        np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=UNIT_TOL)
    for a, c in ((n, t), (n, b), (t, b)):
        np.testing.assert_allclose(np.einsum("ij,ij->i", a, c), 0.0, atol=UNIT_TOL)
    np.testing.assert_allclose(np.cross(n, t), b, atol=UNIT_TOL)
