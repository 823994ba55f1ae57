"""Table transformations of :class:`spectral.MeasuredBRDF`: isotropic reduction and
reciprocity folding. Both return new tables and record what was done in the provenance."""

from __future__ import annotations

import numpy as np

from spectral.brdf.angles import TWO_PI
from spectral.brdf.grid import AngleGrid
from spectral.core.errors import SpectralError


def to_isotropic(brdf, dphi_nodes=None):
    """Average a full 4D table over φi at fixed |φo − φi| (both signs): isotropic3d table.

    The average uses the multilinear interpolant at φi = every φi node, φo = φi ± dphi, so
    φo need not coincide with a node. Values are in raw signal units (calibration kept).
    """
    if brdf.grid.kind != "full4d":
        return brdf
    g = brdf.grid
    if dphi_nodes is None:
        dphi_nodes = g["phi_o"][g["phi_o"] <= np.pi + 1e-9]
    dphi = np.asarray(dphi_nodes, dtype=float)
    grid = AngleGrid("isotropic3d", {"theta_i": g["theta_i"], "theta_o": g["theta_o"],
                                     "dphi": dphi})
    ti, to, dp, phi_i, sign = np.meshgrid(g["theta_i"], g["theta_o"], dphi, g["phi_i"],
                                          (1.0, -1.0), indexing="ij")
    c = brdf.evaluate(ti, phi_i, to, np.mod(phi_i + sign * dp, TWO_PI))
    signals = (c.mean(axis=(3, 4)) / brdf.calibration_scale).astype(brdf.signals.dtype)
    prov = dict(brdf.provenance, reduction="to_isotropic: mean over phi_i and ±dphi")
    return brdf.with_signals(signals, grid, isotropic=True, provenance=prov)


def fold_reciprocity(brdf):
    """Average c(i, o) with c(o, i) cosθi / cosθo (Helmholtz reciprocity of f).

    Needs the i and o axes to carry the same nodes (θi = θo; φi = φo for full grids).
    The result is marked ``reciprocal=True``.
    """
    g = brdf.grid
    if g.kind == "halfdiff3d":
        raise SpectralError("reciprocity folding needs a (θi, θo) grid; a half/difference "
                            "grid swaps i and o by φd -> φd + π, not by a transpose")
    if not np.array_equal(g["theta_i"], g["theta_o"]) or (
            g.kind == "full4d" and not np.array_equal(g["phi_i"], g["phi_o"])):
        raise SpectralError("reciprocity folding needs identical incident and outgoing nodes; "
                            f"grid is {g.describe()}")
    s = np.asarray(brdf.signals, dtype=float)
    axes = (2, 3, 0, 1, 4) if g.kind == "full4d" else (1, 0, 2, 3)
    swapped = np.transpose(s, axes)
    cos = np.cos(g["theta_i"])
    shape_i = [1] * s.ndim
    shape_o = [1] * s.ndim
    shape_i[0] = cos.size
    shape_o[2 if g.kind == "full4d" else 1] = cos.size
    ratio = cos.reshape(shape_i) / cos.reshape(shape_o)
    folded = 0.5 * (s + swapped * ratio)
    prov = dict(brdf.provenance, reciprocity="folded: mean of c(i,o) and c(o,i)cos_i/cos_o")
    return brdf.with_signals(folded.astype(brdf.signals.dtype), reciprocal=True, provenance=prov)
