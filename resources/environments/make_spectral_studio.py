"""Regenerate ``studio_spectral.exr``: the studio of :mod:`make_studio` as a spectral lat-long map (CC0).

    python -m resources.environments.make_spectral_studio

The geometry of ``studio.exr`` (the same panels and soft edges, z up, the conventions of
:mod:`cad.environment`) at 512 × 256, written as a spectral OpenEXR in the layout of
Fichet et al. 2021 (:func:`spectral.io.images.write_spectral_exr`), 380–780 nm at 10 nm,
each surface emitting a named spectrum from colour-science's tables of CIE data
(:func:`spectral.illuminant`):

* walls D65, floor illuminant A (a warm floor bounce);
* the overhead softbox D65, the warm fill a 3200 K blackbody (tungsten), the bounce card
  FL2 (cool white fluorescent: a spiky spectrum an RGB map cannot carry), the strip light
  behind CIE daylight at 9300 K.

Each spectrum is scaled so that its luminance, relative to a flat spectrum's, is the sRGB
luminance of the RGB colour ``make_studio`` gives that surface: the two files light a part
about equally brightly. Six spectra, so the split (:mod:`spectral.io.spectral_environment`)
needs a few components. Deterministic.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import spectral
from resources.environments import make_studio
from spectral.core.colorimetry import cmfs
from spectral.io.images import write_spectral_exr

HEIGHT = 256
OUT = Path(__file__).resolve().parent / "studio_spectral.exr"
WAVELENGTHS = spectral.make_grid(380.0, 780.0, 10.0)
#: illuminant of the walls, the floor and each of make_studio.PANELS, in its order
WALL, FLOOR = "D65", "A"
PANELS = ("D65", "blackbody:3200", "FL2", "D:9300")
#: linear sRGB -> Y
SRGB_Y = (0.2126, 0.7152, 0.0722)


def _emission(name: str, rgb) -> np.ndarray:
    """The SPD ``name`` scaled to the sRGB luminance of ``rgb`` (relative to a flat spectrum)."""
    ybar = cmfs(WAVELENGTHS)[:, 1]
    spd = spectral.illuminant(name, WAVELENGTHS)
    return spd * float(np.dot(SRGB_Y, rgb)) * ybar.sum() / float(spd @ ybar)


def studio(height: int = HEIGHT) -> np.ndarray:
    """(H, 2H, M) float32 spectral radiance of the studio on :data:`WAVELENGTHS`."""
    az, el = _az_el(height)
    L = np.where((el >= 0)[..., None], _emission(WALL, make_studio.WALL), _emission(FLOOR, make_studio.FLOOR))
    for (azimuth, elevation, half_w, half_h, colour), name in zip(make_studio.PANELS, PANELS, strict=True):
        w = make_studio._panel(az, el, azimuth, elevation, half_w, half_h)[..., None]
        L = L * (1.0 - w) + w * _emission(name, colour)
    return L.astype(np.float32)


def _az_el(height: int) -> tuple[np.ndarray, np.ndarray]:
    d = make_studio.latlong_directions(height, 2 * height)
    return (np.degrees(np.arctan2(d[..., 1], d[..., 0])),
            np.degrees(np.arcsin(np.clip(d[..., 2], -1.0, 1.0))))


if __name__ == "__main__":
    write_spectral_exr(OUT, studio(), WAVELENGTHS)
    print(f"wrote {OUT}")
