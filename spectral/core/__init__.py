"""Foundations: errors, the wavelength grid, colorimetry (through colour-science), illuminants."""
