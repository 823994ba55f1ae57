"""Compiled per-pixel kernels for the interactive path: relight and sRGB display of the
pixels that show a part, in one pass each, in parallel threads.

They compute exactly what :func:`spectral.relight.relight` and
:func:`spectral.colorimetry.XYZ_to_sRGB8` compute (those stay the reference; tests
compare the two), but only at the hit pixels ``index`` and without numpy temporaries:
a relight of a 1024×768 view with 18 % coverage drops from ~10 ms + ~50 ms to ~2 ms.
Without numba the functions fall back to the reference path.
"""

from __future__ import annotations

import numpy as np

from spectral import colorimetry

try:  # numba is a declared dependency; the fallback keeps the module importable without it
    import numba
except ImportError:  # pragma: no cover
    numba = None


def _relight_kernel(bands, M, index, out):
    """out[p] += M @ bands[p] for p in index. bands (P, N) f32, M (3, N) f32, out (P, 3) f32."""
    n = bands.shape[1]
    for k in numba.prange(index.size):
        p = index[k]
        x = np.float32(0.0)
        y = np.float32(0.0)
        z = np.float32(0.0)
        for j in range(n):
            c = bands[p, j]
            x += M[0, j] * c
            y += M[1, j] * c
            z += M[2, j] * c
        out[p, 0] += x
        out[p, 1] += y
        out[p, 2] += z


def _srgb8_kernel(XYZ, M, lut, index, out, oog):
    """The gamut policy of :mod:`spectral.colorimetry` and the sRGB curve, per hit pixel."""
    top = lut.size - 1
    for k in numba.prange(index.size):
        p = index[k]
        X, Y, Z = XYZ[p, 0], XYZ[p, 1], XYZ[p, 2]
        if not (np.isfinite(X) and np.isfinite(Y) and np.isfinite(Z)):
            oog[p] = True  # shown black, flagged: the policy of spectral.colorimetry
            continue
        rgb = np.empty(3, np.float32)
        for i in range(3):
            rgb[i] = M[i, 0] * X + M[i, 1] * Y + M[i, 2] * Z
        lo = min(rgb[0], min(rgb[1], rgb[2]))
        hi = max(rgb[0], max(rgb[1], rgb[2]))
        Yc = max(Y * np.float32(0.01), np.float32(0.0))
        if lo < 0:  # desaturate towards (Y, Y, Y) until no channel is negative
            t = Yc / (Yc - lo) if Yc - lo > 0 else np.float32(0.0)
            t = min(max(t, np.float32(0.0)), np.float32(1.0))
            for i in range(3):
                rgb[i] = Yc + t * (rgb[i] - Yc)
        oog[p] = lo < 0 or hi > np.float32(1.0 + 1e-6)
        for i in range(3):
            v = min(max(rgb[i], np.float32(0.0)), np.float32(1.0))
            e = lut[np.uint16(v * np.float32(top) + np.float32(0.5))]
            out[p, i] = np.uint8(e * np.float32(255.0) + np.float32(0.5))


if numba is not None:
    _relight_kernel = numba.njit(parallel=True, nogil=True, cache=True)(_relight_kernel)
    _srgb8_kernel = numba.njit(parallel=True, nogil=True, cache=True)(_srgb8_kernel)


def hit_index(hit: np.ndarray) -> np.ndarray:
    """Flat indices (K,) int64 of the True pixels of an (H, W) mask."""
    return np.flatnonzero(np.asarray(hit).ravel())


def relight_pixels(bands_by_group: dict, matrices_by_group: dict, hit: np.ndarray,
                   index: np.ndarray | None = None) -> np.ndarray:
    """XYZ (H, W, 3) float32 of the hit pixels (zero elsewhere), as :func:`spectral.relight`.

    Parameters
    ----------
    bands_by_group : {group: (H, W, N) float32}
    matrices_by_group : {group: (3, N)} relight matrices.
    hit : (H, W) bool.
    index : :func:`hit_index` of ``hit``, if the caller keeps it (it changes only with the view).
    """
    if numba is None:
        from spectral.relight import relight

        return np.ascontiguousarray(relight(bands_by_group, matrices_by_group)) * hit[..., None]
    h, w = hit.shape
    index = hit_index(hit) if index is None else index
    out = np.zeros((h * w, 3), np.float32)
    for group, bands in bands_by_group.items():
        flat = np.ascontiguousarray(bands, dtype=np.float32).reshape(h * w, -1)
        M = np.ascontiguousarray(matrices_by_group[group], dtype=np.float32)
        _relight_kernel(flat, M, index, out)
    return out.reshape(h, w, 3)


def XYZ_to_sRGB8_pixels(XYZ: np.ndarray, hit: np.ndarray, space: str = "sRGB",
                        index: np.ndarray | None = None):
    """8-bit encoded RGB and out-of-gamut mask of the hit pixels (black elsewhere).

    Same result as :func:`spectral.colorimetry.XYZ_to_sRGB8` (no adaptation) at hit pixels.

    Returns
    -------
    (rgb8 (H, W, 3) uint8, out_of_gamut (H, W) bool)
    """
    h, w = hit.shape
    if numba is None:
        linear, oog = colorimetry.XYZ_to_RGB_display(np.asarray(XYZ, np.float32), space)
        rgb = (colorimetry.encode_sRGB(linear) * 255 + 0.5).astype(np.uint8) * hit[..., None]
        return rgb, oog & hit
    flat = np.ascontiguousarray(XYZ, dtype=np.float32).reshape(h * w, 3)
    M = np.ascontiguousarray(colorimetry.XYZ_to_RGB_matrix(space) / 100.0, dtype=np.float32)
    out = np.zeros((h * w, 3), np.uint8)
    oog = np.zeros(h * w, bool)
    index = hit_index(hit) if index is None else index
    _srgb8_kernel(flat, M, colorimetry._encode_lut(), index, out, oog)
    return out.reshape(h, w, 3), oog.reshape(h, w)
