"""Ray casting a mesh to a G-buffer through Embree (embreex).

Precision: the BVH is built on a copy of the mesh moved to its bounds centre and
divided by its largest extent, so float32 keeps the same relative precision for a
38 000 mm part as for a 10 mm one; results are transformed back to millimetres.

Speed: ``EmbreeScene.run`` is a single-threaded C loop that releases the GIL, and so
do numpy and the numba kernel of :mod:`cad.kernels`, so blocks of rows go through all
stages (primary rays, frames and angles, shadow rays) in a thread pool
(:mod:`cad.cast`). The scene commits (builds its BVH) lazily on the first ``run``, so
:class:`Tracer` fires one warm-up ray before any threads share it.

GIL: embreex's ``TriangleMesh`` copies the buffers element by element through Python
indexing, holding the GIL (~1.3 µs per triangle: 95 ms for 71 k triangles, a frozen GUI
thread), and the commit holds it too. Large meshes are therefore added as several geometries
of at most ``BVH_CHUNK_TRIANGLES`` with a GIL switch between them; one BVH is still built over
all of them, and ``run`` maps (geomID, primID) back to the mesh's triangle index.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from embreex.mesh_construction import TriangleMesh
from embreex.rtcore_scene import EmbreeScene

from cad.cast import BlockCaster, BufferPool
from cad.gbuffer import GBuffer
from cad.mesh import Mesh

# Triangles per embreex geometry: ~20 ms of GIL per chunk on this machine type.
BVH_CHUNK_TRIANGLES = 16384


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
    buffers : BufferPool
        Arrays of earlier G-buffers, reused once their users have dropped them.
    """

    def __init__(self, mesh: Mesh, *, robust: bool = True):
        _check_mesh(mesh)
        t0 = time.perf_counter()
        self.mesh, self.robust = mesh, bool(robust)
        self.buffers = BufferPool()  # G-buffer arrays recycled between raycast calls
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
        self.tri_normals = self._triangle_normals(unit, tris)
        self.corners = self._corner_table(mesh, unit, tris)
        self.part_ids = np.asarray(mesh.part_ids, dtype=np.int32)
        self.face_ids = np.asarray(mesh.face_ids, dtype=np.int32)
        self.scene = None
        if len(tris):
            self.scene = _build_scene(np.ascontiguousarray(unit, dtype=np.float32), tris, robust)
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


class _ChunkedScene:
    """An EmbreeScene of several geometries whose hits index the one mesh they came from."""

    def __init__(self, scene: EmbreeScene, starts: np.ndarray):
        self.embree, self.starts = scene, starts  # starts[g]: first mesh triangle of geometry g

    def run(self, *args, **kwargs):
        res = self.embree.run(*args, **kwargs)
        if isinstance(res, dict):  # output=1: primID is per geometry; misses stay -1
            prim, geom = res["primID"], res["geomID"]
            res["primID"] = np.where(prim >= 0, prim + self.starts[np.maximum(geom, 0)],
                                     -1).astype(np.int32)
        return res  # OCCLUDED answers a geomID: >= 0 for a hit either way


def _build_scene(unit: np.ndarray, tris: np.ndarray, robust: bool,
                 chunk: int | None = None):
    """An embree scene of the triangles, committed; chunked (see the module notes) if large."""
    chunk = int(chunk or BVH_CHUNK_TRIANGLES)
    scene = EmbreeScene(robust=robust)
    starts = np.arange(0, len(tris), chunk, dtype=np.int32)
    if len(starts) == 1:
        TriangleMesh(scene, unit, tris)
    else:
        for s in starts:
            used, local = np.unique(tris[s:s + chunk], return_inverse=True)
            TriangleMesh(scene, np.ascontiguousarray(unit[used]),
                         local.reshape(-1, 3).astype(np.int32))
            time.sleep(0)  # hand the GIL to any waiting thread (a GUI) between chunks
    one = np.zeros((1, 3), np.float32)
    scene.run(one, one + np.float32(1), output=1)  # commit: builds the BVH
    return scene if len(starts) == 1 else _ChunkedScene(scene, starts)


def raycast(mesh, camera, lights=(), *, threads: int | None = None,
            shadows: bool = True, compiled: bool = True, cull: bool = True,
            terminator: bool = True) -> GBuffer:
    """Ray cast ``mesh`` from ``camera`` to a G-buffer, with local angles per light.

    Parameters
    ----------
    mesh : cad.Mesh or Tracer
        A :class:`Tracer` reuses its BVH (``stats["bvh_build_ms"]`` is then 0).
    camera : cad.Camera or cad.OrthographicCamera
        Its ``jitter`` moves every primary ray off the pixel centre (:func:`cad.pixel_jitter`).
    lights : sequence of cad.DirectionalLight / cad.PointLight
        Area lights (:data:`cad.AREA_LIGHTS`) enter as their point samples
        (``light.samples(count, start)``), one set per progressive pass.
    threads : int, optional
        Worker threads (default ``os.cpu_count()``).
    shadows : bool
        Trace shadow rays; if False visibility only says whether the light is above
        the shading horizon.
    terminator : bool
        Shadow rays that the flat triangles themselves block are retried from the smooth
        surface the vertex normals imply (Hanika 2021, :mod:`cad.terminator`): no jagged
        self-shadowing where the shading normal faces the light and the triangle does not.
        False: every shadow ray from the flat hit point only (lifted by
        :data:`cad.cast.SHADOW_OFFSET` either way). ``n_shadow_rays`` counts the retries.
    compiled : bool
        Use the numba kernel (:mod:`cad.kernels`) for frames and angles; False (or numba
        missing) runs the numpy reference (:mod:`cad.frames`), 5–10× slower.
    cull : bool
        Cast primary rays only through pixels that some triangle's padded screen box
        covers (:mod:`cad.coverage`; the same G-buffer, fewer rays); False casts them all.

    Returns
    -------
    cad.GBuffer
        Every field as documented there; ``stats`` holds ray counts (``n_primary_rays``,
        ``n_primary_cast``: those actually cast, ``n_shadow_rays``, ``n_hits``,
        ``n_triangles``) and timings in ms: ``bvh_build_ms``, ``coverage_ms`` and
        ``total_ms`` wall clock; ``primary_rays_ms`` (incl. ray generation),
        ``frames_angles_ms`` (incl. writing every output), ``shadow_rays_ms`` summed over
        worker threads. ``recycled_buffers``: the arrays came from :class:`BufferPool`.
    """
    t_start = time.perf_counter()
    tracer = mesh if isinstance(mesh, Tracer) else Tracer(mesh)
    bvh_ms = 0.0 if mesh is tracer else tracer.build_ms
    threads = max(1, int(threads or os.cpu_count() or 1))
    lights = tuple(lights)
    cast = BlockCaster(tracer, camera, lights, shadows=shadows, compiled=compiled,
                       pool=tracer.buffers, cull=cull, terminator=terminator)
    with ThreadPoolExecutor(threads) as pool:
        cast.run(pool)
    tracer.buffers.give(cast.out)
    stats = dict(
        bvh_build_ms=bvh_ms, coverage_ms=cast.times["coverage"],
        primary_rays_ms=cast.times["primary"],
        frames_angles_ms=cast.times["frames"], shadow_rays_ms=cast.times["shadow"],
        n_primary_rays=camera.width * camera.height, n_primary_cast=cast.n_cast,
        n_shadow_rays=cast.n_shadow,
        n_hits=int(np.count_nonzero(cast.out["hit"])), n_triangles=tracer.mesh.n_triangles,
        n_lights=len(lights), threads=threads, robust=tracer.robust, compiled=cast.compiled,
        recycled_buffers=cast.recycled, terminator=cast.terminator,
    )
    stats["total_ms"] = (time.perf_counter() - t_start) * 1e3
    return GBuffer(**cast.out, light_groups=tuple(li.group for li in lights),
                   part_names=tuple(tracer.mesh.part_names), stats=stats)
