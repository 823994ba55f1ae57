"""Grazing extrapolation of BRDF tables: from the last measured θ node to the horizon.

A table holds c = H (f cos θi) (:mod:`spectral.brdf.tables`). Tables from the rig, the
analytic materials and most importers stop short of 90° (a rig cannot measure at the
horizon). :func:`extend_to_horizon` appends θ nodes up to exactly 90° on the θi and θo axes,
so that every interpolation method sees one table that reaches the horizon:

- along θi the BRDF f = c / cos θi is extrapolated (the data's trend, or the physics of the
  model class: :data:`EXTRAPOLATIONS`) and multiplied back by cos θi, so c is continuous at
  the last node and falls to 0 at θi = 90°;
- along θo (fixed θi) c is proportional to f and is extrapolated directly: f does not vanish
  at grazing view.

Bounds (f_n, θn: the last node; negative table values count as 0): a falling trend stops at
:data:`FALL_MIN` f_n (a steep last step of a coarse grid must not reach 0 before the
horizon); a rising trend's slope is clamped to f_n tan θn, so f_ext grows by at most
f_n (π/2 − θn) tan θn ≤ f_n (at most doubles) and c = f_ext cos θi is non-increasing from
θn to 90°: d(f cos θ)/dθ = f' cos θ − f sin θ ≤ f_n tan θn cos θn − f_n sin θn = 0.

Tables that already reach 90° (the RGL importer samples its tensor to the horizon, where
the source has data) are returned unchanged.

References
----------
Ngan, A., Durand, F., Matusik, W. (2005). Experimental analysis of BRDF models. EGSR,
117–126, doi:10.2312/EGWR/EGSR05/117-126 (measured tables stop short of grazing; fitted models
extrapolate there). Dupuy, J., Jakob, W. (2018). An adaptive parameterization for
efficient material acquisition and rendering. ACM TOG 37(6), 274,
doi:10.1145/3272127.3275059 (the RGL tensors, which cover the hemisphere to 90°).
"""

from __future__ import annotations

import numpy as np

from spectral.brdf.grid import AngleGrid
from spectral.core.errors import SpectralError

HALF_PI = 0.5 * np.pi
#: a table whose last θ node lies within this of 90° (radians) already reaches the horizon
AT_HORIZON = 1e-9
#: a falling f trend is held at this fraction of the last node's f
FALL_MIN = 0.5
#: largest spacing of the appended θ nodes (radians): c is linear between nodes, and over
#: 2.5° linear interpolation of cos θ near 90° is within 0.03 % (a Lambertian stays exact
#: to that); the kernel locates the measured uniform run directly, the tail by search
MAX_STEP = np.radians(2.5)


def _linear(f_last: np.ndarray, f_prev: np.ndarray, dtheta: float, t: np.ndarray,
            tan_last: float) -> np.ndarray:
    """f along the trend of the last two nodes, slope ≤ f_n tan θn, f ≥ FALL_MIN f_n.

    f_last, f_prev : (..., N) rows at the last two nodes; dtheta : their spacing (rad);
    t : (K,) distances of the new nodes beyond the last (rad). Returns (K, ..., N).
    """
    f_last = np.maximum(f_last, 0.0)
    slope = (f_last - f_prev) / dtheta if dtheta > 0 else np.zeros_like(f_last)
    slope = np.minimum(slope, f_last * tan_last)
    t = t.reshape((-1,) + (1,) * f_last.ndim)
    return np.maximum(f_last + slope * t, FALL_MIN * f_last)


def _constant(f_last: np.ndarray, f_prev: np.ndarray, dtheta: float, t: np.ndarray,
              tan_last: float) -> np.ndarray:
    """f held at the last node (a Lambertian's f is constant). Returns (K, ..., N)."""
    return np.broadcast_to(np.maximum(f_last, 0.0), (t.size,) + f_last.shape).copy()


#: rule name -> f(f_last, f_prev, dtheta, t, tan θn) -> (K, ..., N) extrapolated f
EXTRAPOLATIONS = {"linear": _linear, "constant": _constant}
#: model classes (``provenance["model"]``) whose physics fixes the rule
MODEL_RULES = {"Lambertian": "constant"}


def rule_for(provenance: dict | None) -> str:
    """The rule for a material: its model class's (:data:`MODEL_RULES`), else "linear"."""
    model = str((provenance or {}).get("model", ""))
    return MODEL_RULES.get(model, "linear")


def horizon_nodes(nodes: np.ndarray) -> np.ndarray:
    """θ nodes (radians) to append so that the axis ends at exactly π/2; empty if it does.

    The gap from the last node to 90° is split evenly into steps of at most :data:`MAX_STEP`.
    """
    last = float(nodes[-1])
    gap = HALF_PI - last
    if gap <= AT_HORIZON:
        return np.empty(0)
    n = int(np.ceil(gap / MAX_STEP - 1e-6))
    out = last + gap * np.arange(1, n + 1) / n
    out[-1] = HALF_PI
    return out


def _extend_axis(c: np.ndarray, nodes: np.ndarray, axis: int, cosine: bool,
                 rule: str) -> tuple[np.ndarray, np.ndarray]:
    """c (grid shape + (N,)) extended along ``axis`` to π/2: (new table, new nodes).

    ``cosine``: the axis is θi, whose cos θi the table contains (extrapolate f = c / cos θi,
    then multiply back); otherwise c itself is extrapolated.
    """
    new = horizon_nodes(nodes)
    if new.size == 0:
        return c, nodes
    cos = np.cos(nodes[-2:]) if cosine else np.ones(min(2, nodes.size))
    last = np.take(c, nodes.size - 1, axis=axis) / cos[-1]
    prev = np.take(c, nodes.size - 2, axis=axis) / cos[0] if nodes.size > 1 else last
    dtheta = float(nodes[-1] - nodes[-2]) if nodes.size > 1 else 0.0
    f = EXTRAPOLATIONS[rule](last, prev, dtheta, new - nodes[-1], float(np.tan(nodes[-1])))
    if cosine:
        f = f * np.maximum(np.cos(new), 0.0).reshape((-1,) + (1,) * last.ndim)
        f[-1] = 0.0  # cos(π/2) is 6e-17, not 0
    rows = np.moveaxis(f.astype(c.dtype, copy=False), 0, axis)
    return np.concatenate([c, rows], axis=axis), np.concatenate([nodes, new])


def extend_to_horizon(signals: np.ndarray, grid: AngleGrid,
                      rule: str = "linear") -> tuple[np.ndarray, AngleGrid]:
    """A table extended to θi = θo = 90°: (signals, grid) with appended θ nodes.

    Parameters
    ----------
    signals : grid shape + (N,), calibrated c = H (f cos θi), any float dtype.
    grid : AngleGrid of ``signals`` (full4d or isotropic3d; a halfdiff3d grid covers the
        hemisphere already and is returned unchanged).
    rule : key of :data:`EXTRAPOLATIONS`: "linear" follows the f trend of the last two θ
        nodes (bounded, see the module doc), "constant" holds f.

    Returns
    -------
    (signals, grid) : the extended table (same dtype; the measured nodes unchanged, so c is
        continuous at the last node) and its grid. Unchanged when both θ axes reach 90°.
    """
    if rule not in EXTRAPOLATIONS:
        raise SpectralError(f"unknown grazing extrapolation {rule!r}; expected one of "
                            f"{sorted(EXTRAPOLATIONS)}")
    if grid.kind == "halfdiff3d":  # θh, θd span every direction above the horizon
        return signals, grid
    c = np.asarray(signals)
    axes = dict(grid.axes)
    # θo first: its new rows are c at the measured θi; then θi extends every θo, new ones too
    for name, cosine in (("theta_o", False), ("theta_i", True)):
        c, axes[name] = _extend_axis(c, grid[name], grid.names.index(name), cosine, rule)
    if all(axes[n] is grid[n] for n in ("theta_i", "theta_o")):
        return signals, grid
    return c, AngleGrid(grid.kind, axes, rule=grid.rule)
