"""Spectral core: wavelengths, colorimetry, illuminants, band models, estimation,
measured BRDFs, shading, relighting, display output. Pure numpy; no Qt, no CAD.

Public names are imported lazily (``spectral.BandModel`` loads ``spectral.bands``
on first use) so that importing one part stays cheap and modules can land one by one.
"""

from __future__ import annotations

import importlib

from spectral.errors import SpectralError, SpectralWarning
from spectral.wavelengths import WAVELENGTHS, make_grid, resample

#: public name -> module that defines it
_LAZY = {
    "illuminant": "spectral.illuminants",
    "illuminant_names": "spectral.illuminants",
    "BandModel": "spectral.bands",
    "CameraNoise": "spectral.bands",
    "wiener_matrix": "spectral.estimation",
    "estimation_matrix": "spectral.estimation",
    "ESTIMATORS": "spectral.estimation",
    "PRIORS": "spectral.priors",
    "prior_covariance": "spectral.priors",
    "prior_names": "spectral.priors",
    "reflectance_set": "spectral.priors",
    "training_error": "spectral.estimation",
    "vmsc": "spectral.vmsc",
    "MeasuredBRDF": "spectral.brdf",
    "INTERPOLATORS": "spectral.interpolation",
    "AngleGrid": "spectral.brdf_grid",
    "angles": "spectral.angles",
    "importers": "spectral.importers",
    "shade": "spectral.shading",
    "relight": "spectral.relight",
    "relight_matrix": "spectral.relight",
    "spectral_radiance": "spectral.relight",
    "exposure_constant": "spectral.relight",
    "Material": "spectral.materials",
    "AnalyticMaterial": "spectral.materials",
    "PhongMaterial": "spectral.materials",
    "GreyMaterial": "spectral.materials",
    "analytic": "spectral.analytic",
    "images": "spectral.images",
    "material_names": "spectral.library",
    "load_material": "spectral.library",
    "register_material": "spectral.library",
    "DisplayProfile": "spectral.display.profile",
    "display_profile_names": "spectral.display.profile",
    "DISPLAY_METHODS": "spectral.display.methods",
    "XYZ_to_display_signals": "spectral.display.methods",
    "signals_to_XYZ": "spectral.display.softproof",
    "signals_to_spectra": "spectral.display.softproof",
    "softproof_sRGB8": "spectral.display.softproof",
    "colorimetry": "spectral.colorimetry",
}

__all__ = ["WAVELENGTHS", "SpectralError", "SpectralWarning", "make_grid", "resample", *_LAZY]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'spectral' has no attribute {name!r}")
    mod = importlib.import_module(module)
    value = mod if module.endswith("." + name) else getattr(mod, name)
    globals()[name] = value
    return value
