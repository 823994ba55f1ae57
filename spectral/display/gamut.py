"""The display gamut as a zonotope in XYZ, the in-gamut test, and out-of-gamut mapping.

Geometry
--------
With linear drives a in [0, 1]^P the black-subtracted XYZ t = XYZ − XYZ_black = Cᵀ a
(C the (P, 3) primaries' XYZ) fills the zonotope Z = {Cᵀ a}. Every facet normal of a
3-D zonotope is a cross product c_i × c_j of two generators, so

    t ∈ Z  ⇔  h_min(n) ≤ n·t ≤ h_max(n) for every such n,
    h_max(n) = Σ_k max(n·c_k, 0),  h_min(n) = Σ_k min(n·c_k, 0).

Out-of-gamut policy ``"lab-neutral"``
-------------------------------------
In CIELAB relative to the display white: lightness is clamped to the display's range
[L*(black), 100]; the colour then moves on the straight line towards the display's
neutral of that lightness (the grey drive a = y·1 with the same Y), keeping L* exactly
and hue angle (exactly when black is neutral), and a binary search on the chroma
fraction keeps the largest fraction still inside Z. ``"clip"`` leaves the colour
alone; each method then clips its signals to [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spectral.core.colorimetry import XYZ_to_Lab
from spectral.core.errors import SpectralError

try:  # numba is a declared dependency; without it the bisection runs in numpy
    import numba
except ImportError:  # pragma: no cover
    numba = None

OUT_OF_GAMUT = ("lab-neutral", "clip")
#: generators closer than this (sine of the angle) are treated as parallel
PARALLEL_SIN = 1e-4
#: in-gamut tolerance on n·t, in XYZ units (white Y = 100)
INSIDE_TOL = 1e-6
_BISECTIONS = 30
_CHUNK = 1 << 14
#: fewer colours than this are mapped by the serial bisection kernel
_SERIAL_BELOW = 4096


@dataclass(frozen=True, eq=False)
class Zonotope:
    """H-representation of the gamut: unit normals (F, 3) with bounds h_min, h_max (F,)."""

    generators: np.ndarray
    normals: np.ndarray
    h_min: np.ndarray
    h_max: np.ndarray

    def contains(self, t: np.ndarray, tol: float = INSIDE_TOL) -> np.ndarray:
        """Mask (...) of black-subtracted XYZ t (..., 3) inside the gamut."""
        mid, half = 0.5 * (self.h_max + self.h_min), 0.5 * (self.h_max - self.h_min) + tol
        # one slab test per normal, |n·t − mid| ≤ half, on scaled normals; (F, n) layout so
        # the reduction runs over contiguous rows
        t = np.asarray(t)
        flat = t.reshape(-1, 3)
        N, off = self.normals / half[:, None], (mid / half)[:, None]
        out = np.empty(len(flat), bool)
        if numba is not None and len(flat) >= _CHUNK:  # compiled: the same slab tests, no temporaries
            _contains_kernel(np.ascontiguousarray(flat, float), N, off[:, 0], out)
            return out.reshape(t.shape[:-1])
        for i in range(0, len(flat), _CHUNK):  # chunks keep the (F, n) temporaries in cache
            d = N @ flat[i:i + _CHUNK].T
            d -= off
            np.abs(d, out=d)
            out[i:i + _CHUNK] = d.max(axis=0) <= 1.0
        return out.reshape(t.shape[:-1])


def _contains_kernel(flat, N, off, out):
    """out[n] = max_f |N_f · t_n − off_f| ≤ 1 (:meth:`Zonotope.contains`'s numpy loop)."""
    for n in numba.prange(flat.shape[0]):
        inside = True
        for f in range(N.shape[0]):
            # not (≤ 1), as numpy's test: NaN is outside
            if not abs(N[f, 0] * flat[n, 0] + N[f, 1] * flat[n, 1] + N[f, 2] * flat[n, 2] - off[f]) <= 1.0:
                inside = False
        out[n] = inside


if numba is not None:
    _contains_kernel = numba.njit(parallel=True, nogil=True, cache=True)(_contains_kernel)


def non_parallel_pairs(C: np.ndarray) -> list[tuple[int, int, np.ndarray]]:
    """(i, j, unit normal c_i × c_j) for generator pairs not within PARALLEL_SIN of parallel."""
    unit = C / np.linalg.norm(C, axis=1, keepdims=True)
    out = []
    for i in range(len(C)):
        for j in range(i + 1, len(C)):
            n = np.cross(unit[i], unit[j])
            s = np.linalg.norm(n)
            if s > PARALLEL_SIN:
                out.append((i, j, n / s))
    return out


def zonotope(C: np.ndarray) -> Zonotope:
    """Zonotope of generators C (P, 3)."""
    pairs = non_parallel_pairs(C)
    if not pairs:
        raise SpectralError("primaries are all parallel in XYZ: the gamut has no volume")
    N = np.array([n for _, _, n in pairs])
    d = C @ N.T  # (P, F)
    return Zonotope(C, N, np.minimum(d, 0).sum(axis=0), np.maximum(d, 0).sum(axis=0))


def profile_zonotope(profile) -> Zonotope:
    """Gamut geometry of a profile: :attr:`DisplayProfile.zonotope`, computed once per profile."""
    return profile.zonotope


def in_gamut(XYZ: np.ndarray, profile) -> np.ndarray:
    """Mask (...) of XYZ (..., 3) the display can show exactly."""
    return profile_zonotope(profile).contains(np.asarray(XYZ, float) - profile.black_XYZ())


def Lab_to_XYZ(Lab: np.ndarray, white_XYZ: np.ndarray) -> np.ndarray:
    """Inverse of :func:`spectral.colorimetry.XYZ_to_Lab` (same white, 0–100 scale)."""
    import colour

    white = np.asarray(white_XYZ, float)
    xy = colour.XYZ_to_xy(white / 100.0)
    return np.asarray(colour.Lab_to_XYZ(np.asarray(Lab, float), xy), float) * white[1]


def _Lab_to_XYZ_fast(Lab: np.ndarray, white_XYZ: np.ndarray) -> np.ndarray:
    """:func:`Lab_to_XYZ` by the CIE 15:2004 inverse (§8.2.1) without colour-science's
    per-call overhead: the bisection below calls it 30 times (tested against the reference)."""
    fy = (Lab[:, 0] + 16.0) / 116.0
    f = np.stack([fy + Lab[:, 1] / 500.0, fy, fy - Lab[:, 2] / 200.0], axis=1)
    lin = np.where(f > 6.0 / 29.0, f**3, 3.0 * (6.0 / 29.0) ** 2 * (f - 4.0 / 29.0))
    return lin * np.asarray(white_XYZ, float)


def _bisect(anchor: np.ndarray, delta: np.ndarray, profile) -> np.ndarray:
    """Largest chroma fraction (n,) in [0, 1] whose colour is strictly inside, by bisection."""
    W = np.asarray(profile.white, float)
    if numba is not None:
        z = profile_zonotope(profile)
        half = 0.5 * (z.h_max - z.h_min) - INSIDE_TOL
        lo = np.empty(len(anchor))
        kernel = _bisect_kernel if len(anchor) > _SERIAL_BELOW else _bisect_kernel_serial
        kernel(np.ascontiguousarray(anchor), np.ascontiguousarray(delta), W,
                       profile.black_XYZ(), z.normals / half[:, None],
                       0.5 * (z.h_max + z.h_min) / half, lo)
        return lo
    lo, hi = np.zeros(len(anchor)), np.ones(len(anchor))
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        ok = _strictly_inside(_Lab_to_XYZ_fast(anchor + mid[:, None] * delta, W), profile)
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    return lo


def _bisect_kernel(anchor, delta, white, black, zN, zoff, lo_out):
    """:func:`_bisect`'s numpy loop per colour: the inverse of :func:`_Lab_to_XYZ_fast`'s
    formula and :func:`_strictly_inside`'s slab tests, in scalars."""
    e, k3 = 6.0 / 29.0, 3.0 * (6.0 / 29.0) ** 2
    for n in numba.prange(anchor.shape[0]):
        lo, hi = 0.0, 1.0
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            L = anchor[n, 0] + mid * delta[n, 0]
            fy = (L + 16.0) / 116.0
            fx = fy + (anchor[n, 1] + mid * delta[n, 1]) / 500.0
            fz = fy - (anchor[n, 2] + mid * delta[n, 2]) / 200.0
            x = (fx**3 if fx > e else k3 * (fx - 4.0 / 29.0)) * white[0] - black[0]
            y = (fy**3 if fy > e else k3 * (fy - 4.0 / 29.0)) * white[1] - black[1]
            z = (fz**3 if fz > e else k3 * (fz - 4.0 / 29.0)) * white[2] - black[2]
            ok = True
            for f in range(zN.shape[0]):
                if not abs(zN[f, 0] * x + zN[f, 1] * y + zN[f, 2] * z - zoff[f]) <= 1.0:
                    ok = False
            if ok:
                lo = mid
            else:
                hi = mid
        lo_out[n] = lo


if numba is not None:
    # few colours: the serial twin (the same code) spares a thread-pool wake-up (milliseconds
    # on a loaded machine)
    _bisect_kernel_serial = numba.njit(nogil=True, cache=True)(_bisect_kernel)
    _bisect_kernel = numba.njit(parallel=True, nogil=True, cache=True)(_bisect_kernel)


def map_lab_neutral(XYZ: np.ndarray, profile) -> tuple[np.ndarray, np.ndarray]:
    """Apply the ``"lab-neutral"`` policy (module docstring) to XYZ (..., 3).

    Returns
    -------
    (mapped XYZ (..., 3), out_of_gamut mask (...)); in-gamut colours are returned unchanged.
    """
    X = np.array(XYZ, dtype=float)
    oog = ~in_gamut(X, profile)
    if np.any(oog):
        X[oog] = _map_points(X[oog], profile)
    return X, oog


def _strictly_inside(XYZ: np.ndarray, profile) -> np.ndarray:
    """Inside by at least INSIDE_TOL: mapped colours are then feasible for every method."""
    return profile_zonotope(profile).contains(XYZ - profile.black_XYZ(), tol=-INSIDE_TOL)


def _neutral_XYZ(Y: np.ndarray, profile) -> np.ndarray:
    """XYZ (N, 3) of the display's grey drive with luminance Y (N,), clamped to the range."""
    B, W = profile.black_XYZ(), profile.white
    y = np.clip((Y - B[1]) / (W[1] - B[1]), 0.0, 1.0)
    return B + y[:, None] * (W - B)


def _map_points(X: np.ndarray, profile) -> np.ndarray:
    W = profile.white
    Lab = XYZ_to_Lab(np.clip(X, 0, None), W)
    L_black = float(XYZ_to_Lab(profile.black_XYZ(), W)[0])
    Lab[:, 0] = np.clip(np.nan_to_num(Lab[:, 0]), L_black, 100.0)
    Y = Lab_to_XYZ(np.column_stack([Lab[:, 0], np.zeros((len(Lab), 2))]), W)[:, 1]
    anchor = XYZ_to_Lab(_neutral_XYZ(Y, profile), W)
    anchor[:, 0] = Lab[:, 0]
    delta = np.nan_to_num(Lab - anchor)
    lo = _bisect(anchor, delta, profile)
    out = _Lab_to_XYZ_fast(anchor + lo[:, None] * delta, W)
    # The anchor can miss the gamut by rounding when black is not neutral: use the grey drive.
    bad = ~in_gamut(out, profile)
    out[bad] = _neutral_XYZ(Y[bad], profile)
    return out
