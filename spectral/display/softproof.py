"""Inverse of the conversion, for soft proofing: signals -> emitted spectrum / XYZ -> sRGB preview.

The preview is what the display would emit, shown on an sRGB monitor with the
colorimetry module's policy (no chromatic adaptation; out-of-sRGB colours
desaturated at constant luminance), so the six-primary gamut beyond sRGB is clipped
in the preview only.
"""

from __future__ import annotations

import numpy as np

from spectral.core.colorimetry import XYZ_to_sRGB8
from spectral.core.errors import SpectralError


def _linear(signals: np.ndarray, profile) -> np.ndarray:
    s = np.asarray(signals, float)
    if s.shape[-1:] != (profile.n_primaries,):
        raise SpectralError(
            f"signals must have shape (..., {profile.n_primaries}) for "
            f"{profile.name!r}, got {s.shape}"
        )
    return profile.tone.to_linear(s)


def signals_to_spectra(signals: np.ndarray, profile) -> np.ndarray:
    """Emitted spectra (..., M) (profile units) of drive signals (..., P) in [0, 1]."""
    return profile.black + _linear(signals, profile) @ profile.primaries


def signals_to_XYZ(signals: np.ndarray, profile) -> np.ndarray:
    """XYZ (..., 3) on the display scale (white Y = 100) of drive signals (..., P)."""
    return profile.black_XYZ() + _linear(signals, profile) @ profile.primaries_XYZ()


def softproof_sRGB8(signals: np.ndarray, profile) -> np.ndarray:
    """8-bit sRGB preview (..., 3) uint8 of what the display shows for ``signals``."""
    return XYZ_to_sRGB8(signals_to_XYZ(signals, profile))
