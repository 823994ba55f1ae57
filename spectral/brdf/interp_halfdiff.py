"""The "rusinkiewicz" interpolator: interpolation in half/difference coordinates.

A specular peak lies along θh = 0 whatever θd is, so interpolating along θd at small θh
keeps a peak that falls between the nodes of a coarse (θi, θo) grid, where multilinear
interpolation in the angle grid blends it with off-specular nodes and loses it.

At first use the table is resampled into a regular half/difference grid (cached by
:class:`spectral.MeasuredBRDF`): the measured nodes, converted to (θh, θd, φd) (isotropic)
or (θh, φh, θd, φd) (full), are triangulated (Delaunay) and interpolated linearly; hd
grid nodes outside the measured region take the nearest sample. Full 4D tables have too
many nodes for a 4D Delaunay triangulation; they are resampled by inverse-distance
weighting of the nearest samples in an embedding where θh distances count
:data:`THETA_H_WEIGHT` times more, so that a node near θh = 0 draws on specular
samples rather than off-specular ones. Queries are then multilinear in that grid.
The table values interpolated are f-like, c / cos θi (the
cos θi is not a function of the half/difference angles); the query's cos θi is
multiplied back.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator

from spectral.brdf.angles import TWO_PI, angles_to_half_diff
from spectral.brdf.grid import AngleGrid
from spectral.brdf.interp_grid import Axis, Multilinear, pole_averaged

HALF_PI = 0.5 * np.pi
#: hd grid resolution: nodes along sqrt(θh/(π/2)), θd and φd (isotropic) ...
ISO_SHAPE = (46, 46, 46)
#: ... and along sqrt-θh, φh, θd, φd (full 4D tables)
FULL_SHAPE = (20, 24, 16, 24)
#: samples this close to θh = 0 or θd = 0 have an undefined azimuth: replicated over it
POLE_EPS = 1e-6
#: full 4D resampling: neighbours, and extra weight of θh distances (keeps peaks)
IDW_NEIGHBOURS = 8
THETA_H_WEIGHT = 3.0
IDW_CHUNK = 1 << 15
#: approximate neighbour search (relative distance slack): 3x faster, weights barely change
IDW_EPS = 0.3
#: isotropic tables with more samples (with symmetry copies) than this use IDW
DELAUNAY_MAX = 6000
#: table rows with cos θi below this are the horizon limit (spectral.brdf.grazing)
HORIZON_COS = 1e-9


class HalfDiff(Multilinear):
    """Multilinear lookup in a half/difference grid resampled from an angle-grid table,
    plus a node correction: the residual table − (hd lookup at the nodes), interpolated
    multilinearly in the angle grid, is added back. The result is exact at the nodes;
    between them the residual is small wherever the hd grid is accurate, so a peak
    between nodes is kept."""

    def __init__(self, table: np.ndarray, grid: AngleGrid):
        table = pole_averaged(table, grid)
        self.iso = grid.kind == "isotropic3d"
        self.n_bands = table.shape[-1]
        ti, pi, to, po = grid.nodes()
        # a θi = 90° row (the horizon limit) has no finite f: the residual below keeps it
        above = (np.cos(ti) > HORIZON_COS).ravel()
        f = (table / np.maximum(np.cos(ti), HORIZON_COS)[..., None]).reshape(-1, self.n_bands)
        points = _hd_points(ti, pi, to, po, self.iso)
        axes_nodes = _hd_axes(ISO_SHAPE if self.iso else FULL_SHAPE, self.iso)
        hd_table = _resample(points[above], f[above], axes_nodes, self.iso)
        self.flat = np.ascontiguousarray(hd_table.reshape(-1, self.n_bands)).astype(table.dtype)
        shape = hd_table.shape[:-1]
        self.strides = [int(np.prod(shape[k + 1:])) for k in range(len(shape))]
        kinds = ("theta", "theta", "dphi") if self.iso else ("theta", "phi", "theta", "phi")
        self.axes = [Axis(n, k) for n, k in zip(axes_nodes, kinds, strict=True)]
        at_nodes = super().__call__(*(a.ravel() for a in (ti, pi, to, po)))
        self.residual = Multilinear(table - at_nodes.reshape(table.shape), grid)

    def __call__(self, theta_i, phi_i, theta_o, phi_o, scale=None) -> np.ndarray:
        out = super().__call__(theta_i, phi_i, theta_o, phi_o, scale)
        out += self.residual(theta_i, phi_i, theta_o, phi_o, scale)
        return np.maximum(out, 0, out=out)

    def coordinates(self, theta_i, phi_i, theta_o, phi_o):
        return _hd_coordinates(theta_i, phi_i, theta_o, phi_o, self.iso), np.cos(theta_i)


def _hd_coordinates(ti, pi, to, po, iso: bool) -> tuple[np.ndarray, ...]:
    """Coordinates of the hd grid: (√(θh/90°), θd, φd folded) or (√(θh/90°), φh, θd, φd + φh).

    Full tables use φd + φh, the azimuth of d measured from the tangent: at θh = 0 (where φh
    is undefined) an anisotropic BRDF depends on that sum only, so with it the coordinates
    stay continuous across the pole.
    """
    th, ph, td, pd = angles_to_half_diff(ti, pi, to, po)
    uh = np.sqrt(th / HALF_PI)
    if iso:
        return uh, td, _fold_pi(pd)
    return uh, ph, td, np.mod(pd + ph, TWO_PI)


def _fold_pi(phi_d):
    """Isotropic materials are mirror-symmetric: φd and 2π − φd are the same point."""
    return np.where(phi_d > np.pi, TWO_PI - phi_d, phi_d)


def _hd_axes(shape, iso: bool) -> list[np.ndarray]:
    uh = np.linspace(0.0, 1.0, shape[0])
    if iso:
        return [uh, np.linspace(0.0, HALF_PI, shape[1]), np.linspace(0.0, np.pi, shape[2])]
    return [uh, np.linspace(0.0, TWO_PI, shape[1], endpoint=False),
            np.linspace(0.0, HALF_PI, shape[2]), np.linspace(0.0, TWO_PI, shape[3], endpoint=False)]


def _hd_points(ti, pi, to, po, iso: bool) -> np.ndarray:
    """(K, 3|4) coordinates of the table nodes in the resampling space."""
    return np.column_stack([np.ravel(a) for a in _hd_coordinates(ti, pi, to, po, iso)])


def _with_ghosts(points: np.ndarray, values: np.ndarray, axes_nodes):
    """Isotropic samples (uh, θd, φd) plus the copies that express their symmetries:
    at θh = 0 the azimuth φd is undefined (replicated over the φd nodes), and
    φd ∈ [0, π] is mirror-symmetric (copies at −φd close the triangulation)."""
    at_pole = points[:, 0] < POLE_EPS
    pts, vals = [points], [values]
    for a in axes_nodes[2]:
        p = points[at_pole].copy()
        p[:, 2] = a
        pts.append(p)
        vals.append(values[at_pole])
    points, values = np.concatenate(pts), np.concatenate(vals)
    mirror = points.copy()
    mirror[:, 2] = -mirror[:, 2]
    return np.concatenate([points, mirror]), np.concatenate([values, values])


def _embed_iso(points: np.ndarray) -> np.ndarray:
    """(uh, θd, φd) -> (w·uh, θd cos φd, θd sin φd): θd = 0 is one point whatever φd;
    w = THETA_H_WEIGHT for the distance-weighted resampling (1 changes nothing for Delaunay)."""
    uh, td, pd = points.T
    return np.column_stack([THETA_H_WEIGHT * uh, td * np.cos(pd), td * np.sin(pd)])


def _resample(points, values, axes_nodes, iso: bool) -> np.ndarray:
    """hd grid table (axes shape + (N,)) from the samples: Delaunay for small isotropic
    tables (coarse grids, where peaks need it; qhull is slow on large regular grids),
    inverse-distance weighting otherwise."""
    if not iso:
        return _resample_idw(_embed(points), values, axes_nodes, _embed)
    from scipy.spatial import QhullError

    points, values = _with_ghosts(points, values.astype(float), axes_nodes)
    if points.shape[0] <= DELAUNAY_MAX:
        try:
            return _resample_delaunay(points, values, axes_nodes)
        except QhullError:
            pass  # degenerate tables (a single θ or φ node): no 3D triangulation exists
    return _resample_idw(_embed_iso(points), values, axes_nodes, _embed_iso)


def _resample_delaunay(points, values, axes_nodes) -> np.ndarray:
    """Linear (Delaunay) interpolation of isotropic samples at the hd nodes, nearest outside."""
    points, unique = np.unique(np.round(_embed_iso(points), 9), axis=0, return_index=True)
    values = values[unique]
    mesh = np.meshgrid(*axes_nodes, indexing="ij")
    query = _embed_iso(np.column_stack([m.ravel() for m in mesh]))
    out = LinearNDInterpolator(points, values, fill_value=np.nan)(query)
    missing = np.isnan(out[:, 0])
    if missing.any():
        out[missing] = NearestNDInterpolator(points, values)(query[missing])
    return np.maximum(out, 0.0).reshape(mesh[0].shape + (values.shape[1],))


def _embed(points: np.ndarray) -> np.ndarray:
    """(θh, φh, θd, φd) -> 4 Cartesian coordinates: φ periodic and the poles single points."""
    uh, ph, td, pd = points.T
    r = THETA_H_WEIGHT * uh
    return np.column_stack([r * np.cos(ph), r * np.sin(ph), td * np.cos(pd), td * np.sin(pd)])


def _resample_idw(embedded, values, axes_nodes, embed) -> np.ndarray:
    """Inverse-distance weighting of the nearest samples (embedded coordinates) at the hd
    grid nodes (embedded by ``embed``)."""
    from scipy.sparse import csr_matrix
    from scipy.spatial import cKDTree

    tree = cKDTree(embedded)
    points = embedded
    mesh = np.meshgrid(*axes_nodes, indexing="ij")
    query = embed(np.column_stack([m.ravel() for m in mesh]))
    out = np.empty((query.shape[0], values.shape[1]))
    k = min(IDW_NEIGHBOURS, points.shape[0])
    for start in range(0, query.shape[0], IDW_CHUNK):
        d, idx = tree.query(query[start:start + IDW_CHUNK], k=k, eps=IDW_EPS)
        d, idx = d.reshape(len(d), -1), idx.reshape(len(idx), -1)
        w = 1.0 / (d * d + 1e-12)
        w /= w.sum(axis=1, keepdims=True)
        m = csr_matrix((w.ravel(), idx.ravel(), np.arange(0, w.size + 1, k)),
                       shape=(len(w), points.shape[0]))
        out[start:start + len(w)] = m @ values
    return np.maximum(out, 0.0).reshape(mesh[0].shape + (values.shape[1],))
