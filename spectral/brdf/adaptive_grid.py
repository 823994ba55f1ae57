"""Adaptive half/difference grids: θh nodes packed near the specular direction, as finely as
the material's own lobe needs (issue 15: highlight cores lost on a regular 5° grid).

A regular (θi, θo, dphi) grid blends a specular peak that falls between its nodes with
off-specular ones: the highlight's colour (a coating's tinted core) washes out. In the
Rusinkiewicz angles the peak lies along θh = 0 whatever θd is, so one axis carries it.
The θh nodes here put :data:`NODES_PER_HWHM` node spacings inside the lobe's half width at
half maximum, measured on the source itself (:func:`lobe_hwhm_deg`), then spread out
geometrically (the spacing grows with θh, as the half-vector warp θ -> √θ of Dupuy & Jakob
and Mitsuba does) up to a regular grid's step. θd and φd keep regular steps: the BRDF
varies slowly along them.

References
----------
S. Rusinkiewicz, "A New Change of Variables for Efficient BRDF Representation", EGWR 1998,
doi:10.1007/978-3-7091-6453-2_2. J. Dupuy, W. Jakob, "An Adaptive Parameterization for
Efficient Material Acquisition and Rendering", ACM TOG 37(6) 2018, doi:10.1145/3272127.3275059.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from spectral.brdf.angles import half_diff_to_angles
from spectral.brdf.grid import AngleGrid
from spectral.core.errors import SpectralError

#: largest θh and θd node (degrees): beyond, queries hold the last node (grazing only)
THETA_H_MAX_DEG = 88.0
THETA_D_MAX_DEG = 87.5
#: node spacing at the lobe's half width is HWHM / NODES_PER_HWHM
NODES_PER_HWHM = 5.0
#: θh spacing never exceeds this (degrees): off-specular detail, as a regular grid keeps it
THETA_H_STEP_MAX_DEG = 2.0
#: table cells at most: twice the regular 5° isotropic grid's (18 × 18 × 37); a lobe so
#: narrow that its nodes would exceed it gets a coarser tail (the peak keeps its spacing)
MAX_CELLS = 2 * 18 * 18 * 37
#: regular steps of the other two axes (degrees)
THETA_D_STEP_DEG = 5.0
PHI_D_STEP_DEG = 10.0
#: profiles read to measure the lobe: θd values (degrees), φd = 90° (θi = θo there)
PROFILE_THETA_D_DEG = (10.0, 30.0, 50.0)
PROFILE_SAMPLES = 400
PROFILE_THETA_H_MAX_DEG = 60.0
#: a peak counts as a lobe when it rises this fraction above the profile's floor
LOBE_CONTRAST = 0.1
#: nodes below the horizon hold the value at this θ (degrees), same azimuth
THETA_HOLD_DEG = 89.5


def profile_hwhm_deg(theta_h_deg: np.ndarray, y: np.ndarray) -> float | None:
    """Half width at half maximum (degrees) of a profile peaking at θh = 0, or None.

    Parameters
    ----------
    theta_h_deg : (K,) increasing θh, degrees, starting at 0.
    y : (K,) brightness along it.

    None when the value at θh = 0 rises less than :data:`LOBE_CONTRAST` above the floor
    (``y.min()``) or never falls to half height. The crossing is linearly interpolated.
    """
    peak, floor = float(y[0]), float(np.min(y))
    if not np.isfinite(peak) or peak - floor <= LOBE_CONTRAST * max(floor, 0.0) or peak <= 0:
        return None
    half = floor + 0.5 * (peak - floor)
    below = np.flatnonzero(y < half)
    if below.size == 0:
        return None
    j = int(below[0])
    t = (y[j - 1] - half) / (y[j - 1] - y[j])
    return float(theta_h_deg[j - 1] + t * (theta_h_deg[j] - theta_h_deg[j - 1]))


def lobe_hwhm_deg(brightness: Callable) -> float | None:
    """Narrowest specular half width (degrees) of a source, None for no lobe.

    ``brightness(θh, θd, φd)`` (radians, broadcasting) -> brightness, e.g. the sum of a
    source's RGB f. Profiles along θh at each θd of :data:`PROFILE_THETA_D_DEG`.
    """
    th = np.radians(PROFILE_THETA_H_MAX_DEG) * np.linspace(0.0, 1.0, PROFILE_SAMPLES) ** 2
    widths = []
    for td in np.radians(PROFILE_THETA_D_DEG):
        y = np.asarray(brightness(th, np.full_like(th, td), np.full_like(th, 0.5 * np.pi)))
        w = profile_hwhm_deg(np.degrees(th), y)
        if w is not None:
            widths.append(w)
    return min(widths) if widths else None


def theta_h_nodes(hwhm_deg: float | None, step_max_deg: float = THETA_H_STEP_MAX_DEG
                  ) -> np.ndarray:
    """θh nodes (radians) for a lobe of half width ``hwhm_deg`` (None: no lobe).

    The spacing is w / NODES_PER_HWHM inside the lobe (θh < w), then grows in proportion
    to θh (θh / NODES_PER_HWHM: geometric nodes, the lobe's tail falls off on the scale of
    θh) up to ``step_max_deg``, kept to the last node at THETA_H_MAX_DEG.
    No lobe: the maximum step throughout.
    """
    if hwhm_deg is not None and not hwhm_deg > 0:
        raise SpectralError(f"lobe half width must be > 0 degrees, got {hwhm_deg}")
    w = step_max_deg * NODES_PER_HWHM if hwhm_deg is None else float(hwhm_deg)
    nodes = [0.0]
    while nodes[-1] < THETA_H_MAX_DEG:
        step = min(max(w, nodes[-1]) / NODES_PER_HWHM, step_max_deg)
        nodes.append(nodes[-1] + step)
    if THETA_H_MAX_DEG - nodes[-2] < 0.5 * (nodes[-1] - nodes[-2]) and len(nodes) > 2:
        nodes.pop(-2)   # a sliver of a last cell: merge it into the one before
    nodes[-1] = THETA_H_MAX_DEG
    return np.radians(nodes)


def halfdiff_grid(hwhm_deg: float | None) -> AngleGrid:
    """The adaptive "halfdiff3d" grid for a lobe of half width ``hwhm_deg`` (degrees).

    θh: :func:`theta_h_nodes`, the tail's step raised from THETA_H_STEP_MAX_DEG in 0.5°
    steps while the table would exceed :data:`MAX_CELLS`; θd: 0..THETA_D_MAX_DEG in
    THETA_D_STEP_DEG steps (last node at the maximum); φd: 0..180° in PHI_D_STEP_DEG. The
    rule (in the file) says how the nodes were chosen.
    """
    td = np.radians(np.append(np.arange(0.0, THETA_D_MAX_DEG - 1e-9, THETA_D_STEP_DEG),
                              THETA_D_MAX_DEG))
    pd = np.radians(np.arange(0.0, 180.0 + 1e-9, PHI_D_STEP_DEG))
    step_max = THETA_H_STEP_MAX_DEG
    th = theta_h_nodes(hwhm_deg, step_max)
    while th.size * td.size * pd.size > MAX_CELLS:
        step_max += 0.5
        th = theta_h_nodes(hwhm_deg, step_max)
    if hwhm_deg is None:
        theta_h = f"{th.size} theta_h nodes every {step_max:g}° (no specular lobe)"
    else:
        theta_h = (f"{th.size} theta_h nodes, step {np.degrees(th[1]):.2g}° at the specular "
                   f"peak (lobe HWHM {hwhm_deg:.2f}° / {NODES_PER_HWHM:g}) to {step_max:g}°")
    rule = f"adaptive: {theta_h}; theta_d {THETA_D_STEP_DEG:g}°, phi_d {PHI_D_STEP_DEG:g}°"
    return AngleGrid("halfdiff3d", {"theta_h": th, "theta_d": td, "phi_d": pd}, rule)


def held_nodes(grid: AngleGrid) -> tuple[np.ndarray, ...]:
    """(θi, φi, θo, φo) of the grid's nodes with θ held at :data:`THETA_HOLD_DEG`: where a
    source is evaluated to fill the table (below-horizon nodes take the value just above)."""
    ti, pi, to, po = grid.nodes()
    hold = np.radians(THETA_HOLD_DEG)
    return np.minimum(ti, hold), pi, np.minimum(to, hold), po


def halfdiff_grid_of(evaluate: Callable) -> AngleGrid:
    """The adaptive grid of a source ``evaluate(θi, φi, θo, φo) -> (..., C)`` (c, any C
    channels): its lobe measured on f = c / cos θi summed over the channels."""
    def brightness(th, td, pd):
        ti, pi, to, po = half_diff_to_angles(th, np.zeros_like(th), td, pd)
        c = np.asarray(evaluate(ti, pi, to, po), float)
        return c.sum(axis=-1) / np.cos(np.minimum(ti, 1.5))

    return halfdiff_grid(lobe_hwhm_deg(brightness))


def tabulate(evaluate: Callable) -> tuple[AngleGrid, np.ndarray]:
    """(adaptive grid, table grid shape + (C,)) of a source ``evaluate(θi, φi, θo, φo)``."""
    grid = halfdiff_grid_of(evaluate)
    return grid, np.asarray(evaluate(*held_nodes(grid)))
