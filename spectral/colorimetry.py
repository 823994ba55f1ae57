"""All colorimetry of SpectraCAD, through colour-science (no hand-copied CIE tables).

Conventions
-----------
* Spectra have the wavelength axis last; ``wavelengths`` is the (M,) grid in nm.
* XYZ is on the 0–100 scale: a perfect white diffuser under the reference
  illuminant has Y = 100.
* RGB outputs are *not* chromatically adapted: SpectraCAD reproduces the colour
  stimulus itself ("Natural Vision"), so a part under illuminant A looks warm on
  a D65 display, as it would to an observer standing in that light. Pass
  ``adapt_from`` to adapt instead.

Out-of-gamut policy (:func:`XYZ_to_RGB_display`)
-------------------------------------------------
Linear RGB with a negative component is desaturated towards the neutral of the
same luminance (Y, Y, Y) just far enough that no component is negative; this
keeps luminance and, to first order, hue. Components above 1 are then clipped.
"""

from __future__ import annotations

from functools import lru_cache

import colour
import numpy as np

from spectral.errors import SpectralError
from spectral.wavelengths import WAVELENGTHS, grid_step

#: Observer registry: short name -> colour-science CMF name.
OBSERVERS = {
    "CIE 1931 2°": "CIE 1931 2 Degree Standard Observer",
    "CIE 1964 10°": "CIE 1964 10 Degree Standard Observer",
    "CIE 2015 2°": "CIE 2015 2 Degree Standard Observer",
    "CIE 2015 10°": "CIE 2015 10 Degree Standard Observer",
}
DEFAULT_OBSERVER = "CIE 1931 2°"

#: RGB display spaces known to :func:`XYZ_to_RGB_display`.
RGB_SPACES = {"sRGB": "sRGB", "Display P3": "Display P3", "P3": "Display P3"}


def _observer_name(observer: str) -> str:
    if observer in OBSERVERS:
        return OBSERVERS[observer]
    if observer in OBSERVERS.values():
        return observer
    raise SpectralError(f"unknown observer {observer!r}; known: {', '.join(OBSERVERS)}")


@lru_cache(maxsize=32)
def _cmfs_cached(observer: str, start: float, stop: float, step: float) -> np.ndarray:
    cmfs = colour.MSDS_CMFS[_observer_name(observer)].copy()
    shape = colour.SpectralShape(start, stop, step)
    # Trim/extrapolate to the grid: the CMFs are ~0 at the ends of 360–830 nm.
    cmfs = cmfs.align(shape, extrapolator_kwargs={"method": "Constant", "left": 0, "right": 0})
    out = np.asarray(cmfs.values, dtype=float)
    out.setflags(write=False)
    return out


def cmfs(wavelengths: np.ndarray = WAVELENGTHS, observer: str = DEFAULT_OBSERVER) -> np.ndarray:
    """Colour-matching functions on a regular grid.

    Returns
    -------
    (M, 3) float64, x̄ ȳ z̄ sampled at ``wavelengths`` (read-only).
    """
    wl = np.asarray(wavelengths, float)
    step = grid_step(wl)
    return _cmfs_cached(observer, float(wl[0]), float(wl[-1]), step)


def white_normalisation(
    illuminant: np.ndarray, wavelengths: np.ndarray = WAVELENGTHS, observer: str = DEFAULT_OBSERVER
) -> float:
    """k = 100 / Σ S(λ) ȳ(λ) Δλ: the factor that gives a perfect white Y = 100 under S."""
    S = np.asarray(illuminant, float)
    A = cmfs(wavelengths, observer)
    denom = float(S @ A[:, 1]) * grid_step(wavelengths)
    if not np.isfinite(denom) or denom <= 0:
        raise SpectralError("illuminant has no luminance on this grid (Σ S ȳ = 0)")
    return 100.0 / denom


def spectra_to_XYZ(
    spectra: np.ndarray,
    wavelengths: np.ndarray = WAVELENGTHS,
    observer: str = DEFAULT_OBSERVER,
    k: float = 1.0,
) -> np.ndarray:
    """Integrate spectra with the CMFs: XYZ = k Σ v(λ) A(λ) Δλ.

    Parameters
    ----------
    spectra : (..., M), e.g. spectral radiance v = W G c.
    k : scale, e.g. :func:`white_normalisation` of the illuminant.

    Returns
    -------
    (..., 3) XYZ.
    """
    v = np.asarray(spectra, float)
    A = cmfs(wavelengths, observer)
    if v.shape[-1] != A.shape[0]:
        raise SpectralError(f"spectra have {v.shape[-1]} samples, grid has {A.shape[0]}")
    return (v @ A) * (k * grid_step(wavelengths))


def reflectance_to_XYZ(
    reflectance: np.ndarray,
    illuminant: np.ndarray,
    wavelengths: np.ndarray = WAVELENGTHS,
    observer: str = DEFAULT_OBSERVER,
) -> np.ndarray:
    """XYZ (0–100) of reflectances (..., M) under an illuminant (M,); white → Y = 100."""
    S = np.asarray(illuminant, float)
    k = white_normalisation(S, wavelengths, observer)
    return spectra_to_XYZ(np.asarray(reflectance, float) * S, wavelengths, observer, k)


def illuminant_white_XYZ(
    illuminant: np.ndarray, wavelengths: np.ndarray = WAVELENGTHS, observer: str = DEFAULT_OBSERVER
) -> np.ndarray:
    """XYZ (Y = 100) of a perfect white under the illuminant, (3,)."""
    return reflectance_to_XYZ(np.ones_like(np.asarray(illuminant, float)), illuminant, wavelengths, observer)


def XYZ_to_Lab(XYZ: np.ndarray, white_XYZ: np.ndarray) -> np.ndarray:
    """CIELAB of XYZ (..., 3) on the 0–100 scale, relative to ``white_XYZ`` (3,)."""
    white = np.asarray(white_XYZ, float)
    xy = colour.XYZ_to_xy(white / 100.0)
    Lab = colour.XYZ_to_Lab(np.asarray(XYZ, float) / 100.0 * (100.0 / white[1]), xy)
    return np.asarray(Lab, float)


def delta_E00(Lab1: np.ndarray, Lab2: np.ndarray) -> np.ndarray:
    """CIEDE2000 colour difference of two Lab arrays (..., 3) -> (...)."""
    return np.asarray(colour.delta_E(Lab1, Lab2, method="CIE 2000"), float)


def delta_E00_XYZ(XYZ1: np.ndarray, XYZ2: np.ndarray, white_XYZ: np.ndarray) -> np.ndarray:
    """CIEDE2000 between two XYZ arrays under one reference white."""
    return delta_E00(XYZ_to_Lab(XYZ1, white_XYZ), XYZ_to_Lab(XYZ2, white_XYZ))


@lru_cache(maxsize=8)
def _rgb_space(name: str):
    if name not in RGB_SPACES:
        raise SpectralError(f"unknown RGB space {name!r}; known: {', '.join(RGB_SPACES)}")
    return colour.RGB_COLOURSPACES[RGB_SPACES[name]]


def XYZ_to_RGB_matrix(space: str = "sRGB") -> np.ndarray:
    """(3, 3) matrix from XYZ (0–1 scale) to the space's linear RGB (no adaptation)."""
    return np.asarray(_rgb_space(space).matrix_XYZ_to_RGB, float)


def gamut_map_linear_RGB(rgb: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Apply the module's out-of-gamut policy to linear RGB (..., 3) with luminance Y (...).

    Returns
    -------
    (mapped RGB in [0, 1] (..., 3), out_of_gamut mask (...) bool).
    """
    rgb = np.asarray(rgb, float)
    Yc = np.clip(np.asarray(Y, float), 0.0, None)[..., None]
    lo = rgb.min(axis=-1, keepdims=True)
    neg = lo < 0
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(neg, Yc / (Yc - lo), 1.0)  # fraction of chroma kept
    t = np.clip(np.nan_to_num(t, nan=0.0), 0.0, 1.0)
    mapped = Yc + t * (rgb - Yc)
    out = neg[..., 0] | (rgb.max(axis=-1) > 1.0 + 1e-9)
    return np.clip(mapped, 0.0, 1.0), out


def XYZ_to_RGB_display(
    XYZ: np.ndarray, space: str = "sRGB", adapt_from: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """XYZ (..., 3, 0–100) to *linear* display RGB in [0, 1] with the gamut policy.

    ``adapt_from`` (white XYZ) chromatically adapts (CAT02) to the space's white first.

    Returns
    -------
    (linear RGB (..., 3), out_of_gamut mask (...)).
    """
    X = np.asarray(XYZ, float) / 100.0
    if adapt_from is not None:
        sp = _rgb_space(space)
        w_dst = colour.xy_to_XYZ(sp.whitepoint)
        w_src = np.asarray(adapt_from, float) / np.asarray(adapt_from, float)[1]
        X = colour.adaptation.chromatic_adaptation_VonKries(X, w_src, w_dst, transform="CAT02")
    rgb = X @ XYZ_to_RGB_matrix(space).T
    return gamut_map_linear_RGB(rgb, X[..., 1])


def encode_sRGB(linear: np.ndarray) -> np.ndarray:
    """sRGB transfer function (IEC 61966-2-1) on linear values in [0, 1]."""
    return np.asarray(colour.models.eotf_inverse_sRGB(np.clip(linear, 0.0, 1.0)), float)


def decode_sRGB(encoded: np.ndarray) -> np.ndarray:
    """Inverse of :func:`encode_sRGB`."""
    return np.asarray(colour.models.eotf_sRGB(np.clip(encoded, 0.0, 1.0)), float)


def XYZ_to_sRGB8(XYZ: np.ndarray, space: str = "sRGB", adapt_from=None) -> np.ndarray:
    """XYZ (..., 3, 0–100) to 8-bit encoded RGB (..., 3) uint8 (sRGB curve; P3 uses it too)."""
    linear, _ = XYZ_to_RGB_display(XYZ, space, adapt_from)
    return np.round(encode_sRGB(linear) * 255.0).astype(np.uint8)
