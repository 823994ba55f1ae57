"""Chromaticities the display panel draws: display gamuts and a sample of a frame's pixels.

Qt-free; the panel (``app.qt.qt_display_panel``) only plots these points on colour-science's
CIE 1931 diagram.
"""

from __future__ import annotations

import numpy as np

import spectral

#: pixels of a frame shown on the diagram
PIXEL_SAMPLES = 500
#: monitor colour spaces known by name to colour-science (lower-case name -> colour's key)
MONITOR_SPACES = {"srgb": "sRGB", "p3": "Display P3"}


def XYZ_to_xy(XYZ: np.ndarray) -> np.ndarray:
    """CIE 1931 chromaticities x = X / (X + Y + Z), y = Y / (X + Y + Z).

    Parameters
    ----------
    XYZ : (..., 3) array_like, any scale. A zero sum gives NaN (no chromaticity).

    >>> XYZ_to_xy([[1.0, 1.0, 1.0], [0.0, 2.0, 2.0]]).tolist()
    [[0.3333333333333333, 0.3333333333333333], [0.0, 0.5]]
    """
    XYZ = np.asarray(XYZ, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return XYZ[..., :2] / XYZ.sum(axis=-1, keepdims=True)


def primaries_to_gamut_xy(primaries_XYZ: np.ndarray) -> np.ndarray:
    """(P, 2) chromaticities of P primaries (P, 3 XYZ), ordered counter-clockwise around
    their centroid: the gamut polygon's vertices.
    """
    xy = XYZ_to_xy(primaries_XYZ)
    centre = xy.mean(axis=0)
    return xy[np.argsort(np.arctan2(*(xy - centre).T[::-1]))]


def gamut_xy(name: str) -> np.ndarray:
    """(P, 2) gamut polygon of a monitor space (:data:`MONITOR_SPACES`) or a display profile.

    Monitor spaces come from colour-science in its primaries' order; profiles are read
    (``spectral.DisplayProfile.load``) and ordered by :func:`primaries_to_gamut_xy`.
    """
    import colour

    space = MONITOR_SPACES.get(str(name).lower())
    if space is not None:
        return np.asarray(colour.RGB_COLOURSPACES[space].primaries, float)
    return primaries_to_gamut_xy(spectral.DisplayProfile.load(name).primaries_XYZ())


def pixel_xy(XYZ: np.ndarray, hit: np.ndarray, n: int = PIXEL_SAMPLES, seed: int = 0) -> np.ndarray:
    """(≤ n, 2) chromaticities of a seeded random sample of the part's pixels.

    ``XYZ`` is (H, W, 3), ``hit`` the (H, W) mask of pixels on the part; pixels whose
    X + Y + Z is below 1e-6 (black: no chromaticity) are left out.
    """
    pts = XYZ[hit].reshape(-1, 3)
    pts = pts[pts.sum(axis=1) > 1e-6]
    if len(pts) > n:
        pts = pts[np.random.default_rng(seed).choice(len(pts), n, replace=False)]
    return XYZ_to_xy(pts)
