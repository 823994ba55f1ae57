"""Analytic BRDFs sampled into MeasuredBRDF tables, shared by the BRDF tests."""

from __future__ import annotations

import numpy as np

from spectral.brdf.angles import angles_to_direction
from spectral.brdf.grid import AngleGrid
from spectral.brdf.tables import MeasuredBRDF

WAVELENGTHS = np.arange(380.0, 781.0, 5.0)
N_BANDS = 8
CENTERS = np.linspace(400.0, 700.0, N_BANDS)
#: Gaussian bands, 40 nm FWHM, each scaled so a perfect white gives 1
H = np.exp(-0.5 * ((WAVELENGTHS[None, :] - CENTERS[:, None]) / 17.0) ** 2)
H = H / H.sum(axis=1, keepdims=True)
#: band reflectance of the diffuse part
DIFFUSE = np.linspace(0.2, 0.7, N_BANDS)


def lobe_model(theta_i, phi_i, theta_o, phi_o, width=(0.12, 0.12), peak=3.0, kd=DIFFUSE):
    """c = H (f cos θi) with f = kd/π + peak·exp(-(hx/wx)² - (hy/wy)²): (..., N).

    h is the half vector; unequal widths give an anisotropic (satin-like) lobe. Band
    signals are written directly (the lobe is spectrally flat, kd per band), which is
    H f exactly because each row of H sums to 1.
    """
    wi, wo = angles_to_direction(theta_i, phi_i), angles_to_direction(theta_o, phi_o)
    h = wi + wo
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    spec = peak * np.exp(-(h[..., 0] / width[0]) ** 2 - (h[..., 1] / width[1]) ** 2)
    f = np.asarray(kd) / np.pi + spec[..., None]
    cos_i = np.clip(np.cos(theta_i), 0.0, None)
    return f * np.asarray(cos_i)[..., None]


def sampled(grid: AngleGrid, dtype=np.float32, **model) -> MeasuredBRDF:
    """The lobe model tabulated at the grid nodes."""
    signals = lobe_model(*grid.nodes(), **model).astype(dtype)
    return MeasuredBRDF(
        signals=signals, grid=grid, band_wavelengths=WAVELENGTHS, H=H, band_centers_nm=CENTERS,
        isotropic=grid.kind == "isotropic3d", reciprocal=True,
        provenance={"generator": "tests/spectral/brdf_testing.py", "model": "lobe"},
        name="test-lobe")
