"""Spectral core: wavelengths, colorimetry, illuminants, band models, estimation,
measured BRDFs, shading, relighting, display output. Pure numpy; no Qt, no CAD.

This module is the package face: every public name, imported explicitly from the
sub-package that owns it.

- :mod:`spectral.core`: errors, the wavelength grid, colorimetry, illuminants
- :mod:`spectral.estimation`: band models, priors, estimators (Wiener, ...), VMSC
- :mod:`spectral.brdf`: measured BRDF tables, angle grids, interpolation, materials,
  analytic models, the bundled library, importers of foreign files
- :mod:`spectral.render`: shading of band images, relighting, compiled kernels
- :mod:`spectral.display`: display profiles and conversion to drive signals
- :mod:`spectral.io`: image writers and readers

Heavy dependencies (colour-science, scipy, numba, h5py, image libraries) are imported
inside the functions that use them, so ``import spectral`` stays cheap.
"""

from __future__ import annotations

from spectral.brdf import analytic, angles, importers
from spectral.brdf.grid import AngleGrid
from spectral.brdf.interpolation import INTERPOLATORS
from spectral.brdf.library import load_material, material_names, register_material
from spectral.brdf.materials import AnalyticMaterial, GreyMaterial, Material, PhongMaterial
from spectral.brdf.tables import MeasuredBRDF
from spectral.core import colorimetry, wavelengths
from spectral.core.errors import SpectralError, SpectralWarning
from spectral.core.illuminants import (
    SampledIlluminant,
    illuminant,
    illuminant_names,
    rgb_basis,
    rgb_basis_shares,
)
from spectral.core.specs import IlluminantSpec, NoiseSpec, PriorSpec
from spectral.core.wavelengths import WAVELENGTHS, make_grid, resample
from spectral.display.methods import DISPLAY_METHODS, XYZ_to_display_signals
from spectral.display.profile import DisplayProfile, display_profile_names
from spectral.display.softproof import signals_to_spectra, signals_to_XYZ, softproof_sRGB8
from spectral.estimation import vmsc
from spectral.estimation.bands import BandModel, CameraNoise
from spectral.estimation.priors import PRIORS, prior_covariance, prior_names, reflectance_set
from spectral.estimation.sample_prior import SamplePrior, sample_prior_matrix
from spectral.estimation.wiener import (
    ESTIMATORS,
    estimation_matrix,
    training_error,
    wiener_matrix,
)
from spectral.io import images
from spectral.render.relight import exposure_constant, relight, relight_matrix, spectral_radiance
from spectral.render.shading import shade

__all__ = [
    "WAVELENGTHS", "SpectralError", "SpectralWarning", "make_grid", "resample", "wavelengths",
    "illuminant", "illuminant_names", "rgb_basis", "rgb_basis_shares", "SampledIlluminant", "colorimetry",
    "IlluminantSpec",
    "PriorSpec", "NoiseSpec",
    "BandModel", "CameraNoise", "wiener_matrix", "estimation_matrix", "ESTIMATORS",
    "PRIORS", "prior_covariance", "prior_names", "reflectance_set", "training_error", "vmsc",
    "SamplePrior", "sample_prior_matrix",
    "MeasuredBRDF", "INTERPOLATORS", "AngleGrid", "angles", "importers",
    "Material", "AnalyticMaterial", "PhongMaterial", "GreyMaterial", "analytic",
    "material_names", "load_material", "register_material",
    "shade", "relight", "relight_matrix", "spectral_radiance", "exposure_constant",
    "images",
    "DisplayProfile", "display_profile_names", "DISPLAY_METHODS", "XYZ_to_display_signals",
    "signals_to_XYZ", "signals_to_spectra", "softproof_sRGB8",
]
