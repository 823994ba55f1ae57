"""LUT method: a 3-D table of linear drives, precomputed with an exact method, trilinear lookup.

Table space
-----------
Not XYZ itself: with u = t / (W − B) (black-subtracted XYZ relative to the black-
subtracted white, every in-gamut u in [0, 1]³) the axes are

    c1 = u_X / S,  c2 = u_Y / S,  s = S / 3,   S = u_X + u_Y + u_Z,

and the table stores q = a / S. The c axes are warped piecewise linearly so that the
white's c = 1/3 falls on a node (white -> all ones exactly at any size). Both exact methods are positively homogeneous where
no drive sits at 1 (a(λt) = λ a(t), pyramids with apex at black), so q depends on the
chromaticity-like (c1, c2) only and is piecewise affine in them: trilinear lookup is
exact inside every cell that no pyramid boundary crosses, dark colours keep full
relative precision (a plain XYZ cube would blur every pyramid meeting at black), and
the s axis only resolves where the upper bounds bite. Nodes outside the gamut hold
the base method's unclipped linear extension, so cells straddling the gamut boundary
interpolate sensibly; the dispatcher maps or clips colours before and after lookup.
Exterior nodes always take the matrix-switching extension (the least violated pyramid's
affine map): on the gamut surface every colour has one drive vector, so it joins both
exact methods continuously, and it stays bounded where the spectral method's
equality-only solution blows up (near-parallel primaries).
Built tables are cached per (profile content, size, base method).
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from spectral.display.gamut import profile_zonotope
from spectral.errors import SpectralError

LUT_BASES = ("spectral", "matrix-switching")
_S_MIN = 1e-6
_CACHE: OrderedDict = OrderedDict()
_CACHE_SIZE = 8


def _base(name: str):
    from spectral.display import matrix_switching, spectral_method

    funcs = {"spectral": spectral_method.linear_drive, "matrix-switching": matrix_switching.linear_drive}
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
    """:func:`build_table`, cached per (profile fingerprint, size, base)."""
    key = (profile.fingerprint, int(size), base)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    table = build_table(profile, size, base)
    _CACHE[key] = table
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return table


def _warp(n: int) -> tuple[list, list]:
    """Chromaticity axis c -> node index, piecewise linear so that white (c = 1/3) is a node."""
    return [0.0, 1.0 / 3.0, 1.0], [0.0, float(round((n - 1) / 3)), float(n - 1)]


def lookup(table: np.ndarray, t: np.ndarray, span: np.ndarray) -> np.ndarray:
    """Trilinear lookup: black-subtracted XYZ t (N, 3), span = W − B (3,) -> drives (N, P)."""
    n = table.shape[0]
    u = (np.asarray(t, np.float32) / span.astype(np.float32)).clip(0, None)
    S = u.sum(axis=1)
    safe = np.where(S > 0, S, 1).astype(np.float32)
    xp, fp = _warp(n)
    x = np.stack([np.interp(u[:, 0] / safe, xp, fp), np.interp(u[:, 1] / safe, xp, fp),
                  (S / 3).clip(0, 1) * (n - 1)], axis=1).astype(np.float32)
    i0 = np.minimum(x.astype(np.intp), n - 2)
    f = x - i0
    flat = table.reshape(n * n * n, -1)
    base = (i0[:, 0] * n + i0[:, 1]) * n + i0[:, 2]
    out = np.zeros((len(t), table.shape[-1]), np.float32)
    for dx in (0, 1):
        wx = f[:, 0] if dx else 1 - f[:, 0]
        for dy in (0, 1):
            wxy = wx * (f[:, 1] if dy else 1 - f[:, 1])
            for dz in (0, 1):
                w = wxy * (f[:, 2] if dz else 1 - f[:, 2])
                out += w[:, None] * flat[base + (dx * n + dy) * n + dz]
    return out * S[:, None]


def linear_drive(t: np.ndarray, profile, spectra=None, *, lut_size: int = 33,
                 lut_base: str = "spectral", **_) -> np.ndarray:
    """Linear drives (N, P) by table lookup (``spectra`` is ignored: the table is spectrum-free)."""
    table = cached_table(profile, lut_size, lut_base)
    return lookup(table, t, profile.white - profile.black_XYZ())
