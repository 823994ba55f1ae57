"""Display profiles and conversion of colours to display drive signals (six-primary and RGB).

Public names: :class:`DisplayProfile`, :func:`display_profile_names`,
:data:`DISPLAY_METHODS`, :func:`XYZ_to_display_signals`, the soft-proof inverse
(:func:`signals_to_XYZ`, :func:`signals_to_spectra`, :func:`softproof_sRGB8`), the
outputs (:func:`write_signals_tiff`, :func:`write_dual_rgb_pngs`) and the metrics
(:func:`gamut_volume_ratio`, :func:`pointer_coverage`, :func:`round_trip_delta_E`,
:func:`observer_metamerism`).
"""

from __future__ import annotations

import importlib

_NAMES = {
    "DisplayProfile": "profile",
    "display_profile_names": "profile",
    "ToneResponse": "tone",
    "DISPLAY_METHODS": "methods",
    "XYZ_to_display_signals": "methods",
    "OUT_OF_GAMUT": "gamut",
    "in_gamut": "gamut",
    "signals_to_XYZ": "softproof",
    "signals_to_spectra": "softproof",
    "softproof_sRGB8": "softproof",
    "write_signals_tiff": "output",
    "write_dual_rgb_pngs": "output",
    "gamut_volume_ratio": "metrics",
    "pointer_coverage": "metrics",
    "round_trip_delta_E": "metrics",
    "observer_metamerism": "metrics",
}

__all__ = list(_NAMES)


def __getattr__(name: str):
    if name not in _NAMES:
        raise AttributeError(f"module 'spectral.display' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"spectral.display.{_NAMES[name]}"), name)
    globals()[name] = value
    return value
