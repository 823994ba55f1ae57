"""Compiled per-pixel kernels for the interactive path: relight and sRGB display of the
pixels that show a part, in one pass each, in parallel threads.

They compute exactly what :func:`spectral.relight` and
:func:`spectral.colorimetry.XYZ_to_sRGB8` compute (those stay the reference; tests
compare the two), but only at the hit pixels ``index``, without numpy temporaries.

The relit colour is kept compact, one row per hit pixel (K, 3): a full 1024×768 XYZ
image would cost a 9.4 MB zeroed allocation per relight, as much as the kernel itself,
whereas (K, 3) rows are all written and need no clearing. The 8-bit image the monitor
shows is the one full-frame output; it is a new array on every call (the caller owns
what it gets: nothing is pooled or reused behind its back). Without numba the functions
fall back to the reference path.
"""

from __future__ import annotations

import numpy as np

from spectral.core import colorimetry

try:  # numba is a declared dependency; the fallback keeps the module importable without it
    import numba
except ImportError:  # pragma: no cover
    numba = None


def _relight_kernel(bands, M, index, out, accumulate):
    """out[k] (+)= M @ bands[index[k]]. bands (P, N) f32, M (3, N) f32, out (K, 3) f32."""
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
        if accumulate:  # later light groups add to the first one's XYZ
            out[k, 0] += x
            out[k, 1] += y
            out[k, 2] += z
        else:  # the first group writes every row (the output is uninitialised)
            out[k, 0] = x
            out[k, 1] = y
            out[k, 2] = z


#: pixels per block of :func:`_project_kernel`
_PROJECT_BLOCK = 512


def _project_kernel(bands, B, index, out, accumulate):
    """out[k] (+)= bands[index[k]] @ B. bands (P, N) f32, B (N, C) f64, out (K, C) f64.

    Per block of pixels, their band signals transposed to float64 (N, block) so that every
    product runs over the block's pixels, innermost and vectorised.
    """
    n, c = B.shape
    K = index.size
    for blk in numba.prange((K + _PROJECT_BLOCK - 1) // _PROJECT_BLOCK):
        lo = blk * _PROJECT_BLOCK
        m = min(K, lo + _PROJECT_BLOCK) - lo
        x = np.empty((n, _PROJECT_BLOCK))
        acc = np.empty(_PROJECT_BLOCK)
        for r in range(m):
            p = index[lo + r]
            for i in range(n):
                x[i, r] = bands[p, i]
        for j in range(c):
            for r in range(m):
                acc[r] = out[lo + r, j] if accumulate else 0.0
            for i in range(n):
                b = B[i, j]
                xi = x[i]
                for r in range(m):
                    acc[r] += b * xi[r]
            for r in range(m):
                out[lo + r, j] = acc[r]


def _encode8(v, lut, top):
    """Clip to [0, 1], sRGB curve through the 16-bit LUT, round to 8 bits."""
    v = min(max(v, np.float32(0.0)), np.float32(1.0))
    e = lut[np.uint16(v * np.float32(top) + np.float32(0.5))]
    return np.uint8(e * np.float32(255.0) + np.float32(0.5))


def _srgb8_pixel(X, Y, Z, M, lut, top, out, p) -> bool:
    """One pixel of :func:`_srgb8_kernel`: writes out[p] (uint8 RGB), returns out-of-gamut.
    Scalars only: a per-pixel temporary array is a heap allocation in every thread."""
    zero = np.float32(0.0)
    if not (np.isfinite(X) and np.isfinite(Y) and np.isfinite(Z)):
        out[p, 0] = out[p, 1] = out[p, 2] = 0
        return True  # shown black, flagged: the policy of spectral.colorimetry
    r = M[0, 0] * X + M[0, 1] * Y + M[0, 2] * Z
    g = M[1, 0] * X + M[1, 1] * Y + M[1, 2] * Z
    b = M[2, 0] * X + M[2, 1] * Y + M[2, 2] * Z
    lo = min(r, min(g, b))
    hi = max(r, max(g, b))
    Yc = max(Y * np.float32(0.01), zero)
    if lo < 0:  # desaturate towards (Y, Y, Y) until no channel is negative
        t = Yc / (Yc - lo) if Yc - lo > 0 else zero
        t = min(max(t, zero), np.float32(1.0))
        r = Yc + t * (r - Yc)
        g = Yc + t * (g - Yc)
        b = Yc + t * (b - Yc)
    out[p, 0] = _encode8(r, lut, top)
    out[p, 1] = _encode8(g, lut, top)
    out[p, 2] = _encode8(b, lut, top)
    return lo < 0 or hi > np.float32(1.0 + 1e-6)


def _srgb8_kernel(XYZ, M, lut, index, out, oog):
    """The gamut policy of :mod:`spectral.colorimetry` and the sRGB curve, per hit pixel.

    XYZ (K, 3) rows of the hit pixels; out (P, 3) uint8 and oog (P,) bool full frames,
    written at ``index`` only.
    """
    top = lut.size - 1
    for k in numba.prange(index.size):
        p = index[k]
        oog[p] = _srgb8_pixel(XYZ[k, 0], XYZ[k, 1], XYZ[k, 2], M, lut, top, out, p)


if numba is not None:
    _relight_kernel = numba.njit(parallel=True, nogil=True, cache=True)(_relight_kernel)
    # a few blocks: the serial twin (the same code) spares a thread-pool wake-up
    _project_kernel_serial = numba.njit(nogil=True, cache=True)(_project_kernel)
    _project_kernel = numba.njit(parallel=True, nogil=True, cache=True)(_project_kernel)
    _encode8 = numba.njit(nogil=True, cache=True, inline="always")(_encode8)
    _srgb8_pixel = numba.njit(nogil=True, cache=True, inline="always")(_srgb8_pixel)
    _srgb8_kernel = numba.njit(parallel=True, nogil=True, cache=True)(_srgb8_kernel)


def hit_index(hit: np.ndarray) -> np.ndarray:
    """Flat indices (K,) int64 of the True pixels of an (H, W) mask."""
    return np.flatnonzero(np.asarray(hit).ravel())


def relight_hits(bands_by_group: dict, matrices_by_group: dict, hit: np.ndarray,
                 index: np.ndarray | None = None) -> np.ndarray:
    """XYZ (K, 3) float32 of the hit pixels, in ``index`` order, as :func:`spectral.relight`.

    Parameters
    ----------
    bands_by_group : {group: (H, W, N) float32}
    matrices_by_group : {group: (3, N)} relight matrices.
    hit : (H, W) bool.
    index : :func:`hit_index` of ``hit``, if the caller keeps it (it changes only with the view).

    Returns
    -------
    (K, 3) float32, a new array: row k is the pixel ``index[k]`` (flat, row-major).
    """
    h, w = hit.shape
    index = hit_index(hit) if index is None else index
    if numba is None:
        from spectral.render.relight import relight

        XYZ = np.ascontiguousarray(relight(bands_by_group, matrices_by_group), np.float32)
        return XYZ.reshape(-1, 3)[index]
    out = np.empty((index.size, 3), np.float32)
    for k, (group, bands) in enumerate(bands_by_group.items()):
        flat = np.ascontiguousarray(bands, dtype=np.float32).reshape(h * w, -1)
        M = np.ascontiguousarray(matrices_by_group[group], dtype=np.float32)
        _relight_kernel(flat, M, index, out, k > 0)
    return out


def project_hits(bands_by_group: dict, matrices_by_group: dict, hit: np.ndarray,
                 index: np.ndarray | None = None) -> np.ndarray:
    """Σ_groups c @ B (K, C) float64 of the hit pixels' band signals, in ``index`` order.

    ``matrices_by_group`` : {group: (N, C)}, any C (the spectral display method's
    projections: C = P + 3). The numpy reference is ``bands.reshape(-1, N)[index] @ B``.
    """
    h, w = hit.shape
    index = hit_index(hit) if index is None else index
    out = None
    for k, (group, bands) in enumerate(bands_by_group.items()):
        flat = np.ascontiguousarray(bands, dtype=np.float32).reshape(h * w, -1)
        B = np.ascontiguousarray(matrices_by_group[group], dtype=np.float64)
        if numba is None:
            rows = flat[index].astype(np.float64) @ B
            out = rows if out is None else out + rows
            continue
        if out is None:
            out = np.empty((index.size, B.shape[1]))
        kernel = _project_kernel if index.size > 8 * _PROJECT_BLOCK else _project_kernel_serial
        kernel(flat, B, index, out, k > 0)
    return out


def scatter(rows: np.ndarray, hit: np.ndarray, index: np.ndarray | None = None) -> np.ndarray:
    """Rows (K, C) of the hit pixels as an (H, W, C) image, zero elsewhere."""
    index = hit_index(hit) if index is None else index
    out = np.zeros((hit.size, rows.shape[-1]), rows.dtype)
    out[index] = rows
    return out.reshape(hit.shape + (rows.shape[-1],))


def relight_pixels(bands_by_group: dict, matrices_by_group: dict, hit: np.ndarray,
                   index: np.ndarray | None = None) -> np.ndarray:
    """XYZ (H, W, 3) float32 of the hit pixels (zero elsewhere): :func:`relight_hits` scattered."""
    index = hit_index(hit) if index is None else index
    return scatter(relight_hits(bands_by_group, matrices_by_group, hit, index), hit, index)


def XYZ_hits_to_sRGB8(XYZ: np.ndarray, hit: np.ndarray, space: str = "sRGB",
                      index: np.ndarray | None = None):
    """8-bit encoded RGB and out-of-gamut mask from the hit pixels' XYZ rows (black elsewhere).

    Same result as :func:`spectral.colorimetry.XYZ_to_sRGB8` (no adaptation) at hit pixels.

    Parameters
    ----------
    XYZ : (K, 3) rows of the hit pixels in ``index`` order (:func:`relight_hits`).

    Returns
    -------
    (rgb8 (H, W, 3) uint8, out_of_gamut (H, W) bool), new arrays.
    """
    h, w = hit.shape
    index = hit_index(hit) if index is None else index
    if numba is None:
        return XYZ_to_sRGB8_pixels(scatter(np.asarray(XYZ, np.float32), hit, index), hit, space)
    rows = np.ascontiguousarray(XYZ, dtype=np.float32)
    M = np.ascontiguousarray(colorimetry.XYZ_to_RGB_matrix(space) / 100.0, dtype=np.float32)
    out = np.zeros((h * w, 3), np.uint8)
    oog = np.zeros(h * w, np.bool_)
    _srgb8_kernel(rows, M, colorimetry._encode_lut(), index, out, oog)
    return out.reshape(h, w, 3), oog.reshape(h, w)


def XYZ_to_sRGB8_pixels(XYZ: np.ndarray, hit: np.ndarray, space: str = "sRGB",
                        index: np.ndarray | None = None):
    """8-bit encoded RGB and out-of-gamut mask of an (H, W, 3) XYZ image's hit pixels.

    Returns
    -------
    (rgb8 (H, W, 3) uint8, out_of_gamut (H, W) bool), new arrays, black/False elsewhere.
    """
    if numba is None:
        linear, oog = colorimetry.XYZ_to_RGB_display(np.asarray(XYZ, np.float32), space)
        rgb = (colorimetry.encode_sRGB(linear) * 255 + 0.5).astype(np.uint8) * hit[..., None]
        return rgb, oog & hit
    index = hit_index(hit) if index is None else index
    rows = np.ascontiguousarray(XYZ, dtype=np.float32).reshape(-1, 3)[index]
    return XYZ_hits_to_sRGB8(rows, hit, space, index)
