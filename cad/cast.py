"""One :func:`cad.raycast` call: the image cut into row blocks, each fully processed by a worker.

A block goes through every stage in one go (primary rays, frames and angles, shadow
rays) while its data are hot in cache, and no stage waits for the whole image. The
stage times in the stats are summed over workers (equal to wall time with one thread).
"""

from __future__ import annotations

import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from cad import coverage, kernels
from cad import terminator as smooth_surface
from cad.frames import dot, local_angles, orient_frame
from cad.lights import DirectionalLight

#: Rays per block handed to one worker (large enough to amortise Python overhead,
#: small enough that a block's temporaries stay in cache and threads balance).
BLOCK_RAYS = 32768
#: Shadow-ray origins are lifted off the surface by this fraction of the scene extent
#: (embreex fixes tnear = 0, so without it rays re-hit their own triangle: acne).
#: float32 position error in the unit-size frame is ~1e-7, far below it.
SHADOW_OFFSET = np.float32(2e-5)
#: Point-light shadow rays stop this fraction short of the light (a lamp may touch a surface).
SHADOW_TFAR_MARGIN = np.float32(1.0 - 1e-5)
#: Layout of the tracer's per-corner attribute table: position, normal, tangent, uv.
_P, _N, _T, _UV = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 11)
PER_LIGHT = ("theta_i", "phi_i", "visibility", "light_scale")
#: Output order of kernels.fill_block.
_KERNEL_OUT = ("hit", "depth", "part_id", "face_id", "position", "geometric_normal",
               "shading_normal", "tangent", "bitangent", "uv", "theta_o", "phi_o",
               "theta_i", "phi_i", "light_scale", "visibility")


def empty_gbuffer(H: int, W: int, L: int) -> dict:
    """G-buffer arrays: hit, depth and ids uninitialised (every block writes all its pixels),
    the rest zeroed and written at hits only (np.zeros maps fresh zero pages lazily, so
    pages holding only missed pixels are never touched)."""
    f32, new = np.float32, np.zeros  # new: the lazily zeroed fields
    return dict(
        hit=np.empty((H, W), bool), depth=np.empty((H, W), f32),
        part_id=np.empty((H, W), np.int32), face_id=np.empty((H, W), np.int32),
        position=new((H, W, 3), f32), geometric_normal=new((H, W, 3), f32),
        shading_normal=new((H, W, 3), f32), tangent=new((H, W, 3), f32),
        bitangent=new((H, W, 3), f32), uv=new((H, W, 2), f32),
        theta_o=new((H, W), f32), phi_o=new((H, W), f32),
        theta_i=new((L, H, W), f32), phi_i=new((L, H, W), f32),
        visibility=new((L, H, W), f32), light_scale=new((L, H, W), f32),
    )


#: Fields the kernel writes at hits only, so recycled arrays must be zeroed first.
_LAZY_ZERO = ("position", "geometric_normal", "shading_normal", "tangent", "bitangent", "uv",
              "theta_o", "phi_o") + PER_LIGHT


class BufferPool:
    """Recycles the arrays of G-buffers that nobody holds any more.

    A fresh 80 MB G-buffer costs a page fault per 4 kB on first write, as much CPU as all
    the frame arithmetic; re-rendering (orbiting, the benchmark) reuses the arrays of an
    earlier G-buffer once its last user has dropped it. ``keep`` earlier G-buffers are
    remembered (2: a caller may hold the latest one while asking for the next).

    The hit mask is never reused: later stages keep it to know which pixels an image
    covers (the pipeline keeps its hit index), so a recycled G-buffer gets a new one (cheap: one
    byte per pixel, written whole) and the old mask is only read, to clear its hits.
    """

    def __init__(self, keep: int = 2):
        self.keep = keep
        self._spares: list[dict] = []
        self._lock = threading.Lock()

    @staticmethod
    def _free(arrays: dict) -> bool:
        # references: the dict and getrefcount's argument; any view or GBuffer still
        # alive adds one.
        return all(sys.getrefcount(arrays[k]) <= 2 for k in arrays if k != "hit")

    def take(self, H: int, W: int, L: int) -> tuple[dict, np.ndarray | None]:
        """Arrays for an (H, W) G-buffer with L lights, and the previous hit mask of
        recycled ones (None for fresh arrays)."""
        with self._lock:
            for k, spare in enumerate(self._spares):
                if spare["theta_i"].shape == (L, H, W) and self._free(spare):
                    arrays = self._spares.pop(k)
                    previous, arrays["hit"] = arrays["hit"], np.empty((H, W), bool)
                    return arrays, previous
        return empty_gbuffer(H, W, L), None

    def give(self, arrays: dict) -> None:
        """Remember the arrays of a G-buffer just handed out, for when it is dropped."""
        with self._lock:
            self._spares.append(arrays)
            del self._spares[:-self.keep]


class BlockCaster:
    """Fills a G-buffer block by block from a :class:`cad.raycast.Tracer`."""

    def __init__(self, tracer, camera, lights, *, shadows: bool = True, compiled: bool = True,
                 pool: BufferPool | None = None, cull: bool = True, terminator: bool = True):
        self.tr, self.cam, self.lights, self.shadows = tracer, camera, tuple(lights), shadows
        self.terminator = bool(terminator)  # retry self-shadowed rays (cad.terminator)
        self.compiled = compiled and kernels.fill_block is not None
        self.cull = cull and kernels.block_pixels is not None
        self._bins = None  # per block, the coverage boxes that may meet it (run() sets it)
        if self.compiled:
            self.light_table = kernels.light_table(self.lights, tracer.origin, tracer.scale)
        if self.compiled and not camera.orthographic:  # pixel offsets for kernels.pinhole_rays
            self._offsets = tuple(a.astype(np.float32) for a in camera._screen_offsets())
        self.H, self.W = camera.height, camera.width
        if pool is None:
            self.out, previous = empty_gbuffer(self.H, self.W, len(self.lights)), None
        else:
            self.out, previous = pool.take(self.H, self.W, len(self.lights))
        self.recycled = previous is not None
        n = self.H * self.W
        self._previous_hit = None if previous is None else previous.reshape(n)
        # Flat views: (H, W, ...) -> (n, ...) and per-light (L, H, W) -> (L, n).
        self.flat = {k: (v.reshape(len(v), n) if k in PER_LIGHT else v.reshape(n, *v.shape[2:]))
                     for k, v in self.out.items()}
        self._kernel_out = tuple(self.flat[k] for k in _KERNEL_OUT)
        self.eye = tracer.to_frame(camera.eye).astype(np.float32)
        self.view_dir = -camera.basis()[2]  # towards the eye, for parallel projection
        self.times = dict(coverage=0.0, primary=0.0, frames=0.0, shadow=0.0)
        self.n_shadow = self.n_cast = 0
        self._lock = threading.Lock()

    def run(self, pool: ThreadPoolExecutor) -> None:
        rows = max(1, BLOCK_RAYS // self.W)
        blocks = [(r, min(r + rows, self.H)) for r in range(0, self.H, rows)]
        if self.tr.scene is None:  # an empty mesh: every pixel is a miss
            for k, v in self.out.items():
                v[...] = {"depth": np.inf, "part_id": -1, "face_id": -1}.get(k, 0)
            return
        t0 = time.perf_counter()
        if self.cull:
            self._boxes = coverage.triangle_boxes(self.tr, self.cam)
            if self._boxes is not None:
                self._bins = coverage.bin_boxes(self._boxes, rows, len(blocks))
        self.times["coverage"] = (time.perf_counter() - t0) * 1e3
        for _ in pool.map(self._block, enumerate(blocks)):  # re-raises worker exceptions here
            pass

    def _write_misses(self, sl: slice) -> None:
        f = self.flat
        f["hit"][sl], f["depth"][sl], f["part_id"][sl], f["face_id"][sl] = False, np.inf, -1, -1

    def _pixels(self, k: int, r0: int, r1: int):
        """Flat indices of the pixels of block k (rows [r0, r1)) worth a primary ray, or None
        for all of them (:mod:`cad.coverage`)."""
        if self._bins is None:
            return None
        order, starts = self._bins
        pix = np.empty((r1 - r0) * self.W, np.int64)
        n = kernels.block_pixels(self._boxes, order[starts[k]:starts[k + 1]], r0, r1, self.W, pix)
        return pix[:n]

    def _rays(self, r0: int, r1: int, pix):
        """Float32 rays of rows [r0, r1) (of pixels ``pix`` only, unless None) in the unit
        frame (compiled for pinhole cameras)."""
        if not (self.compiled and not self.cam.orthographic):
            o, d = self.cam.ray_rows(r0, r1, self.tr.origin, self.tr.scale)
            if pix is None:
                return o, d
            local = pix - r0 * self.W
            return tuple(a if len(a) == 1 else np.ascontiguousarray(a[local]) for a in (o, d))
        xs, ys = self._offsets
        if pix is None:
            d = np.empty(((r1 - r0) * self.W, 3), np.float32)
            kernels.pinhole_rays(xs, ys[r0:r1], *self.cam.basis(), d)
        else:
            d = np.empty((len(pix), 3), np.float32)
            kernels.pinhole_rays_at(xs, ys, pix, *self.cam.basis(), d)
        return np.broadcast_to(self.eye, d.shape), d

    def _block(self, item) -> None:
        t0 = time.perf_counter()
        k, (r0, r1) = item
        base, sl, f, tr = r0 * self.W, slice(r0 * self.W, r1 * self.W), self.flat, self.tr
        pix = self._pixels(k, r0, r1)
        n_cast = (r1 - r0) * self.W if pix is None else len(pix)
        res = tr.scene.run(*self._rays(r0, r1, pix), output=1) if n_cast else None
        t1 = time.perf_counter()
        if pix is None:
            pix = np.arange(base, base + n_cast)
        self._write_misses(sl)  # the cast pixels are rewritten below
        if self.compiled and self.recycled:  # zero what the previous frame hit and this misses
            prim = res["primID"] if n_cast else np.zeros(0, np.int32)
            kernels.clear_hits(base, base + (r1 - r0) * self.W, pix, prim, self._previous_hit,
                               self._kernel_out)
        elif self.recycled:  # warm pages: zeroing the block is a cheap memset
            for key in _LAZY_ZERO:
                (f[key][:, sl] if key in PER_LIGHT else f[key][sl]).fill(0)
        jobs, self_hits = [], None
        if n_cast and self.compiled:
            jobs = self._frames_compiled(pix, res)
            self_hits = (pix, res["primID"], res["u"], res["v"])
        elif n_cast:
            prim = res["primID"]
            local = np.flatnonzero(prim >= 0)
            tri, idx = prim[local], pix[local]
            f["hit"][idx] = True
            f["depth"][idx] = res["tfar"][local] * np.float32(tr.scale)
            f["part_id"][idx], f["face_id"][idx] = tr.part_ids[tri], tr.face_ids[tri]
            jobs = self._frames_numpy(idx, tri, res["u"][local], res["v"][local])
            self_hits = (idx, tri, res["u"][local], res["v"][local])
        t2 = time.perf_counter()
        n_shadow = sum(self._shadow(*job, self_hits) for job in jobs)
        t3 = time.perf_counter()
        with self._lock:
            for key, dt in (("primary", t1 - t0), ("frames", t2 - t1), ("shadow", t3 - t2)):
                self.times[key] += dt * 1e3
            self.n_shadow += n_shadow
            self.n_cast += n_cast

    def _shadow(self, k: int, idx, origins, dirs, tfar, hits=None) -> int:
        """Trace light k's shadow rays of one block; returns how many (retries included).

        ``hits``: (pixels (ascending), triangles, u, v) of the block's primary hits: with the
        terminator fix on, the blocked rays are tested again (:func:`_retry`).
        """
        if not len(idx):
            return 0
        hit = self.tr.scene.run(origins, dirs, dists=tfar, query="OCCLUDED")
        blocked = np.flatnonzero(hit >= 0)
        n_rays = len(idx)
        if self.terminator and hits is not None and len(blocked):
            blocked, n_retry = self._retry(k, idx, blocked, origins, dirs, tfar, hits)
            n_rays += n_retry
        self.flat["visibility"][k, idx[blocked]] = 0
        return n_rays

    def _retry(self, k, idx, blocked, origins, dirs, tfar, hits) -> tuple:
        """(the rays still blocked, how many rays the retry cast): :mod:`cad.terminator`."""
        pix, prim, u, v = hits
        i = idx[blocked]
        j = np.searchsorted(pix, i)  # the primary hit of each blocked ray's pixel
        d = dirs if len(dirs) == 1 else dirs[blocked]
        f = self.flat
        rays = smooth_surface.retry_rays(
            origins[blocked], d, None if tfar is None else tfar[blocked],
            self.tr.corners[prim[j]], u[j], v[j], f["geometric_normal"][i],
            np.cos(f["theta_i"][k, i]), float(SHADOW_OFFSET))
        if rays is None:
            return blocked, 0
        cleared, o, dd, t = rays
        again = self.tr.scene.run(o, dd, dists=t, query="OCCLUDED") >= 0
        cleared[cleared] = ~smooth_surface.still_blocked(again)
        return blocked[~cleared], len(o)

    # -- frames and angles: compiled kernel ---------------------------------------------
    def _frames_compiled(self, pix, res: dict) -> list:
        n_lights, m, tr = len(self.lights), len(res["primID"]), self.tr
        sh = (np.empty((n_lights, m, 3), np.float32), np.empty((n_lights, m, 3), np.float32),
              np.empty((n_lights, m), np.float32), np.empty((n_lights, m), np.int64),
              np.zeros(n_lights, np.int64))
        kernels.fill_block(pix, res["primID"], res["u"], res["v"], res["tfar"], tr.part_ids,
                           tr.face_ids, tr.corners, tr.tri_normals, self.eye, self.view_dir,
                           bool(self.cam.orthographic), float(tr.scale), tr.origin,
                           self._kernel_out, self.light_table, bool(self.shadows),
                           float(SHADOW_OFFSET), float(SHADOW_TFAR_MARGIN), sh)
        jobs = []
        for k, light in enumerate(self.lights):
            count = int(sh[4][k])
            parallel = isinstance(light, DirectionalLight)  # one direction, no distance
            dirs = sh[1][k, :1] if parallel else sh[1][k, :count]
            tfar = None if parallel else sh[2][k, :count]
            jobs.append((k, sh[3][k, :count], sh[0][k, :count], dirs, tfar))
        return jobs

    # -- frames and angles: numpy reference -----------------------------------------------
    def _frames_numpy(self, idx, tri, u, v) -> list:
        u, v = u[:, None], v[:, None]
        c = self.tr.corners[tri]
        attr = (np.float32(1) - u - v) * c[:, 0] + u * c[:, 1] + v * c[:, 2]
        p = np.ascontiguousarray(attr[:, _P])
        if self.cam.orthographic:
            view = self.view_dir.astype(np.float32)[None, :]
        else:
            view = self.eye - p
            view /= np.sqrt(dot(view, view))[:, None]
        ng, n, t, b = orient_frame(self.tr.tri_normals[tri], attr[:, _N], attr[:, _T], view)
        theta_o, phi_o, _ = local_angles(view, n, t, b)
        f, tr = self.flat, self.tr
        f["position"][idx] = p * np.float32(tr.scale) + tr.origin.astype(np.float32)
        for key, val in (("geometric_normal", ng), ("shading_normal", n), ("tangent", t),
                         ("bitangent", b), ("uv", attr[:, _UV]), ("theta_o", theta_o),
                         ("phi_o", phi_o)):
            f[key][idx] = val
        return [self._light_numpy(k, light, idx, p, ng, n, t, b)
                for k, light in enumerate(self.lights)]

    def _light_numpy(self, k, light, idx, p, ng, n, t, b) -> tuple:
        dirs, dist_mm, scale = light.towards(p, self.tr.origin, self.tr.scale)
        dirs = dirs.astype(np.float32, copy=False)
        theta, phi, cos_i = local_angles(dirs, n, t, b)
        f = self.flat
        f["theta_i"][k, idx], f["phi_i"][k, idx] = theta, phi
        f["light_scale"][k, idx] = scale
        lit = cos_i > 0
        if getattr(light, "normal", None) is not None:  # behind a patch: no shadow ray
            lit &= scale > 0
        f["visibility"][k, idx] = lit
        sel = np.flatnonzero(lit) if self.shadows else np.zeros(0, np.int64)
        d = dirs if len(dirs) == 1 else dirs[sel]
        g = ng[sel]
        side = np.where(dot(g, d) < 0, -SHADOW_OFFSET, SHADOW_OFFSET)  # the light's side
        origins = np.ascontiguousarray(p[sel] + side[:, None] * g)
        tfar = None
        if np.isfinite(dist_mm).any():
            tfar = (dist_mm[sel] / np.float32(self.tr.scale) * SHADOW_TFAR_MARGIN)
            tfar = tfar.astype(np.float32)
        return k, idx[sel], origins, np.ascontiguousarray(d), tfar
