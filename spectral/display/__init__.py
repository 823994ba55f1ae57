"""Display profiles and conversion of colours to display drive signals (six-primary and RGB).

Public names: :class:`DisplayProfile`, :func:`display_profile_names`,
:data:`DISPLAY_METHODS`, :func:`XYZ_to_display_signals`, the soft-proof inverse
(:func:`signals_to_XYZ`, :func:`signals_to_spectra`, :func:`softproof_sRGB8`), the
outputs (:func:`write_signals_tiff`, :func:`write_dual_rgb_pngs`) and the metrics
(:func:`gamut_volume_ratio`, :func:`pointer_coverage`, :func:`round_trip_delta_E`,
:func:`observer_metamerism`).
"""

from __future__ import annotations

from spectral.display.gamut import OUT_OF_GAMUT, in_gamut
from spectral.display.methods import DISPLAY_METHODS, XYZ_to_display_signals
from spectral.display.metrics import (
    gamut_volume_ratio,
    observer_metamerism,
    pointer_coverage,
    round_trip_delta_E,
)
from spectral.display.output import write_dual_rgb_pngs, write_signals_tiff
from spectral.display.profile import DisplayProfile, display_profile_names
from spectral.display.softproof import signals_to_spectra, signals_to_XYZ, softproof_sRGB8
from spectral.display.tone import ToneResponse

__all__ = [
    "DisplayProfile", "display_profile_names", "ToneResponse",
    "DISPLAY_METHODS", "XYZ_to_display_signals", "OUT_OF_GAMUT", "in_gamut",
    "signals_to_XYZ", "signals_to_spectra", "softproof_sRGB8",
    "write_signals_tiff", "write_dual_rgb_pngs",
    "gamut_volume_ratio", "pointer_coverage", "round_trip_delta_E", "observer_metamerism",
]
