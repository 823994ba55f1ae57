"""Pinhole and orthographic cameras: primary rays and pixel footprints.

A camera's ``jitter`` (dx, dy) moves every primary ray from the pixel centre to
``(column + 0.5 + dx, row + 0.5 + dy)`` (pixels); progressive renders average passes
jittered by :func:`pixel_jitter`, a box filter over the pixel.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.stats import qmc


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v)
    if not np.isfinite(n) or n == 0:
        raise ValueError(f"direction must be a non-zero finite vector, got {v}")
    return v / n


def _check_jitter(camera) -> None:
    j = np.asarray(camera.jitter, dtype=float)
    if j.shape != (2,) or not np.all(np.abs(j) <= 0.5):
        raise ValueError(f"jitter must be 2 numbers in [-0.5, 0.5] pixels, got {camera.jitter!r}")
    object.__setattr__(camera, "jitter", (float(j[0]), float(j[1])))


def _pixel_offsets(camera, half_w: float, half_h: float) -> tuple[np.ndarray, np.ndarray]:
    """Image-plane offsets of the (jittered) pixel samples: (W,) right, (H,) up."""
    dx, dy = camera.jitter
    w, h = camera.width, camera.height
    xs = ((np.arange(w) + 0.5 + dx) / w * 2.0 - 1.0) * half_w
    ys = (1.0 - (np.arange(h) + 0.5 + dy) / h * 2.0) * half_h
    return xs, ys


def pixel_jitter(pass_index: int) -> tuple[float, float]:
    """Sub-pixel jitter (dx, dy) in [-0.5, 0.5) of render pass ``pass_index``.

    The Halton sequence in bases 2 and 3, shifted by ½ modulo 1 (Cranley–Patterson) so
    that pass 0 is the pixel centre, (0, 0), exactly: a one-pass render is the unjittered
    one. Averaging passes 0 … N-1 box-filters each pixel with low discrepancy.
    """
    if int(pass_index) != pass_index or pass_index < 0:
        raise ValueError(f"pass_index must be an integer >= 0, got {pass_index!r}")
    engine = qmc.Halton(d=2, scramble=False)
    if pass_index:
        engine.fast_forward(int(pass_index))
    dx, dy = (engine.random(1)[0] + 0.5) % 1.0 - 0.5
    return float(dx), float(dy)


@dataclass(frozen=True)
class Camera:
    """Perspective camera.

    Parameters
    ----------
    eye, target : (3,) mm
    up : (3,) approximate up direction (orthogonalised against the view direction).
    fov_deg : vertical field of view, degrees.
    width, height : image size, pixels.
    jitter : (dx, dy), pixels, each in [-0.5, 0.5]
        Offset of every primary ray from its pixel centre (x right, y down).
    """

    eye: tuple = (0.0, -100.0, 0.0)
    target: tuple = (0.0, 0.0, 0.0)
    up: tuple = (0.0, 0.0, 1.0)
    fov_deg: float = 30.0
    width: int = 640
    height: int = 480
    jitter: tuple = (0.0, 0.0)

    orthographic = False

    def __post_init__(self):
        if self.width < 1 or self.height < 1:
            raise ValueError(f"image size must be positive, got {self.width}×{self.height}")
        if not 0.1 <= self.fov_deg < 179:
            raise ValueError(f"fov_deg must be in [0.1, 179), got {self.fov_deg}")
        _check_jitter(self)
        self.basis()  # validates eye/target/up

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Orthonormal (right, true_up, forward) world vectors."""
        forward = _unit(np.subtract(self.target, self.eye))
        right = np.cross(forward, _unit(self.up))
        if np.linalg.norm(right) < 1e-9:
            raise ValueError("camera up is parallel to the view direction")
        right = _unit(right)
        return right, np.cross(right, forward), forward

    def resized(self, width: int, height: int) -> Camera:
        """The same view (and jitter) at another resolution (e.g. the quarter-resolution pass)."""
        return replace(self, width=int(width), height=int(height))

    def jittered(self, dx: float, dy: float):
        """The same camera with its rays through ``(column + 0.5 + dx, row + 0.5 + dy)``."""
        return replace(self, jitter=(dx, dy))

    def _screen_offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """Pixel-sample offsets on the image plane at unit distance: (W,), (H,)."""
        half_h = np.tan(np.radians(self.fov_deg) / 2.0)
        return _pixel_offsets(self, half_h * self.width / self.height, half_h)

    def rays(self) -> tuple[np.ndarray, np.ndarray]:
        """Primary rays, row-major from the top-left pixel.

        Returns
        -------
        origins, directions : (H*W, 3) float64; directions are unit.
        """
        right, up, forward = self.basis()
        xs, ys = self._screen_offsets()
        d = forward + xs[None, :, None] * right + ys[:, None, None] * up
        d = d.reshape(-1, 3)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        o = np.broadcast_to(np.asarray(self.eye, float), d.shape).copy()
        return o, d

    def ray_rows(self, start: int, stop: int, origin=(0.0, 0.0, 0.0), scale: float = 1.0):
        """Float32 primary rays of image rows ``[start, stop)`` in a shifted, scaled frame.

        The ray tracer works in ``x' = (x - origin) / scale`` (unit-size scene) and
        generates rays block by block in worker threads; this is :meth:`rays` for one block.

        Returns
        -------
        origins : (n, 3) float32, n = (stop - start) * width; a read-only broadcast
            of the eye (stride 0: every ray starts there), which embreex accepts.
        directions : (n, 3) float32, C-contiguous, unit.
        """
        xs, ys = (a.astype(np.float32) for a in self._screen_offsets())
        ys = ys[start:stop, None]
        # The basis is orthonormal, so |forward + x right + y up|² = 1 + x² + y²: the
        # normalisation is an outer product, and each component is two fused passes.
        inv = 1.0 / np.sqrt(np.float32(1) + xs * xs + ys * ys)
        d = np.empty((len(ys), len(xs), 3), np.float32)
        for k, (r, u, f) in enumerate(zip(*self.basis(), strict=True)):
            np.multiply(np.float32(f) + xs * np.float32(r) + ys * np.float32(u), inv, out=d[..., k])
        eye = ((np.asarray(self.eye, float) - origin) / scale).astype(np.float32)
        d = d.reshape(-1, 3)
        return np.broadcast_to(eye, d.shape), d

    def pixel_size_at(self, distance: float) -> float:
        """Edge length (mm) of one pixel's footprint at ``distance`` mm from the eye."""
        return 2.0 * float(distance) * np.tan(np.radians(self.fov_deg) / 2.0) / self.height


@dataclass(frozen=True)
class OrthographicCamera:
    """Parallel-projection camera; ``view_height`` is the visible height in mm.

    ``jitter`` as for :class:`Camera`.
    """

    eye: tuple = (0.0, -100.0, 0.0)
    target: tuple = (0.0, 0.0, 0.0)
    up: tuple = (0.0, 0.0, 1.0)
    view_height: float = 100.0
    width: int = 640
    height: int = 480
    jitter: tuple = (0.0, 0.0)

    orthographic = True
    basis = Camera.basis
    resized = Camera.resized
    jittered = Camera.jittered

    def __post_init__(self):
        if self.width < 1 or self.height < 1 or not self.view_height > 0:
            raise ValueError("orthographic camera needs positive size and view_height")
        _check_jitter(self)
        self.basis()

    def _plane_offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """Pixel-sample offsets on the eye plane, mm: (W,), (H,)."""
        half_h = self.view_height / 2.0
        return _pixel_offsets(self, half_h * self.width / self.height, half_h)

    def rays(self) -> tuple[np.ndarray, np.ndarray]:
        """Parallel primary rays: origins on the eye plane, one direction. (H*W, 3) each."""
        right, up, forward = self.basis()
        xs, ys = self._plane_offsets()
        o = np.asarray(self.eye, float) + xs[None, :, None] * right + ys[:, None, None] * up
        o = o.reshape(-1, 3)
        return o, np.broadcast_to(forward, o.shape).copy()

    def ray_rows(self, start: int, stop: int, origin=(0.0, 0.0, 0.0), scale: float = 1.0):
        """Float32 rays of rows ``[start, stop)`` in ``x' = (x - origin) / scale``.

        See :meth:`Camera.ray_rows`; here directions is (1, 3): one for all rays.
        """
        right, up, forward = self.basis()
        xs, ys = self._plane_offsets()
        ys = ys[start:stop]
        eye = (np.asarray(self.eye, float) - origin) / scale
        o = eye + (xs[None, :, None] * right + ys[:, None, None] * up) / scale
        o = np.ascontiguousarray(o.reshape(-1, 3), dtype=np.float32)
        return o, forward.astype(np.float32)[None, :].copy()

    def pixel_size_at(self, distance: float) -> float:
        """Footprint (mm) of one pixel; independent of distance for parallel projection."""
        return self.view_height / self.height
