"""Regenerate ``studio.exr``: a synthetic photo studio as a lat-long RGB environment (CC0).

    python -m resources.environments.make_studio

Lat-long, z up, 1024 × 512, linear sRGB radiance (the conventions of
:mod:`cad.environment`): dim neutral walls and a darker floor; a large bright softbox
overhead, leaning to the side away from the demo's iso camera (azimuth 135°, elevation
30–70°: the mirror direction of a top face seen from the camera), so that glossy tops
show it; a warm fill low on the camera's right (azimuth +60°), a neutral bounce card on
its left (−80°) and a faint cool strip light behind.
Deterministic: the same bytes' pixels every run (no noise).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cad.environment import latlong_directions
from spectral.io.environment_maps import write_exr_rgb

HEIGHT = 512
OUT = Path(__file__).resolve().parent / "studio.exr"
WALL, FLOOR = (0.035, 0.035, 0.034), (0.018, 0.018, 0.017)
#: (azimuth °, elevation °, half-width °, half-height °, linear RGB radiance)
PANELS = (
    (135.0, 50.0, 30.0, 20.0, (2.2, 2.2, 2.15)),     # softbox, overhead, leaning to the far side
    (60.0, 14.0, 14.0, 10.0, (1.30, 0.82, 0.45)),    # warm fill, camera right
    (-80.0, 20.0, 12.0, 12.0, (0.60, 0.60, 0.60)),   # neutral bounce card, camera left
    (-150.0, 30.0, 5.0, 22.0, (0.25, 0.32, 0.45)),   # cool strip, behind left
)
#: width of the soft edge of a panel (degrees)
EDGE_DEG = 2.5


def _panel(az, el, azimuth, elevation, half_w, half_h) -> np.ndarray:
    """Weight in [0, 1] of a panel with soft edges (smoothstep over EDGE_DEG)."""
    daz = (az - azimuth + 180.0) % 360.0 - 180.0
    inside = np.minimum(half_w - np.abs(daz) * np.cos(np.radians(el)) / np.cos(np.radians(elevation)),
                        half_h - np.abs(el - elevation))
    t = np.clip(inside / EDGE_DEG + 0.5, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def studio(height: int = HEIGHT) -> np.ndarray:
    """(H, 2H, 3) float32 linear RGB radiance of the studio."""
    d = latlong_directions(height, 2 * height)
    az = np.degrees(np.arctan2(d[..., 1], d[..., 0]))
    el = np.degrees(np.arcsin(np.clip(d[..., 2], -1.0, 1.0)))
    rgb = np.where((el >= 0)[..., None], np.asarray(WALL), np.asarray(FLOOR))
    for azimuth, elevation, half_w, half_h, colour in PANELS:
        w = _panel(az, el, azimuth, elevation, half_w, half_h)[..., None]
        rgb = rgb * (1.0 - w) + w * np.asarray(colour)
    return rgb.astype(np.float32)


if __name__ == "__main__":
    write_exr_rgb(OUT, studio())
    print(f"wrote {OUT}")
