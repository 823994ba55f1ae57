"""Refine a ramp-fitted display profile with measured mixtures (white, random patches).

:func:`spectral.display.measurements.fit_profile_fields` fits each channel alone; a real
display loses a little light when several channels are on (non-additivity) and its
channels leak into each other before the tone curves (crosstalk). The additive profile
format cannot hold either, but its best additive approximation for the colours a user
shows is reachable: keep each channel's spectral shape and tone curve and fit one scale
per primary so that ``black + Σ tone_i(s_i) a_i primary_i`` predicts the measured
mixtures in the least-squares sense in XYZ, each patch weighted by 1 / Y (relative
errors: dark colours count as much as light ones, as in ΔE).

The tone LUTs of a ramp fit interpolate linearly between a few measured drives;
:func:`smooth_tone` resamples them with a monotone cubic (PCHIP) on a fine grid that
keeps the measured drives (the LUT still passes through every measured point).
"""

from __future__ import annotations

import numpy as np

from spectral.core.errors import SpectralError
from spectral.display.tone import ToneResponse

#: fine tone grid of a smoothed LUT (drive steps of 1/64)
TONE_POINTS = 65


def smooth_tone(tone: ToneResponse, n: int = TONE_POINTS) -> ToneResponse:
    """A LUT tone response resampled by monotone cubic interpolation on ``n`` drives."""
    from scipy.interpolate import PchipInterpolator

    if tone.kind != "lut":
        return tone
    grid = np.union1d(np.linspace(0.0, 1.0, n), tone.drive)
    # flat runs (zero slopes) make scipy's harmonic mean of slopes divide by ~0; it then
    # takes the zero slope it should, so the floating-point warning says nothing here
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        curves = PchipInterpolator(tone.drive, tone.linear, axis=1)(grid)
    curves = np.clip(curves, 0.0, 1.0)
    curves = np.maximum.accumulate(curves, axis=1)  # PCHIP keeps monotone data monotone
    curves[:, 0], curves[:, -1] = 0.0, 1.0
    return ToneResponse("lut", drive=grid, linear=curves)


def primary_scales(profile, signals: np.ndarray, XYZ: np.ndarray) -> np.ndarray:
    """Per-primary scales (P,) that best predict measured mixtures (module docstring).

    Parameters
    ----------
    profile : DisplayProfile (the ramp fit).
    signals : (K, P) drive signals shown, K >= 1 (more rows than P / 3 unknowns).
    XYZ : (K, 3) measured, on ``profile``'s scale (``profile.spectra_to_XYZ``).
    """
    s, X = np.asarray(signals, float), np.asarray(XYZ, float)
    if s.ndim != 2 or s.shape[1] != profile.n_primaries or X.shape != (len(s), 3):
        raise SpectralError(
            f"mixtures: need signals (K, {profile.n_primaries}) and XYZ (K, 3), "
            f"got {s.shape} and {X.shape}"
        )
    lin = profile.tone.to_linear(s)                                  # (K, P)
    C = profile.primaries_XYZ()                                      # (P, 3)
    w = 1.0 / np.maximum(X[:, 1], 1e-3)                              # relative errors
    A = (lin[:, None, :] * C.T[None, :, :]) * w[:, None, None]       # (K, 3, P)
    b = (X - profile.black_XYZ()) * w[:, None]
    scales, *_ = np.linalg.lstsq(A.reshape(-1, profile.n_primaries), b.reshape(-1), rcond=None)
    if np.any(scales <= 0):
        raise SpectralError(f"mixtures disagree with the ramps (primary scales {scales.round(3)})")
    return scales
