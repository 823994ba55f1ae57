"""Compiled (numba) lookup kernels: BRDF grid interpolation and the display LUT.

Each kernel repeats, operation for operation and in the same floating-point types, the
numpy reference it replaces (:mod:`spectral.brdf.interp_grid`, :mod:`spectral.display.lut`),
which tests compare it against; it only fuses the work into one pass per sample so that
no per-corner (P, 2^d) temporary is written. numba comes with cadquery; without it
(``AVAILABLE`` False) the callers use their numpy path. ``nogil=True`` lets
:func:`run_blocks` spread a call over threads; ``cache=True`` keeps the compiled code
between processes.

Non-finite query coordinates give NaN rows (the reference's index arithmetic is undefined
there; :meth:`spectral.MeasuredBRDF.evaluate` zeroes such queries before the lookup).
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - numba ships with cadquery
    numba = None

AVAILABLE = numba is not None
#: samples per thread block: fewer are not worth a thread hand-off
MIN_BLOCK = 1 << 15
_TWO_PI = 2.0 * math.pi
_INV_TWO_PI = 1.0 / _TWO_PI
_THIRD_F32 = np.float32(1 / 3)
_S_NORMAL_F32 = np.finfo(np.float32).tiny
#: queries per block of the grid kernel (its per-axis scratch rows stay in L1)
_BLOCK = 256
_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def _locate_block(q, start, m, x, a, axes, stride, k0, k1, t, u):
    """Rows a of k0, k1 (bracketing node index × stride) and t (weight of k1, float64, NaN
    for a non-finite query) for queries q[start:start + m]: :meth:`Axis.locate`.

    One axis at a time over a block, so the uniform-node loops are branch-free and
    vectorise; u is a (m,) float64 scratch row.
    """
    xsize, n, periodic, inv_step = int(axes[a, 0]), int(axes[a, 1]), axes[a, 2] != 0.0, axes[a, 3]
    if n == 1:
        for j in range(m):
            k0[a, j], k1[a, j], t[a, j] = 0, 0, 0.0
        return
    lo, top, last = x[a, 0], xsize - 1.0, xsize - 2
    if inv_step != 0.0 and periodic:
        for j in range(m):  # q - 2π floor(q/2π) as the reference writes it
            v = q[start + j] - lo
            v = v - _TWO_PI * math.floor(v * _INV_TWO_PI)
            u[j] = (v + lo - lo) * inv_step
    elif inv_step != 0.0:
        for j in range(m):
            u[j] = (q[start + j] - lo) * inv_step
    else:
        # a uniform run of nodes from the first (a measured grid before its horizon
        # extension, spectral.brdf.grazing): direct there, binary search only in the tail
        prefix_inv, prefix_end = axes[a, 4], axes[a, 5]
        for j in range(m):
            v = q[start + j]
            if periodic:
                v = v - lo
                v = v - _TWO_PI * math.floor(v * _INV_TWO_PI)
                v = v + lo
            if prefix_inv != 0.0 and lo <= v <= prefix_end:  # False for NaN
                u[j] = (v - lo) * prefix_inv
            else:
                u[j] = _unit_nonuniform(v, x, a, xsize)
    for j in range(m):
        ok = u[j] == u[j]
        uj = min(max(u[j], 0.0), top) if ok else 0.0
        k = min(int(uj), last)
        tj = min(max(uj - k, 0.0), 1.0)
        kk = k + 1
        if periodic and kk == n:
            kk = 0
        k0[a, j], k1[a, j], t[a, j] = k * stride, kk * stride, tj if ok else math.nan


def _unit_nonuniform(q, x, a, xsize):
    """Query in node units on the non-uniform nodes x[a, :xsize] (clamped), NaN for NaN."""
    if q != q:
        return q
    q = min(max(q, x[a, 0]), x[a, xsize - 1])
    lo, hi = 0, xsize  # searchsorted(x, q, side="right")
    while lo < hi:
        mid = (lo + hi) // 2
        if q < x[a, mid]:
            hi = mid
        else:
            lo = mid + 1
    k = min(max(lo - 1, 0), xsize - 2)
    return k + (q - x[a, k]) / (x[a, k + 1] - x[a, k])


def _grid_rows(start, stop, coords, axes, x, strides, scale, flat, out, nearest):
    """out[p] for p in [start, stop): multilinear (2^d corners) or nearest-node lookup.

    coords: tuple of d (P,) float64 query coordinates, one per axis; axes (d, 6) rows
    (x size, node count, periodic, 1/step or 0, 1/step of the uniform run of nodes from the
    first or 0, the run's last node); x (d, M) node arrays (periodic axes
    with their 2π extension); strides (d,) int64; scale (P,) row factors or (0,);
    flat (K, N) table; out (P, N), written whole.
    """
    d, nb, n_corners = len(coords), flat.shape[1], 1 << len(coords)
    k0 = np.empty((d, _BLOCK), np.int64)
    k1 = np.empty((d, _BLOCK), np.int64)
    t = np.empty((d, _BLOCK))
    u = np.empty(_BLOCK)
    f = np.empty((d, 2), flat.dtype)  # weights of the low / high node, in the table's type
    c_idx = np.empty(n_corners, np.int64)
    c_w = np.empty(n_corners, flat.dtype)
    acc = np.empty(nb, flat.dtype)
    has_scale = scale.shape[0] > 0
    for b0 in range(start, stop, _BLOCK):
        m = min(_BLOCK, stop - b0)
        for a in range(d):
            _locate_block(coords[a], b0, m, x, a, axes, strides[a], k0, k1, t, u)
        for j in range(m):
            p = b0 + j
            if nearest:
                idx, finite = 0, True
                for a in range(d):
                    idx += k0[a, j] if t[a, j] < 0.5 else k1[a, j]
                    finite = finite and t[a, j] == t[a, j]
                c_w[0] = scale[p] if has_scale else 1.0
                w = c_w[0] if finite else math.nan
                for k in range(nb):
                    out[p, k] = w * flat[idx, k]
                continue
            for a in range(d):
                f[a, 1] = t[a, j]  # rounded to the table's type, as t.astype(dtype)
                f[a, 0] = 1 - f[a, 1]
            if has_scale:
                c_w[0] = scale[p]
                f[0, 0] = f[0, 0] * c_w[0]
                f[0, 1] = f[0, 1] * c_w[0]
            # corners built axis by axis as the reference does (doubling the list): the
            # same products in the same order, and row-major corner order (axis 0 the
            # slowest bit), which is also the summation order
            c_idx[0], c_idx[1] = k0[0, j], k1[0, j]
            c_w[0], c_w[1] = f[0, 0], f[0, 1]
            half = 2
            for a in range(1, d):
                for i in range(half - 1, -1, -1):
                    c_idx[2 * i + 1], c_w[2 * i + 1] = c_idx[i] + k1[a, j], c_w[i] * f[a, 1]
                    c_idx[2 * i], c_w[2 * i] = c_idx[i] + k0[a, j], c_w[i] * f[a, 0]
                half *= 2
            for k in range(nb):
                acc[k] = 0
            for c in range(n_corners):
                w, row = c_w[c], c_idx[c]
                for k in range(nb):
                    acc[k] += w * flat[row, k]
            for k in range(nb):
                out[p, k] = acc[k]


def _lut_axis(c, n, warp):
    """(cell index, fraction) of a chromaticity (warp) or s coordinate, as lut._axis."""
    if warp:
        k = np.float32(round((n - 1) / 3))
        if c < _THIRD_F32:
            x = c * (np.float32(3) * k)
        else:
            x = k + (c - _THIRD_F32) * (np.float32(1.5) * (np.float32(n - 1) - k))
    else:
        x = c * np.float32(n - 1)
    x = min(max(x, np.float32(0)), np.float32(n - 1))
    if not math.isfinite(x):
        return -1, math.nan
    i = min(int(x), n - 2)
    return i, float(x) - i  # the reference's float32 - int32 is float64


def _lut_rows(start, stop, table, t, span, out):
    """Tetrahedral LUT lookup for pixels [start, stop): :func:`spectral.display.lut.lookup`.

    table (n, n, n, P) float32; t (N, 3) black-subtracted XYZ; span (3,) float32; out (N, P).
    """
    n, npri = table.shape[0], table.shape[3]
    flat = table.reshape(n * n * n, npri)
    u = np.empty(3, np.float32)
    acc = np.empty(npri, np.float64)
    diag = n * n + n + 1
    for p in range(start, stop):
        finite = True
        for a in range(3):
            finite = finite and math.isfinite(t[p, a])
            u[a] = max(np.float32(t[p, a]) / span[a], np.float32(0))
        S = u[0] + u[1] + u[2]
        inv = np.float32(1) / S if S >= _S_NORMAL_F32 else np.float32(1)  # as lut.py
        ix, fx = _lut_axis(u[0] * inv, n, True)
        iy, fy = _lut_axis(u[1] * inv, n, True)
        iz, fz = _lut_axis(S / np.float32(3), n, False)
        if not finite or ix < 0 or iy < 0 or iz < 0:
            for k in range(npri):
                out[p, k] = math.nan
            continue
        base = (ix * n + iy) * n + iz
        big = n * n if fx >= fy and fx >= fz else (n if fy >= fz else 1)
        small = 1 if fz <= fy and fz <= fx else (n if fy <= fx else n * n)
        hi = max(max(fx, fy), fz)
        lo = min(min(fx, fy), fz)
        mid = fx + fy + fz - hi - lo
        for k in range(npri):
            acc[k] = flat[base, k] * (1 - hi)
        for w, idx in ((hi - mid, base + big), (mid - lo, base + diag - small),
                       (lo, base + diag)):
            for k in range(npri):
                acc[k] += np.float32(flat[idx, k] * w)  # the reference's in-place float32 corner
        for k in range(npri):
            out[p, k] = acc[k] * S


def _fold_dphi(phi_i, phi_o, out):
    """out = |φo − φi| folded into [0, π]: :func:`spectral.angles.fold_dphi`, one pass."""
    for p in range(phi_i.shape[0]):
        d = abs(phi_o[p] - phi_i[p])
        if not d <= _TWO_PI:  # as the reference (NaN stays NaN)
            d = np.mod(d, _TWO_PI)
        out[p] = math.pi - abs(math.pi - d)


def _halfdiff_rows(start, stop, theta_i, phi_i, theta_o, phi_o, th, td, pd):
    """(θh, θd, φd folded to [0, π]) of queries [start, stop): the "halfdiff3d" grid's
    :meth:`AngleGrid.coordinates`, in one pass instead of ~40 array operations.

    :func:`spectral.angles.angles_to_half_diff`'s operations in the frame turned by −φi
    about the normal (ωi in the x-z plane: 5 sines and cosines instead of 8). θh, θd and φd
    do not change under that turn; only where h is the normal itself (θh = 0, φd
    undefined) the φd returned may differ from the reference's.
    """
    for p in range(start, stop):
        si, so = math.sin(theta_i[p]), math.sin(theta_o[p])
        wx, wz = si, math.cos(theta_i[p])
        dphi = phi_o[p] - phi_i[p]
        hx = wx + so * math.cos(dphi)
        hy = so * math.sin(dphi)
        hz = wz + math.cos(theta_o[p])
        rho = math.hypot(hx, hy)
        norm = math.hypot(rho, hz)
        th[p] = math.atan2(rho, hz)
        cp, sp = (hx / rho, hy / rho) if rho > 0 else (1.0, 0.0)
        ct, st = hz / norm, rho / norm
        x = cp * wx
        y = -sp * wx
        dx, dz = ct * x - st * wz, st * x + ct * wz
        td[p] = math.atan2(math.hypot(dx, y), dz)
        phi = abs(math.atan2(y, dx))  # the mirror fold of φd into [0, π]
        pd[p] = phi


def _all_inside(theta_i, phi_i, theta_o, phi_o, ti_max, to_max):
    """True when every θi ≤ ti_max, θo ≤ to_max and every φ is finite (NaN: False)."""
    for p in range(theta_i.shape[0]):
        if not (theta_i[p] <= ti_max and theta_o[p] <= to_max):
            return False
        if not (math.isfinite(phi_i[p]) and math.isfinite(phi_o[p])):
            return False
    return True


def _scatter_rows(start, stop, c, w, rows, out, add):
    """out[rows[j]] = c[j] w[j] (``+=`` when add) in float32 for j in [start, stop), as
    ``np.multiply(c, w[:, None], dtype=np.float32)`` assigned or added by fancy indexing
    (which would write a (P, N) temporary and then gather-scatter it). ``rows`` are
    distinct, so :func:`run_blocks` may split j over threads."""
    nb = c.shape[1]
    for j in range(start, stop):
        r, s = rows[j], w[j]
        if add:
            for k in range(nb):
                out[r, k] += np.float32(c[j, k]) * s
        else:
            for k in range(nb):
                out[r, k] = np.float32(c[j, k]) * s


def _part_pixels(pid, hit, part, out):
    """``np.flatnonzero(hit & (pid == part))`` into ``out``; returns the count."""
    n = 0
    for i in range(pid.shape[0]):
        if hit[i] and pid[i] == part:
            out[n] = i
            n += 1
    return n


def _count_lit(pix, vis):
    """How many (light, pixel) pairs of ``pix`` have vis > 0 (vis (L, n_pixels))."""
    n = 0
    for l in range(vis.shape[0]):
        for i in pix:
            n += vis[l, i] > 0
    return n


def _gather_lit(pix, vis, s, ti, pi, to, po, lit_l, p, ti_o, pi_o, to_o, po_o, w):
    """The lit samples of :func:`spectral.render.shading._lit_samples`: for each light l, each
    pixel i of ``pix`` with vis[l, i] > 0, in that order (``np.nonzero``'s)."""
    n = 0
    for l in range(vis.shape[0]):
        for i in pix:
            if vis[l, i] > 0:
                lit_l[n], p[n] = l, i
                ti_o[n], pi_o[n], to_o[n], po_o[n] = ti[l, i], pi[l, i], to[i], po[i]
                w[n] = s[l, i] * vis[l, i]
                n += 1


if numba is not None:
    _inline = numba.njit(nogil=True, cache=True, inline="always")
    _locate_block, _unit_nonuniform = _inline(_locate_block), _inline(_unit_nonuniform)
    _lut_axis = _inline(_lut_axis)
    grid_rows = numba.njit(nogil=True, cache=True)(_grid_rows)
    lut_rows = numba.njit(nogil=True, cache=True)(_lut_rows)
    fold_dphi_into = numba.njit(nogil=True, cache=True)(_fold_dphi)
    halfdiff_rows = numba.njit(nogil=True, cache=True)(_halfdiff_rows)
    all_inside = numba.njit(nogil=True, cache=True)(_all_inside)
    scatter_rows = numba.njit(nogil=True, cache=True)(_scatter_rows)
    part_pixels = numba.njit(nogil=True, cache=True)(_part_pixels)
    count_lit = numba.njit(nogil=True, cache=True)(_count_lit)
    gather_lit = numba.njit(nogil=True, cache=True)(_gather_lit)
else:  # pragma: no cover
    grid_rows = lut_rows = fold_dphi_into = halfdiff_rows = all_inside = scatter_rows = None
    part_pixels = count_lit = gather_lit = None


def _pool() -> ThreadPoolExecutor:
    global _POOL
    with _POOL_LOCK:  # evaluate() may be called from several threads at once
        if _POOL is None:
            _POOL = ThreadPoolExecutor(max(1, min(os.cpu_count() or 1, 8)),
                                       thread_name_prefix="spectral-kernels")
    return _POOL


def run_blocks(kernel, n: int, *args) -> None:
    """Call ``kernel(start, stop, *args)`` over [0, n), split across threads when large.

    The kernels release the GIL, so the blocks run in parallel; each writes only its own
    rows of the output.
    """
    workers = max(1, min(os.cpu_count() or 1, 8, n // MIN_BLOCK))
    if workers == 1:
        kernel(0, n, *args)
        return
    edges = np.linspace(0, n, workers + 1).astype(np.int64)
    futures = [_pool().submit(kernel, int(a), int(b), *args)
               for a, b in zip(edges[:-1], edges[1:], strict=True)]
    for fut in futures:
        fut.result()
