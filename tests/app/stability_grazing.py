"""Stability rows for grazing light and view (issue 15.3), rows of ``test_stability``'s table.

Every interpolation method on a dense grid of θi, θo ∈ [85°, 90°] (and just past 90°), on
two tables: the RGL satin imported to 90° from its tensor (the data's own grazing values)
and the same file cut at 85° (a table that stops short, as a rig's does), which the
evaluation extends by :func:`spectral.brdf.grazing.extend_to_horizon`. The error is the
largest of: the jump across θ = 85° (relative to the value there),
negativity, the value at or below the horizon; and, for the cut table, the rise of c along
θi beyond 85° (the extension must fall monotonically to 0).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np

import spectral
from spectral.brdf.importers import load_rgl_bsdf

DEG = np.pi / 180.0
RGL = Path(__file__).resolve().parents[1] / "data" / "brdf" / "satin_rosaline_rgb.bsdf"
#: the band: θ from the old cut to the horizon, and a step across the cut (rad)
BAND = np.radians(np.linspace(85.0, 90.0, 21))
EPS = 1e-7
#: relative jump over a 2e-7 rad step (c's slope there gives ~3e-6; a cut would give O(1)),
#: relative rise, absolute value below the horizon
TOL = 1e-4
#: rusinkiewicz: the half/difference resampling is not monotone between the table's nodes
#: (the extended nodes are); a rise up to this fraction of the band's largest value
HD_TOL = 0.02
TABLES = {"to 90° from the data": 90.0, "cut at 85°, extended": 85.0}


@cache
def _table(theta_max: float):
    return load_rgl_bsdf(RGL, bands=spectral.BandModel.default(), grid_step_deg=5.0,
                         theta_max_deg=theta_max)


def band_error(theta_max: float, method: str) -> tuple[float, np.ndarray]:
    """(error, outputs) of one table and method in θi, θo ∈ [85°, 90°]."""
    m = _table(theta_max)
    ti, to = np.meshgrid(np.append(BAND, [90 * DEG + 1e-9, 95 * DEG]), BAND, indexing="ij")
    c = m.evaluate(ti, 0.0, to, 120 * DEG, method=method)   # (θi, θo, N)
    scale = float(np.abs(c).max()) or 1.0
    inside = ti < np.pi / 2
    below = float(np.abs(c[~inside]).max())
    cut = np.array([85 * DEG - EPS, 85 * DEG + EPS])
    pairs = [m.evaluate(cut, 0.0, x, 120 * DEG, method=method) for x in (40 * DEG, 87 * DEG)]
    pairs += [m.evaluate(x, 0.0, cut, 120 * DEG, method=method) for x in (40 * DEG, 87 * DEG)]
    jump = max(float(np.ptp(p, axis=0).max() / np.abs(p).max()) for p in pairs)
    rise = 0.0
    if theta_max < 90:
        rise = float(np.maximum(np.diff(c[:BAND.size], axis=0), 0.0).max()) / scale
    err = max(jump, rise, below, float(-min(c.min(), 0.0)))
    return err, c


def rows():
    """(case, method, fn, tolerance, what) of each grazing row."""
    for label, theta_max in TABLES.items():
        for method in spectral.INTERPOLATORS:
            tol = HD_TOL if method == "rusinkiewicz" and theta_max < 90 else TOL
            yield f"grazing band θi, θo ∈ [85°, 90°], RGL satin {label}", method, \
                lambda t=theta_max, m=method: band_error(t, m), tol, \
                "jump across 85° / rise along θi past the cut / value at θ ≥ 90° / negativity"
