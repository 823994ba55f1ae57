"""Ray casting a mesh to a G-buffer through Embree (embreex).

Precision: the BVH is built on a copy of the mesh moved to its bounds centre and
divided by its largest extent, so float32 keeps the same relative precision for a
38 000 mm part as for a 10 mm one; results are transformed back to millimetres.

Speed: ``EmbreeScene.run`` is a single-threaded C loop that releases the GIL, and
numpy's ufuncs and gathers release it too, so every stage (primary rays, frames and
angles, shadow rays) runs over blocks of rays in a thread pool. The scene commits
(builds its BVH) lazily on the first ``run``, so :class:`Tracer` fires one warm-up ray
before any threads share it.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from embreex.mesh_construction import TriangleMesh
from embreex.rtcore_scene import EmbreeScene

from cad import kernels
from cad.frames import dot, local_angles, orient_frame
from cad.gbuffer import GBuffer
from cad.lights import DirectionalLight
from cad.mesh import Mesh

#: Rays per block handed to one worker (large enough to amortise Python overhead,
#: small enough that a block's temporaries stay in cache and threads balance).
BLOCK_RAYS = 32768
#: Shadow-ray origins are lifted off the surface by this fraction of the scene extent
#: (embreex fixes tnear = 0, so without it rays re-hit their own triangle: acne).
#: float32 position error in the unit-size frame is ~1e-7, far below it.
SHADOW_OFFSET = np.float32(2e-5)
#: Point-light shadow rays stop this fraction short of the light (a lamp may touch a surface).
SHADOW_TFAR_MARGIN = np.float32(1.0 - 1e-5)
#: Layout of the per-corner attribute table (see Tracer): position, normal, tangent, uv.
_P, _N, _T, _UV = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 11)
_PER_LIGHT = ("theta_i", "phi_i", "visibility", "light_scale")


def _check_mesh(mesh: Mesh) -> None:
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.triangles)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(
            f"mesh needs (V, 3) vertices and (T, 3) triangles, got {v.shape}, {f.shape}")
    if len(f) and (f.min() < 0 or f.max() >= len(v)):
        raise ValueError(f"triangle indices must lie in [0, {len(v)}), got [{f.min()}, {f.max()}]")
    if not np.all(np.isfinite(v)):
        raise ValueError("mesh vertices contain NaN or inf")
    for name, width in (("normals", 3), ("tangents", 3), ("uv", 2)):
        a = np.asarray(getattr(mesh, name))
        if a.shape != (len(v), width):
            raise ValueError(f"mesh.{name} must be ({len(v)}, {width}), got {a.shape}")


class Tracer:
    """A mesh with its Embree BVH, ready to be ray cast from any camera.

    Build once and pass to :func:`raycast` again and again (orbiting, relighting)
    so the BVH is not rebuilt.

    Parameters
    ----------
    mesh : cad.Mesh
    robust : bool
        Embree's robust mode (``RTC_SCENE_FLAG_ROBUST``): watertight hits on shared
        edges, no rays slipping between triangles.

    Attributes
    ----------
    origin : (3,) float64 mm, scale : float mm
        The BVH frame: ``x' = (x - origin) / scale``.
    build_ms : float, BVH build time (including Embree's lazy commit).
    """

    def __init__(self, mesh: Mesh, *, robust: bool = True):
        _check_mesh(mesh)
        t0 = time.perf_counter()
        self.mesh, self.robust = mesh, bool(robust)
        verts = np.asarray(mesh.vertices, dtype=float)
        tris = np.ascontiguousarray(mesh.triangles, dtype=np.int32)
        if len(verts):
            lo, hi = verts.min(axis=0), verts.max(axis=0)
        else:
            lo = hi = np.zeros(3)
        extent = float(np.max(hi - lo))
        self.origin = (lo + hi) / 2.0
        self.scale = extent if extent > 0 else 1.0
        unit = (verts - self.origin) / self.scale
        self._tri_normals = self._triangle_normals(unit, tris)
        self._corners = self._corner_table(mesh, unit, tris)
        self._part_ids = np.asarray(mesh.part_ids, dtype=np.int32)
        self._face_ids = np.asarray(mesh.face_ids, dtype=np.int32)
        self.scene = None
        if len(tris):
            self.scene = EmbreeScene(robust=robust)
            TriangleMesh(self.scene, np.ascontiguousarray(unit, dtype=np.float32), tris)
            one = np.zeros((1, 3), np.float32)
            self.scene.run(one, one + np.float32(1), output=1)  # commit: builds the BVH
        self.build_ms = (time.perf_counter() - t0) * 1e3

    @staticmethod
    def _triangle_normals(unit: np.ndarray, tris: np.ndarray) -> np.ndarray:
        """(T, 3) float32 unit winding normals, computed in float64; 0 for degenerate triangles."""
        a, b, c = (unit[tris[:, k]] for k in range(3))
        n = np.cross(b - a, c - a)
        length = np.linalg.norm(n, axis=1, keepdims=True)
        return np.divide(n, length, out=np.zeros_like(n), where=length > 0).astype(np.float32)

    @staticmethod
    def _corner_table(mesh: Mesh, unit: np.ndarray, tris: np.ndarray) -> np.ndarray:
        """(T, 3, 11) float32: per triangle corner, unit-frame position, normal, tangent, uv.

        One gather of this table per hit fetches everything barycentric interpolation needs.
        """
        per_vertex = np.concatenate(
            [unit, np.asarray(mesh.normals, float), np.asarray(mesh.tangents, float),
             np.asarray(mesh.uv, float)], axis=1).astype(np.float32)
        return np.nan_to_num(per_vertex, nan=0.0, posinf=0.0, neginf=0.0)[tris]

    def to_frame(self, points_mm) -> np.ndarray:
        """World mm -> BVH frame."""
        return (np.asarray(points_mm, float) - self.origin) / self.scale


def _blocks(n: int, size: int) -> list[slice]:
    return [slice(a, min(a + size, n)) for a in range(0, n, size)]


def _empty_gbuffer(H: int, W: int, L: int) -> dict:
    f32 = np.float32
    return dict(
        hit=np.zeros((H, W), bool), depth=np.full((H, W), np.inf, f32),
        part_id=np.full((H, W), -1, np.int32), face_id=np.full((H, W), -1, np.int32),
        position=np.zeros((H, W, 3), f32), geometric_normal=np.zeros((H, W, 3), f32),
        shading_normal=np.zeros((H, W, 3), f32), tangent=np.zeros((H, W, 3), f32),
        bitangent=np.zeros((H, W, 3), f32), uv=np.zeros((H, W, 2), f32),
        theta_o=np.zeros((H, W), f32), phi_o=np.zeros((H, W), f32),
        theta_i=np.zeros((L, H, W), f32), phi_i=np.zeros((L, H, W), f32),
        visibility=np.zeros((L, H, W), f32), light_scale=np.zeros((L, H, W), f32),
    )


class _Cast:
    """The state of one :func:`raycast` call: flat output views and the stages over blocks."""

    def __init__(self, tracer: Tracer, camera, lights, pool: ThreadPoolExecutor, *,
                 shadows: bool = True, compiled: bool = True):
        self.tr, self.cam, self.lights, self.pool = tracer, camera, tuple(lights), pool
        self.shadows = shadows
        self.compiled = compiled and kernels.frame_block is not None
        if self.compiled and not camera.orthographic:  # pixel offsets for kernels.pinhole_rays
            self._offsets = tuple(a.astype(np.float32) for a in camera._screen_offsets())
        self.H, self.W = camera.height, camera.width
        self.out = _empty_gbuffer(self.H, self.W, len(self.lights))
        n = self.H * self.W
        # Flat views: (H, W, ...) -> (n, ...) and per-light (L, H, W) -> (L, n).
        self.flat = {k: (v.reshape(len(v), n) if k in _PER_LIGHT else v.reshape(n, *v.shape[2:]))
                     for k, v in self.out.items()}
        self.prim = np.full(n, -1, np.int32)
        self.bary = np.zeros((n, 2), np.float32)
        self.tfar = np.zeros(n, np.float32)
        self.eye = tracer.to_frame(camera.eye).astype(np.float32)
        self.shadow_jobs: list = [[] for _ in self.lights]

    def map(self, fn, items) -> None:
        for _ in self.pool.map(fn, items):  # re-raises worker exceptions here
            pass

    # -- stage 1: primary rays -------------------------------------------------------
    def primary(self) -> None:
        rows = max(1, BLOCK_RAYS // self.W)
        self.map(self._primary_block, [(r, min(r + rows, self.H)) for r in range(0, self.H, rows)])

    def _rays(self, r0: int, r1: int):
        """Float32 rays of rows [r0, r1) in the unit frame (compiled for pinhole cameras)."""
        if not (self.compiled and not self.cam.orthographic):
            return self.cam.ray_rows(r0, r1, self.tr.origin, self.tr.scale)
        xs, ys = self._offsets
        d = np.empty(((r1 - r0) * self.W, 3), np.float32)
        kernels.pinhole_rays(xs, ys[r0:r1], *self.cam.basis(), d)
        return np.broadcast_to(self.eye, d.shape), d

    def _primary_block(self, rows) -> None:
        r0, r1 = rows
        o, d = self._rays(r0, r1)
        res = self.tr.scene.run(o, d, output=1)
        sl = slice(r0 * self.W, r1 * self.W)
        self.prim[sl] = res["primID"]
        self.bary[sl, 0], self.bary[sl, 1] = res["u"], res["v"]
        self.tfar[sl] = res["tfar"]

    # -- stage 2: frames, positions, angles -------------------------------------------
    def frames(self) -> None:
        self.hits = np.flatnonzero(self.prim >= 0)
        self.flat["hit"][self.hits] = True
        self.flat["part_id"][self.hits] = self.tr._part_ids[self.prim[self.hits]]
        self.flat["face_id"][self.hits] = self.tr._face_ids[self.prim[self.hits]]
        if self.compiled:
            self.light_table = kernels.light_table(self.lights, self.tr.origin, self.tr.scale)
            self.map(self._frame_block_compiled, _blocks(len(self.hits), BLOCK_RAYS))
        else:
            self.map(self._frame_block, _blocks(len(self.hits), BLOCK_RAYS))

    def _frame_block_compiled(self, sl: slice) -> None:
        idx, f, tr, n_lights = self.hits[sl], self.flat, self.tr, len(self.lights)
        m = len(idx)
        sh = (np.empty((n_lights, m, 3), np.float32), np.empty((n_lights, m, 3), np.float32),
              np.empty((n_lights, m), np.float32), np.empty((n_lights, m), np.int64),
              np.zeros(n_lights, np.int64))
        out = tuple(f[k] for k in ("depth", "position", "geometric_normal", "shading_normal",
                                   "tangent", "bitangent", "uv", "theta_o", "phi_o",
                                   "theta_i", "phi_i", "light_scale", "visibility"))
        view = -self.cam.basis()[2]
        kernels.frame_block(idx, self.prim, self.bary, self.tfar, tr._corners, tr._tri_normals,
                            self.eye, view, bool(self.cam.orthographic), float(tr.scale),
                            tr.origin, out, self.light_table, bool(self.shadows),
                            float(SHADOW_OFFSET), float(SHADOW_TFAR_MARGIN), sh)
        for k, light in enumerate(self.lights):
            count = int(sh[4][k])
            if count:
                dirs = sh[1][k, :1] if isinstance(light, DirectionalLight) else sh[1][k, :count]
                tfar = None if isinstance(light, DirectionalLight) else sh[2][k, :count]
                self.shadow_jobs[k].append((idx[sh[3][k, :count]], sh[0][k, :count], dirs, tfar))

    def _frame_block(self, sl: slice) -> None:
        idx = self.hits[sl]
        tri = self.prim[idx]
        u, v = self.bary[idx, 0:1], self.bary[idx, 1:2]
        c = self.tr._corners[tri]
        attr = (np.float32(1) - u - v) * c[:, 0] + u * c[:, 1] + v * c[:, 2]
        p = np.ascontiguousarray(attr[:, _P])
        view = self._view(p)
        ng, n, t, b = orient_frame(self.tr._tri_normals[tri], attr[:, _N], attr[:, _T], view)
        theta_o, phi_o, _ = local_angles(view, n, t, b)
        f, tr = self.flat, self.tr
        f["depth"][idx] = self.tfar[idx] * np.float32(tr.scale)
        f["position"][idx] = p * np.float32(tr.scale) + tr.origin.astype(np.float32)
        for key, val in (("geometric_normal", ng), ("shading_normal", n), ("tangent", t),
                         ("bitangent", b), ("uv", attr[:, _UV]), ("theta_o", theta_o),
                         ("phi_o", phi_o)):
            f[key][idx] = val
        for k, light in enumerate(self.lights):
            self._light_block(k, light, idx, p, ng, n, t, b)

    def _view(self, p: np.ndarray) -> np.ndarray:
        """Unit directions from the hits towards the eye: (n, 3), or (1, 3) if parallel."""
        if self.cam.orthographic:
            return -np.asarray(self.cam.basis()[2], np.float32)[None, :]
        w = self.eye - p
        return w / np.sqrt(dot(w, w))[:, None]

    def _light_block(self, k, light, idx, p, ng, n, t, b) -> None:
        dirs, dist_mm, scale = light.towards(p, self.tr.origin, self.tr.scale)
        dirs = dirs.astype(np.float32, copy=False)
        theta, phi, cos_i = local_angles(dirs, n, t, b)
        f = self.flat
        f["theta_i"][k, idx], f["phi_i"][k, idx] = theta, phi
        f["light_scale"][k, idx] = scale
        lit = cos_i > 0
        f["visibility"][k, idx] = lit
        if not self.shadows:
            return
        sel = np.flatnonzero(lit)
        d = dirs if len(dirs) == 1 else dirs[sel]
        g = ng[sel]
        side = np.where(dot(g, d) < 0, -SHADOW_OFFSET, SHADOW_OFFSET)  # the light's side
        origins = np.ascontiguousarray(p[sel] + side[:, None] * g)
        tfar = None
        if np.isfinite(dist_mm).any():
            tfar = dist_mm[sel] / np.float32(self.tr.scale) * SHADOW_TFAR_MARGIN
            tfar = tfar.astype(np.float32)
        self.shadow_jobs[k].append((idx[sel], origins, np.ascontiguousarray(d), tfar))

    # -- stage 3: shadow rays -----------------------------------------------------------
    def shadow(self) -> int:
        jobs = [(k, job) for k, js in enumerate(self.shadow_jobs) for job in js]
        self.map(self._shadow_block, jobs)
        return sum(len(job[1]) for _, job in jobs)

    def _shadow_block(self, item) -> None:
        k, (idx, origins, dirs, tfar) = item
        if not len(idx):
            return
        hit = self.tr.scene.run(origins, dirs, dists=tfar, query="OCCLUDED")
        self.flat["visibility"][k, idx[hit >= 0]] = 0


def raycast(mesh, camera, lights=(), *, threads: int | None = None,
            shadows: bool = True, compiled: bool = True) -> GBuffer:
    """Ray cast ``mesh`` from ``camera`` to a G-buffer, with local angles per light.

    Parameters
    ----------
    mesh : cad.Mesh or Tracer
        A :class:`Tracer` reuses its BVH (``stats["bvh_build_ms"]`` is then 0).
    camera : cad.Camera or cad.OrthographicCamera
    lights : sequence of cad.DirectionalLight / cad.PointLight
    threads : int, optional
        Worker threads (default ``os.cpu_count()``).
    shadows : bool
        Trace shadow rays; if False visibility only says whether the light is above
        the shading horizon.
    compiled : bool
        Use the numba kernel (:mod:`cad.kernels`) for frames and angles; False (or numba
        missing) runs the numpy reference (:mod:`cad.frames`), 5–10× slower.

    Returns
    -------
    cad.GBuffer
        Every field as documented there; ``stats`` holds ray counts and per-stage
        wall-clock timings in ms (``bvh_build_ms``, ``primary_rays_ms``,
        ``frames_angles_ms``, ``shadow_rays_ms``, ``total_ms``).
    """
    t_start = time.perf_counter()
    tracer = mesh if isinstance(mesh, Tracer) else Tracer(mesh)
    bvh_ms = 0.0 if mesh is tracer else tracer.build_ms
    threads = max(1, int(threads or os.cpu_count() or 1))
    lights = tuple(lights)
    times = {}
    with ThreadPoolExecutor(threads) as pool:
        cast = _Cast(tracer, camera, lights, pool, shadows=shadows, compiled=compiled)
        if tracer.scene is not None:
            for stage in ("primary", "frames", "shadow"):
                t0 = time.perf_counter()
                result = getattr(cast, stage)()
                times[stage] = (time.perf_counter() - t0) * 1e3
                if stage == "shadow":
                    n_shadow = result
        else:
            n_shadow = 0
    n_hits = int(cast.out["hit"].sum())
    stats = dict(
        bvh_build_ms=bvh_ms, primary_rays_ms=times.get("primary", 0.0),
        frames_angles_ms=times.get("frames", 0.0), shadow_rays_ms=times.get("shadow", 0.0),
        n_primary_rays=camera.width * camera.height, n_shadow_rays=int(n_shadow),
        n_hits=n_hits, n_triangles=tracer.mesh.n_triangles, n_lights=len(lights),
        threads=threads, robust=tracer.robust, compiled=cast.compiled,
    )
    stats["total_ms"] = (time.perf_counter() - t_start) * 1e3
    return GBuffer(**cast.out, light_groups=tuple(li.group for li in lights),
                   part_names=tuple(tracer.mesh.part_names), stats=stats)
