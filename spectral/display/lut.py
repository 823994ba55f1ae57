"""LUT method: a 3-D table of linear drives, precomputed with an exact method, fast lookup.

Table space
-----------
Not XYZ itself: with u = t / (W − B) (black-subtracted XYZ relative to the black-
subtracted white, every in-gamut u in [0, 1]³) the axes are

    c1 = u_X / S,  c2 = u_Y / S,  s = S / 3,   S = u_X + u_Y + u_Z,

and the table stores q = a / S. The c axes are warped piecewise linearly so that the
white's c = 1/3 falls on a node (white -> all ones exactly at any size).

Both exact methods are positively homogeneous where no drive sits at 1 (a(λt) = λ a(t):
pyramids with apex at black), so q depends on (c1, c2) only and is piecewise affine in
them: the lookup (tetrahedral, piecewise affine) is exact inside every cell no pyramid
boundary crosses, dark
colours keep full relative precision (a plain XYZ cube would blur all the pyramids that
meet at black), and the s axis only matters where upper bounds bite.

Nodes outside the gamut take the matrix-switching extension (the least violated
pyramid's affine map, unclipped): on the gamut surface every colour has a single drive
vector, so this joins both exact methods continuously across the boundary, and it stays
bounded where an equality-only solution would blow up (near-parallel
primaries). The dispatcher maps or clips colours before lookup and clips after.
Built tables are cached per (profile content, size, base method).
"""

from __future__ import annotations

import numpy as np

from spectral.core.errors import SpectralError
from spectral.display.gamut import profile_zonotope

LUT_BASES = ("spectral", "matrix-switching")
_S_MIN = 1e-6
#: smallest normal float32: below it a colour is black for the lookup (q · S ≈ 0)
_S_NORMAL = np.finfo(np.float32).tiny
_CHUNK = 1 << 14


def _base(name: str):
    from spectral.display import matrix_switching, spectral_method

    funcs = {
        "spectral": spectral_method.linear_drive,
        "matrix-switching": matrix_switching.linear_drive,
    }
    if name not in funcs:
        raise SpectralError(f"LUT base method {name!r} unknown; known: {', '.join(LUT_BASES)}")
    return funcs[name]


def build_table(profile, size: int = 33, base: str = "spectral") -> np.ndarray:
    """Table q (size, size, size, P) float32 over (c1, c2, s) (module docstring)."""
    if not isinstance(size, int | np.integer) or not 2 <= size <= 129:
        raise SpectralError(f"lut_size must be an integer in 2..129, got {size!r}")
    g = np.linspace(0.0, 1.0, size)
    gc = np.interp(np.arange(size), *_warp(size)[::-1])
    c1, c2, s = np.meshgrid(gc, gc, g, indexing="ij")
    S = np.maximum(3.0 * s, _S_MIN)
    u = np.stack([c1 * S, c2 * S, (1.0 - c1 - c2) * S], axis=-1).reshape(-1, 3)
    t = u * (profile.white - profile.black_XYZ())
    inside = profile_zonotope(profile).contains(t)
    a = np.empty((len(t), profile.n_primaries))
    a[inside] = _base(base)(t[inside], profile)
    a[~inside] = _base("matrix-switching")(t[~inside], profile)
    return (a / S.reshape(-1, 1)).reshape(size, size, size, -1).astype(np.float32)


def cached_table(profile, size: int = 33, base: str = "spectral") -> np.ndarray:
    """:func:`build_table`, kept on the profile object (``profile.lut_tables``) per (size, base).

    The profile is immutable, so the table is one of its derived data, like its gamut
    zonotope; whoever keeps the profile (the pipeline's memo) keeps its tables.
    """
    key = (int(size), base)
    tables = profile.lut_tables
    if key not in tables:
        tables[key] = build_table(profile, size, base)  # ~1 s; a race builds it twice, harmlessly
    return tables[key]


def _warp(n: int) -> tuple[list, list]:
    """Chromaticity axis c -> node index, piecewise linear so that white (c = 1/3) is a node."""
    return [0.0, 1.0 / 3.0, 1.0], [0.0, float(round((n - 1) / 3)), float(n - 1)]


def lookup(table: np.ndarray, t: np.ndarray, span: np.ndarray,
           use_kernel: bool = True) -> np.ndarray:
    """Table lookup: black-subtracted XYZ t (N, 3), span = W − B (3,) -> drives (N, P) float32.

    ``use_kernel``: the compiled kernel :func:`spectral.render.kernels.lut_rows` (same arithmetic,
    one pass per pixel, threads over pixel blocks) when numba is there; False forces the
    numpy reference below. Non-finite t gives NaN rows in the kernel (the caller masks them).
    """
    from spectral.render import kernels

    if use_kernel and kernels.AVAILABLE:
        t = np.ascontiguousarray(t, dtype=float)
        out = np.empty((len(t), table.shape[-1]), np.float32)
        kernels.run_blocks(kernels.lut_rows, len(t), np.ascontiguousarray(table, np.float32),
                           t, np.asarray(span, np.float32), out)
        return out
    out = np.empty((len(t), table.shape[-1]), np.float32)
    for i in range(0, len(t), _CHUNK):  # chunks keep the temporaries in cache
        out[i:i + _CHUNK] = _lookup_chunk(table, t[i:i + _CHUNK], span)
    return out


def _axis(c: np.ndarray, n: int, warp: bool) -> tuple[np.ndarray, np.ndarray]:
    """Cell index (int32) and fraction (float32) of coordinates c in [0, 1] on n nodes."""
    if warp:  # the piecewise-linear warp of _warp, written out (cheaper than np.interp)
        k = np.float32(_warp(n)[1][1])
        x = np.where(c < 1 / 3, c * (3 * k), k + (c - np.float32(1 / 3)) * (1.5 * (n - 1 - k)))
    else:
        x = c * np.float32(n - 1)
    x = np.clip(x, 0, n - 1).astype(np.float32, copy=False)
    i = np.minimum(x.astype(np.int32), n - 2)
    return i, x - i


def _lookup_chunk(table: np.ndarray, t: np.ndarray, span: np.ndarray) -> np.ndarray:
    n = table.shape[0]
    u = np.asarray(t, np.float32) / span.astype(np.float32)
    np.maximum(u, 0, out=u)
    S = u.sum(axis=1)
    inv = 1 / np.where(S >= _S_NORMAL, S, 1)  # denormal S: 1/S would overflow to inf
    (ix, fx), (iy, fy) = _axis(u[:, 0] * inv, n, True), _axis(u[:, 1] * inv, n, True)
    iz, fz = _axis(S / 3, n, False)
    flat = table.reshape(n * n * n, -1)
    base = (ix * n + iy) * n + iz
    # Tetrahedral interpolation: walk from the cell's low corner to its high corner along
    # the axes in order of decreasing fraction; 4 corners instead of trilinear's 8, and
    # still exact wherever the table is affine (ties: either path, same value).
    big = np.where((fx >= fy) & (fx >= fz), n * n, np.where(fy >= fz, n, 1))
    small = np.where((fz <= fy) & (fz <= fx), 1, np.where(fy <= fx, n, n * n))
    hi = np.maximum(np.maximum(fx, fy), fz)
    lo = np.minimum(np.minimum(fx, fy), fz)
    mid = fx + fy + fz - hi - lo
    out = flat[base] * (1 - hi)[:, None]
    for w, idx in ((hi - mid, base + big), (mid - lo, base + (n * n + n + 1) - small),
                   (lo, base + (n * n + n + 1))):
        corner = flat[idx]
        corner *= w[:, None]
        out += corner
    out *= S[:, None]
    return out


def linear_drive(
    t: np.ndarray, profile, spectra=None, *, lut_size: int = 33, lut_base: str = "spectral", **_
) -> np.ndarray:
    """Linear drives (N, P) by table lookup (``spectra`` is ignored: the table is spectrum-free).

    Each lookup is checked by recomposing its colour (one (P, 3) matmul): where a cell is
    crossed by a pyramid boundary the piecewise-affine lookup can miss the colour (near-
    degenerate primaries: ΔE00 ≈ 4 on a 33³ table), and those few colours are solved with
    the table's exact base method instead.
    """
    table = cached_table(profile, lut_size, lut_base)
    a = lookup(table, t, profile.white - profile.black_XYZ())
    bad = _recompose_misses(a, t, profile)
    if bad.any():
        a[bad] = _base(lut_base)(t[bad], profile, None)
    return a


#: a lookup whose recomposed colour misses by more than this share of the colour's own
#: magnitude (plus a floor of the white's) falls back to the exact method
_RECOMPOSE_RTOL, _RECOMPOSE_FLOOR = 2e-4, 1e-6


def _recompose_misses(a: np.ndarray, t: np.ndarray, profile) -> np.ndarray:
    """(N,) bool: lookups whose drives, clipped to [0, 1], do not recompose ``t``."""
    P = profile.primaries_XYZ().astype(a.dtype, copy=False)
    err = np.abs(np.clip(a, 0.0, 1.0) @ P - t).max(axis=1)
    scale = np.abs(t).max(axis=1) + _RECOMPOSE_FLOOR * float(np.abs(profile.white).max())
    return err > _RECOMPOSE_RTOL * scale
