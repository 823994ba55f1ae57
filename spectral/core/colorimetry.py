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
Non-finite colours are shown black and flagged.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from spectral.core.errors import SpectralError
from spectral.core.wavelengths import WAVELENGTHS, grid_step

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
    import colour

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
    import colour

    white = np.asarray(white_XYZ, float)
    xy = colour.XYZ_to_xy(white / 100.0)
    Lab = colour.XYZ_to_Lab(np.asarray(XYZ, float) / 100.0 * (100.0 / white[1]), xy)
    return np.asarray(Lab, float)


def delta_E00(Lab1: np.ndarray, Lab2: np.ndarray) -> np.ndarray:
    """CIEDE2000 colour difference of two Lab arrays (..., 3) -> (...)."""
    import colour

    return np.asarray(colour.delta_E(Lab1, Lab2, method="CIE 2000"), float)


def delta_E00_XYZ(XYZ1: np.ndarray, XYZ2: np.ndarray, white_XYZ: np.ndarray) -> np.ndarray:
    """CIEDE2000 between two XYZ arrays under one reference white."""
    return delta_E00(XYZ_to_Lab(XYZ1, white_XYZ), XYZ_to_Lab(XYZ2, white_XYZ))


@lru_cache(maxsize=8)
def _rgb_space(name: str):
    import colour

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
    (mapped RGB in [0, 1] (..., 3), same float dtype as ``rgb``; out_of_gamut mask (...) bool).
    """
    rgb = np.array(rgb, dtype=np.result_type(rgb, np.float32))
    flat, Yf = rgb.reshape(-1, 3), np.broadcast_to(np.asarray(Y, rgb.dtype), rgb.shape[:-1]).reshape(-1)
    # column-wise min/max: numpy's axis=1 reduction over 3-element rows is ~30x slower
    lo = np.minimum(np.minimum(flat[:, 0], flat[:, 1]), flat[:, 2])
    hi = np.maximum(np.maximum(flat[:, 0], flat[:, 1]), flat[:, 2])
    bad = ~(np.isfinite(lo) & np.isfinite(hi) & np.isfinite(Yf))
    if bad.any():  # NaN/inf colours are shown black and flagged, never passed on
        flat[bad], lo[bad], hi[bad] = 0.0, 0.0, 0.0
        Yf = np.where(bad, 0.0, Yf)
    neg = lo < 0
    out = neg | (hi > 1.0 + 1e-6) | bad
    if neg.any():  # desaturate only the few pixels that need it
        Yc = np.clip(Yf[neg], 0.0, None)[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.nan_to_num(Yc / (Yc - lo[neg][:, None]), nan=0.0)
        flat[neg] = Yc + np.clip(t, 0.0, 1.0) * (flat[neg] - Yc)
    np.clip(flat, 0.0, 1.0, out=flat)
    return rgb, out.reshape(rgb.shape[:-1])


def XYZ_to_RGB_display(
    XYZ: np.ndarray, space: str = "sRGB", adapt_from: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """XYZ (..., 3, 0–100) to *linear* display RGB in [0, 1] with the gamut policy.

    Float32 input stays float32 (images); ``adapt_from`` (white XYZ) chromatically
    adapts (CAT02) to the space's white first.

    Returns
    -------
    (linear RGB (..., 3), out_of_gamut mask (...)).
    """
    import colour

    X = np.asarray(XYZ)
    dtype = np.float32 if X.dtype == np.float32 else np.float64
    X = X.astype(dtype, copy=False)
    M = XYZ_to_RGB_matrix(space) / 100.0
    if adapt_from is not None:
        sp = _rgb_space(space)
        w_dst = colour.xy_to_XYZ(sp.whitepoint)
        w_src = np.asarray(adapt_from, float) / np.asarray(adapt_from, float)[1]
        M = M @ colour.adaptation.matrix_chromatic_adaptation_VonKries(w_src, w_dst, "CAT02")
    # np.dot on a 2-D view: matmul on (H, W, 3) stacks is ~10x slower for a 3x3 matrix
    with np.errstate(invalid="ignore"):  # NaN colours are handled by the gamut policy
        rgb = np.dot(X.reshape(-1, 3), M.T.astype(dtype)).reshape(X.shape)
    return gamut_map_linear_RGB(rgb, X[..., 1] / 100.0)


_ENCODE_LUT_SIZE = 65536  # 16-bit index: < 0.05 8-bit LSB error even on the linear toe


@lru_cache(maxsize=1)
def _encode_lut() -> np.ndarray:
    import colour

    x = np.linspace(0.0, 1.0, _ENCODE_LUT_SIZE)
    lut = np.asarray(colour.models.eotf_inverse_sRGB(x), np.float32)
    lut.setflags(write=False)
    return lut


def encode_sRGB(linear: np.ndarray) -> np.ndarray:
    """sRGB transfer function (IEC 61966-2-1) on linear values in [0, 1].

    Float32 images go through a 65 536-entry table of colour-science's curve (fast);
    anything else through colour-science directly.
    """
    import colour

    a = np.asarray(linear)
    if a.dtype != np.float32:
        return np.asarray(colour.models.eotf_inverse_sRGB(np.clip(a, 0.0, 1.0)), float)
    idx = np.clip(a, 0.0, 1.0) * np.float32(_ENCODE_LUT_SIZE - 1)
    return _encode_lut()[(idx + np.float32(0.5)).astype(np.uint16)]


def decode_sRGB(encoded: np.ndarray) -> np.ndarray:
    """Inverse of :func:`encode_sRGB`."""
    import colour

    return np.asarray(colour.models.eotf_sRGB(np.clip(encoded, 0.0, 1.0)), float)


def XYZ_to_sRGB8(XYZ: np.ndarray, space: str = "sRGB", adapt_from=None) -> np.ndarray:
    """XYZ (..., 3, 0–100) to 8-bit encoded RGB (..., 3) uint8 (sRGB curve; P3 uses it too)."""
    linear, _ = XYZ_to_RGB_display(XYZ, space, adapt_from)
    enc = encode_sRGB(linear) * 255.0
    return (enc + 0.5).astype(np.uint8)
