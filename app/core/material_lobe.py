"""Width of a measured material's specular lobe, and whether its angle grid resolves it.

The estimator works on the measured table itself (no model fit): along the plane of
incidence it reads the brightness (the sum of the N band signals) at the table's own θo
nodes, on both sides of the normal, and measures the half width at half maximum (HWHM)
of the peak above the profile's floor. A grid resolves the lobe when at least one θo
node lies between the peak and its half-maximum point, i.e. when the node spacing at the
peak is at most the HWHM (half the full width): "grid too coarse for this lobe" otherwise.

>>> import numpy as np
>>> s = np.array([-30.0, 0.0, 30.0, 60.0])        # signed θo, degrees
>>> half_width(s, np.array([1.0, 1.0, 9.0, 1.0]))  # one node at the peak: crossing mid-step
(15.0, 30.0)
>>> half_width(s, np.array([2.0, 2.0, 2.0, 2.0])) is None   # flat: no lobe
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: a peak counts as a lobe when it rises this fraction above the profile's floor
LOBE_CONTRAST = 0.1
#: incidence angles whose profiles are read (degrees): away from the normal, where the
#: mirror direction lies inside the table on both sides, and short of grazing
THETA_I_RANGE_DEG = (10.0, 60.0)


@dataclass(frozen=True)
class Lobe:
    """The narrowest specular lobe found: its HWHM and the θo node spacing at its peak (°)."""

    hwhm_deg: float
    step_deg: float
    theta_i_deg: float

    @property
    def too_coarse(self) -> bool:
        """The grid step exceeds half the lobe's full width (no node inside the HWHM)."""
        return self.step_deg > self.hwhm_deg


def half_width(s_deg: np.ndarray, y: np.ndarray) -> tuple[float, float] | None:
    """(HWHM, node spacing at the peak) of the highest peak of a profile, degrees.

    Parameters
    ----------
    s_deg : (K,) increasing signed outgoing angles, degrees.
    y : (K,) brightness at those angles.

    Returns None when the peak rises less than :data:`LOBE_CONTRAST` above the floor
    (``y.min()``), lies at an end of the profile (the lobe is not inside the table), or the
    profile never falls to half height on either side (a lobe wider than the table). The
    crossing is linearly interpolated between the two nodes around it.
    """
    k = int(np.argmax(y))
    peak, floor = float(y[k]), float(np.min(y))
    if not 0 < k < y.size - 1 or not np.isfinite(peak) or peak <= 0 or peak == floor:
        return None
    if peak - floor <= LOBE_CONTRAST * max(floor, 0.0):
        return None
    half = floor + 0.5 * (peak - floor)
    found = []
    for step in (1, -1):
        j = k + step
        while 0 <= j < y.size and y[j] >= half:
            j += step
        if 0 <= j < y.size:
            a, b = j - step, j
            t = (y[a] - half) / (y[a] - y[b])
            crossing = s_deg[a] + t * (s_deg[b] - s_deg[a])
            found.append((abs(crossing - s_deg[k]), abs(s_deg[k + step] - s_deg[k])))
    return min(found) if found else None


def mirror_profile(brdf, theta_i: float, phi_i: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Signed θo (degrees, + towards the mirror side) and brightness in the plane of incidence.

    Parameters
    ----------
    brdf : a table with ``grid["theta_o"]`` (radians) and ``evaluate(θi, φi, θo, φo)`` -> (..., N).
    theta_i, phi_i : incidence, radians.

    Returns
    -------
    s_deg : (K,) the ±θo nodes, increasing; brightness : (K,) sum of the band signals there.
    """
    to = np.asarray(brdf.grid["theta_o"], float)
    to = to[to < 0.5 * np.pi]  # a 90° node is the horizon limit: evaluate gives 0 there
    s = np.unique(np.concatenate([-to, to]))
    phi_o = np.where(s >= 0, phi_i + np.pi, phi_i) % (2 * np.pi)
    c = np.asarray(brdf.evaluate(theta_i, phi_i, np.abs(s), phi_o), float)
    return np.degrees(s), c.sum(axis=-1)


def _incidences(brdf) -> list[tuple[float, float]]:
    """(θi, φi) pairs read: θi nodes in :data:`THETA_I_RANGE_DEG` (else the one nearest 30°);
    for an anisotropic table φi along the tangent and the bitangent."""
    ti = np.asarray(brdf.grid["theta_i"], float)
    lo, hi = np.radians(THETA_I_RANGE_DEG)
    chosen = ti[(ti >= lo) & (ti <= hi)]
    if chosen.size == 0:
        chosen = ti[[int(np.argmin(np.abs(ti - np.radians(30.0))))]]
    phis = (0.0, 0.5 * np.pi) if brdf.grid.kind == "full4d" else (0.0,)
    return [(float(t), p) for t in chosen for p in phis]


def specular_lobe(brdf) -> Lobe | None:
    """The narrowest specular lobe of a measured table, or None (no lobe: diffuse, or no grid).

    Reads :func:`mirror_profile` at each incidence of :func:`_incidences` and keeps the
    profile whose :func:`half_width` is smallest relative to its node spacing (the one
    the grid resolves worst).
    """
    if getattr(brdf, "grid", None) is None:
        return None
    best = None
    for theta_i, phi_i in _incidences(brdf):
        width = half_width(*mirror_profile(brdf, theta_i, phi_i))
        if width is not None:
            lobe = Lobe(float(width[0]), float(width[1]), float(np.degrees(theta_i)))
            if best is None or lobe.hwhm_deg / lobe.step_deg < best.hwhm_deg / best.step_deg:
                best = lobe
    return best
