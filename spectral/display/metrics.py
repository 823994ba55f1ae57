"""Display metrics: gamut volume, Pointer coverage, round-trip error, observer metamerism.

* :func:`gamut_volume_ratio`: CIELAB volume (each display relative to its own white) of
  the convex hull of the sampled gamut boundary, over the reference's. The hull slightly
  overstates a non-convex Lab gamut, alike for both displays.
* :func:`pointer_coverage`: share of Pointer's gamut of real surface colours (1980,
  doi:10.1002/col.5080050308; colour-science's table of maximum chroma per L* and hue,
  illuminant C) the display can show, after CAT02 adaptation from C to the display white.
  Per (L*, hue) cell the covered chroma C_d is found by bisection and the share is
  Σ min(C_d, C_max)² / Σ C_max² (polar sector areas on equally spaced L* levels).
* :func:`observer_metamerism`: colours matched under the CIE 1931 2° observer, evaluated
  under other observers: ΔE00 between the display's emission and the real stimulus.
"""

from __future__ import annotations

import numpy as np

from spectral.core.colorimetry import XYZ_to_Lab, delta_E00_XYZ, spectra_to_XYZ, white_normalisation
from spectral.display.gamut import Lab_to_XYZ, in_gamut, non_parallel_pairs
from spectral.display.methods import DISPLAY_METHODS, XYZ_to_display_signals
from spectral.display.softproof import signals_to_spectra, signals_to_XYZ

EVALUATION_OBSERVERS = ("CIE 1931 2°", "CIE 1964 10°", "CIE 2015 2°", "CIE 2015 10°")
_FACE_SAMPLES = 12
_BISECTIONS = 25


def _profile(p):
    from spectral.display.profile import DisplayProfile

    return p if isinstance(p, DisplayProfile) else DisplayProfile.load(p)


def gamut_boundary_XYZ(profile, n: int = _FACE_SAMPLES) -> np.ndarray:
    """XYZ (K, 3) sampled on every facet of the gamut (n × n points per facet)."""
    C = profile.primaries_XYZ()
    g = np.linspace(0.0, 1.0, n)
    s, u = (x.ravel() for x in np.meshgrid(g, g))
    pts = []
    for i, j, nrm in non_parallel_pairs(C):
        d = C @ nrm
        for side in (d > 0, d < 0):
            side[[i, j]] = False
            v0 = C[side].sum(axis=0)
            pts.append(v0 + s[:, None] * C[i] + u[:, None] * C[j])
    return profile.black_XYZ() + np.concatenate(pts)


def gamut_volume(profile) -> float:
    """CIELAB volume (ΔE³ units) of the gamut, relative to the display's white."""
    from scipy.spatial import ConvexHull

    p = _profile(profile)
    return float(ConvexHull(XYZ_to_Lab(gamut_boundary_XYZ(p), p.white)).volume)


def gamut_volume_ratio(profile, reference="sRGB") -> float:
    """CIELAB gamut volume of ``profile`` over that of ``reference`` (profile or name)."""
    return gamut_volume(profile) / gamut_volume(reference)


def _pointer_XYZ(L: np.ndarray, C: np.ndarray, h: np.ndarray, white_XYZ: np.ndarray) -> np.ndarray:
    """Pointer colours (L*, C*, h° under illuminant C) adapted (CAT02) to ``white_XYZ``."""
    import colour

    rad = np.radians(h)
    wC = colour.xy_to_XYZ(colour.models.CCS_ILLUMINANT_POINTER_GAMUT) * 100.0
    XYZ = Lab_to_XYZ(np.stack([L, C * np.cos(rad), C * np.sin(rad)], axis=-1), wC)
    return 100.0 * np.asarray(
        colour.adaptation.chromatic_adaptation_VonKries(
            XYZ / 100.0, wC / 100.0, np.asarray(white_XYZ) / white_XYZ[1], transform="CAT02"
        )
    )


def pointer_coverage(profile) -> float:
    """Share in [0, 1] of Pointer's real-surface-colour gamut inside the display gamut."""
    import colour

    p = _profile(profile)
    L, Cmax, h = np.asarray(colour.models.DATA_POINTER_GAMUT_VOLUME, float).T
    lo, hi = np.zeros_like(Cmax), Cmax.copy()
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        ok = in_gamut(_pointer_XYZ(L, mid, h, p.white), p)
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    lo = np.where(in_gamut(_pointer_XYZ(L, Cmax, h, p.white), p), Cmax, lo)
    return float(np.sum(lo**2) / np.sum(Cmax**2))


def round_trip_delta_E(
    profile, method: str = "spectral", n: int = 2000, seed: int = 0, **options
) -> np.ndarray:
    """ΔE00 (n,) of XYZ -> signals -> XYZ for n random in-gamut colours (uniform linear drives)."""
    p = _profile(profile)
    a = np.random.default_rng(seed).random((n, p.n_primaries))
    XYZ = p.black_XYZ() + a @ p.primaries_XYZ()
    back = signals_to_XYZ(XYZ_to_display_signals(XYZ, p, method, **options), p)
    return delta_E00_XYZ(XYZ, back, p.white)


def colorchecker_reflectances(wavelengths: np.ndarray) -> np.ndarray:
    """(24, M) reflectances of the ColorChecker (Ohta's measurement, colour-science)."""
    import colour

    sds = colour.characterisation.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
    wl = np.asarray(wavelengths, float)
    shape = colour.SpectralShape(wl[0], wl[-1], wl[1] - wl[0])
    return np.stack([np.asarray(sd.copy().align(shape).values, float) for sd in sds.values()])


def observer_metamerism(
    profile, methods=None, reflectances=None, illuminant=None, observers=EVALUATION_OBSERVERS
) -> dict:
    """Observer metamerism of each conversion method.

    Each reflectance under the illuminant is converted with its CIE 1931 2° XYZ (the spectral
    method also gets the stimulus R·S as target); the display's emission and the real
    stimulus are then compared under each observer (Lab relative to the illuminant's
    white under that observer). Colours outside the gamut are left out (their error is the
    gamut mapping's, not the method's).

    Parameters
    ----------
    methods : names from DISPLAY_METHODS (default all).
    reflectances : (K, M) on ``profile.wavelengths`` (default the ColorChecker).
    illuminant : (M,) SPD (default D65).

    Returns
    -------
    {method: {observer: ΔE00 (K_in,)}}, plus "in_gamut": (K,) bool mask of the samples used.
    """
    import colour

    p = _profile(profile)
    wl = p.wavelengths
    R = colorchecker_reflectances(wl) if reflectances is None else np.asarray(reflectances, float)
    if illuminant is None:
        d65 = (
            colour.SDS_ILLUMINANTS["D65"]
            .copy()
            .align(colour.SpectralShape(wl[0], wl[-1], wl[1] - wl[0]))
        )
        illuminant = np.asarray(d65.values, float)
    S = np.asarray(illuminant, float)
    k_S = white_normalisation(S, wl)
    stimulus = R * S
    XYZ2 = spectra_to_XYZ(stimulus, wl, k=k_S)
    ok = in_gamut(XYZ2, p)
    out: dict = {"in_gamut": ok}
    for m in methods or list(DISPLAY_METHODS):
        sig = XYZ_to_display_signals(XYZ2[ok], p, m, spectra=stimulus[ok])
        emitted = signals_to_spectra(sig, p)
        out[m] = {
            o: delta_E00_XYZ(
                spectra_to_XYZ(emitted, wl, o, p.k),
                spectra_to_XYZ(stimulus[ok], wl, o, k_S),
                spectra_to_XYZ(S, wl, o, k_S),
            )
            for o in observers
        }
    return out
