"""The wavelength grid, and resampling of spectra onto it at the boundary.

One grid per computation: functions take ``wavelengths`` explicitly and check that
the arrays they combine share it (:func:`check_grid`).
"""

from __future__ import annotations

import warnings

import numpy as np

from spectral.core.errors import SpectralError, SpectralWarning

#: Default grid: 380–780 nm at 5 nm, (81,) float64.
WAVELENGTHS = np.arange(380.0, 781.0, 5.0)
WAVELENGTHS.setflags(write=False)

MIN_STEP_NM, MAX_STEP_NM = 1.0, 20.0


def make_grid(start: float = 380.0, stop: float = 780.0, step: float = 5.0) -> np.ndarray:
    """Regular grid from ``start`` to ``stop`` inclusive (nm), step ``step`` in [1, 20] nm."""
    if not MIN_STEP_NM <= step <= MAX_STEP_NM:
        raise SpectralError(f"wavelength step must be in [1, 20] nm, got {step}")
    if stop <= start:
        raise SpectralError(f"wavelength range empty: start {start} >= stop {stop}")
    n = int(round((stop - start) / step)) + 1
    return start + step * np.arange(n, dtype=float)


def grid_step(wavelengths: np.ndarray) -> float:
    """Step (nm) of a regular grid; raises for an irregular one."""
    wl = np.asarray(wavelengths, dtype=float)
    d = np.diff(wl)
    if wl.ndim != 1 or wl.size < 2 or np.any(d <= 0):
        raise SpectralError("wavelengths must be a 1-D strictly increasing array")
    if not _all_close(d, d[0], rtol=1e-6, atol=1e-9):
        raise SpectralError("wavelength grid is not regular")
    return float(d[0])


def _all_close(a: np.ndarray, b, rtol: float, atol: float) -> bool:
    """``np.allclose(a, b, rtol, atol)``, 5× faster for finite values (the grid is checked
    on every relight): the same test, without isclose's general-case handling."""
    if not (np.isfinite(a).all() and np.isfinite(b)):
        return bool(np.allclose(a, b, rtol=rtol, atol=atol))
    return bool(np.all(np.abs(a - b) <= atol + rtol * np.abs(b)))


def check_grid(expected: np.ndarray, actual: np.ndarray, what: str = "spectrum") -> None:
    """Raise :class:`SpectralError` unless two grids are the same (expected vs actual)."""
    e, a = np.asarray(expected, float), np.asarray(actual, float)
    if e.shape != a.shape or not np.allclose(e, a, atol=1e-6):
        raise SpectralError(
            f"{what}: wavelength grid mismatch: expected {_describe(e)}, got {_describe(a)}"
        )


def _describe(wl: np.ndarray) -> str:
    if wl.size < 2:
        return f"{wl.size} samples"
    return f"{wl.size} samples {wl[0]:g}–{wl[-1]:g} nm"


def validate_spectrum(wavelengths, values, what: str = "spectrum") -> tuple[np.ndarray, np.ndarray]:
    """Check a tabulated spectrum: strictly increasing wavelengths, finite non-negative values.

    Returns
    -------
    (wl (K,), values (..., K)) as float64 arrays.
    """
    wl = np.asarray(wavelengths, dtype=float)
    v = np.asarray(values, dtype=float)
    if wl.ndim != 1 or wl.size < 2:
        raise SpectralError(f"{what}: need at least 2 wavelength samples, got shape {wl.shape}")
    if v.shape[-1] != wl.size:
        raise SpectralError(f"{what}: {wl.size} wavelengths but {v.shape[-1]} values")
    if not np.all(np.isfinite(wl)) or np.any(np.diff(wl) <= 0):
        raise SpectralError(f"{what}: wavelengths must be finite and strictly increasing")
    if not np.all(np.isfinite(v)):
        raise SpectralError(f"{what}: values must be finite (found NaN or inf)")
    if np.any(v < 0):
        raise SpectralError(f"{what}: values must be non-negative (min {v.min():g})")
    return wl, v


def resample(
    src_wavelengths,
    values,
    wavelengths: np.ndarray = WAVELENGTHS,
    *,
    what: str = "spectrum",
    min_overlap: float = 0.5,
) -> np.ndarray:
    """Linearly resample a spectrum onto ``wavelengths``.

    Outside the source range the end values are held, with a :class:`SpectralWarning`
    saying how far. Less than ``min_overlap`` of the target range covered is an error.

    Parameters
    ----------
    src_wavelengths : (K,) nm, strictly increasing.
    values : (..., K), wavelength axis last.
    wavelengths : (M,) nm, target grid.

    Returns
    -------
    (..., M) float64.
    """
    wl, v = np.asarray(src_wavelengths, float), np.asarray(values, float)
    if wl.ndim != 1 or v.shape[-1] != wl.size:
        raise SpectralError(f"{what}: {wl.size} wavelengths but values of shape {v.shape}")
    if np.any(np.diff(wl) <= 0):
        raise SpectralError(f"{what}: wavelengths must be strictly increasing")
    target = np.asarray(wavelengths, float)
    if wl.shape == target.shape and np.allclose(wl, target):
        return v.copy()
    span = target[-1] - target[0]
    overlap = max(0.0, min(wl[-1], target[-1]) - max(wl[0], target[0]))
    if span > 0 and overlap / span < min_overlap:
        raise SpectralError(
            f"{what}: covers {wl[0]:g}–{wl[-1]:g} nm, too little of the grid "
            f"{target[0]:g}–{target[-1]:g} nm ({100 * overlap / span:.0f}% overlap)"
        )
    if wl[0] > target[0] + 1e-9 or wl[-1] < target[-1] - 1e-9:
        warnings.warn(
            f"{what}: extrapolated from {wl[0]:g}–{wl[-1]:g} nm to {target[0]:g}–{target[-1]:g} nm "
            "by holding the end values",
            SpectralWarning,
            stacklevel=2,
        )
    flat = v.reshape(-1, wl.size)
    out = np.stack([np.interp(target, wl, row) for row in flat])
    return out.reshape(v.shape[:-1] + (target.size,))


def resample_weights(src_wavelengths, weights, wavelengths: np.ndarray = WAVELENGTHS) -> np.ndarray:
    """Resample quadrature weights (rows of a band matrix H) onto another regular grid.

    A band signal is a sum over samples, c = Σ_λ H(λ) f(λ), so a row of H is a density
    h(λ) times the step. The density (linear between source samples, zero outside them) is
    integrated exactly over each target sample's bin [λ − Δ/2, λ + Δ/2], which neither aliases
    on a coarse grid nor spreads on a fine one, and each row is then scaled so that its sum,
    the band's integral Σ H = ∫ h dλ (the signal of a flat spectrum), is kept exactly.

    Parameters
    ----------
    src_wavelengths : (K,) nm, regular source grid.
    weights : (..., K) non-negative, wavelength axis last.
    wavelengths : (M,) nm, regular target grid.

    Returns
    -------
    (..., M) float64; the input unchanged (a copy) when both grids are the same.
    """
    src, w = np.asarray(src_wavelengths, float), np.asarray(weights, float)
    if w.shape[-1:] != src.shape:
        raise SpectralError(f"weights: {src.size} wavelengths but values of shape {w.shape}")
    target = np.asarray(wavelengths, float)
    if src.shape == target.shape and np.allclose(src, target):
        return w.copy()
    d_src, d = grid_step(src), grid_step(target)
    flat = w.reshape(-1, src.size)
    edges = np.concatenate([target - d / 2, target[-1:] + d / 2])
    out = np.diff(_linear_integral(src, flat / d_src, edges), axis=1)
    total, kept = flat.sum(axis=1), out.sum(axis=1)
    scale = np.divide(total, kept, out=np.zeros_like(total), where=kept > 0)
    return (out * scale[:, None]).reshape(w.shape[:-1] + (target.size,))


def _linear_integral(x: np.ndarray, y: np.ndarray, at: np.ndarray) -> np.ndarray:
    """∫ from x[0] to ``at`` of the density linear between (x, y (R, K)), zero outside: (R, len(at))."""
    h = np.diff(x)
    cum = np.concatenate([np.zeros((y.shape[0], 1)), np.cumsum((y[:, 1:] + y[:, :-1]) * (h / 2), axis=1)],
                         axis=1)
    e = np.clip(at, x[0], x[-1])
    k = np.clip(np.searchsorted(x, e, side="right") - 1, 0, x.size - 2)
    t = e - x[k]
    return cum[:, k] + y[:, k] * t + (y[:, k + 1] - y[:, k]) * (t**2 / (2 * h[k]))
