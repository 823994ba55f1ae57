"""The RGB source device of imported BRDFs, and its VMSC conversion to a band model.

Both formats store linear RGB BRDF values without stating sensitivities. We take them as
linear sRGB with its D65 white, the rendering convention of both Mitsuba (rgb variants)
and MDL: a spectral reflectance ρ(λ) has RGB = M_XYZ→sRGB ∫ ρ D65 (x̄ ȳ z̄) / ∫ D65 ȳ,
so a perfect white is (1, 1, 1). That is H_src (3, M); G_src is the Wiener estimate
from it, and c_v = H_v G_src c_src (DESIGN.md, VMSC).
"""

from __future__ import annotations

import numpy as np

from spectral.core.errors import SpectralError

#: Wiener noise variance for the (noise-free, tabulated) RGB data, relative to white = 1
RGB_NOISE = 1e-4
RGB_PRIOR = "ohta"
#: weight of a flat-spectrum component added to the prior (× mean variance): without it a
#: neutral RGB (1, 1, 1) estimates to a spectrum 33 % low at 400 nm; with it, within 2 %
GREY_WEIGHT = 10.0


def srgb_sensitivities(wavelengths) -> np.ndarray:
    """(3, M) H_src of linear sRGB under D65 (white reflectance -> (1, 1, 1))."""
    from spectral.core.colorimetry import XYZ_to_RGB_matrix, cmfs
    from spectral.core.illuminants import illuminant

    wl = np.asarray(wavelengths, float)
    weighted = cmfs(wl) * illuminant("D65", wl)[:, None]        # (M, 3)
    weighted = weighted / weighted[:, 1].sum()
    return XYZ_to_RGB_matrix("sRGB") @ weighted.T


def target_bands(bands):
    """The BandModel to import into: None -> default, a BandModel, or a JSON file path."""
    from spectral.estimation.bands import BandModel

    if bands is None or bands == "default":
        return BandModel.default()
    if isinstance(bands, BandModel):
        return bands
    try:
        return BandModel.from_json(bands)
    except (OSError, ValueError) as exc:
        raise SpectralError(f"band model {bands}: cannot be read ({exc})") from exc


def rgb_to_bands_matrix(bands) -> np.ndarray:
    """(N, 3) T = H_v G_src: linear sRGB BRDF signals -> the band model's signals."""
    from spectral.estimation.vmsc import vmsc_matrix
    from spectral.estimation.wiener import wiener_matrix

    wl = np.asarray(bands.wavelengths, float)
    H_src = srgb_sensitivities(wl)
    G_src = wiener_matrix(H_src, prior=_prior(wl), noise=RGB_NOISE, wavelengths=wl)
    return vmsc_matrix(bands.H, G_src)


def _prior(wl: np.ndarray) -> np.ndarray:
    """(M, M) second moment: the reflectance prior plus a flat (grey) component."""
    from spectral.estimation.priors import prior_covariance

    R = prior_covariance(RGB_PRIOR, wl)
    return R + GREY_WEIGHT * np.trace(R) / wl.size * np.ones_like(R)


def provenance_of_conversion(bands) -> dict:
    return {
        "source_device": "linear sRGB (D65 white), assumed: the file states no sensitivities",
        "conversion": f"VMSC c_v = H_v G_src c_src, G_src Wiener, prior {RGB_PRIOR!r} + "
                      f"{GREY_WEIGHT:g} x flat, noise {RGB_NOISE:g}",
        "band_model": bands.description,
    }


def brdf_from_rgb(rgb: np.ndarray, grid, bands, name: str, provenance: dict, grey=False):
    """A MeasuredBRDF from an RGB signal table (grid shape + (3,)), converted by VMSC.

    ``grey``: the table is monochrome (grid shape + (1,)), a spectrally flat BRDF whose
    band signals are exactly v × (white signal of each band); no estimation needed.
    """
    from spectral.brdf.tables import MeasuredBRDF

    if grey:
        T = np.asarray(bands.H, float).sum(axis=1, keepdims=True)
        provenance = {**provenance, "conversion": "grey: c_v = v * H_v.sum(axis=1)"}
    else:
        T = rgb_to_bands_matrix(bands)
        provenance = {**provenance_of_conversion(bands), **provenance}
    # the Wiener estimate of a saturated RGB can dip below 0 in a band: clip (no light < 0)
    signals = np.maximum(np.asarray(rgb, float) @ T.T, 0.0).astype(np.float32)
    brdf = MeasuredBRDF(
        signals=signals, grid=grid, band_wavelengths=np.asarray(bands.wavelengths, float),
        H=np.asarray(bands.H, float), band_centers_nm=np.asarray(bands.centers_nm, float),
        calibration_scale=1.0, isotropic=True, reciprocal=True,
        provenance=provenance, name=name)
    return brdf.validate(source=name)


def file_digest(path) -> str:
    import hashlib
    from pathlib import Path

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
