"""Spectral core: wavelengths, colorimetry, illuminants, band models, estimation,
measured BRDFs, shading, relighting, display output. Pure numpy; no Qt, no CAD."""

from spectral.errors import SpectralError, SpectralWarning
from spectral.wavelengths import WAVELENGTHS, make_grid, resample

__all__ = ["WAVELENGTHS", "SpectralError", "SpectralWarning", "make_grid", "resample"]
