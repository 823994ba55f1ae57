"""Importance sampling of a material's reflectance: per-θo tables from its own signals.

For the BRDF half of multiple importance sampling (:mod:`app.core.mis`) a material gets a
:class:`BRDFSampler`: for each of ``n_theta_o`` view elevations, a piecewise-constant
density over the incident hemisphere in cells of (θi, Δφ = φi − φo), built from the
material's own camera signals summed over bands (a luminance proxy of f · cos θi, the
quantity that multiplies the light), as measured-BRDF renderers tabulate their
luminance (Dupuy & Jakob 2018 warp the table itself; a tabulated cell density is the
simple, exact-pdf form of the same idea). A defensive share ``defensive`` of cosine
sampling keeps the density positive wherever cos θi > 0, so a lobe narrower than a cell
costs variance, never bias.

The density is per unit solid angle (sr⁻¹) and is *exactly* the density of the
directions :meth:`BRDFSampler.sample` draws: the MIS weights need both. The view's
azimuth is ignored (the tables are built at φo = 0 and indexed by Δφ): for an
anisotropic material the density is then a coarser fit of its lobe, still exact as a
density.

References
----------
Veach, E. (1997). Robust Monte Carlo Methods for Light Transport Simulation, ch. 9.
Dupuy, J., Jakob, W. (2018). An adaptive parameterization for efficient material
acquisition and rendering. ACM TOG 37(6).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spectral.core.errors import SpectralError
from spectral.render.kernels import numba

#: Default table resolution: view elevations, incident elevations, azimuth differences.
N_THETA_O, N_THETA, N_PHI = 16, 45, 90
#: Share of cosine-weighted hemisphere sampling in the mixture (keeps the pdf > 0).
DEFENSIVE = 0.1
HALF_PI = np.pi / 2.0
TWO_PI = 2.0 * np.pi


def _cell_solid_angles(n_theta: int, n_phi: int) -> np.ndarray:
    """(n_theta,) solid angle (sr) of one cell of each θi row of the hemisphere."""
    cos_edges = np.cos(np.linspace(0.0, HALF_PI, n_theta + 1))
    return (cos_edges[:-1] - cos_edges[1:]) * (TWO_PI / n_phi)


def _row_cdfs(weights: np.ndarray) -> np.ndarray:
    """(..., C + 1) normalised cumulative sums of (..., C) non-negative weights, row-offset.

    The rows (all leading axes flattened, in order) run from r to r + 1, so one
    ``searchsorted`` of ``r + u`` over the flattened array inverts every row at once. A
    row of zero weight becomes uniform.
    """
    c = weights.shape[-1]
    w = weights.reshape(-1, c)
    cdf = np.concatenate([np.zeros((len(w), 1)), np.cumsum(w, axis=1)], axis=1)
    total = cdf[:, -1:]
    uniform = np.linspace(0.0, 1.0, c + 1)[None, :]
    cdf = np.where(total > 0, cdf / np.where(total > 0, total, 1.0), uniform)
    cdf[:, -1] = 1.0
    return (cdf + np.arange(len(w))[:, None]).reshape(weights.shape[:-1] + (c + 1,))


def _invert(cdf: np.ndarray, row: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bin of ``u`` in each flattened row ``row`` of a row-offset ``cdf``, and the fraction
    of the way through it (zero-weight bins are never chosen)."""
    width = cdf.shape[-1]
    flat = cdf.reshape(-1)
    k = np.searchsorted(flat, row + u, side="right") - 1
    k = np.clip(k, row * width, row * width + width - 2)
    lo, hi = flat[k], flat[k + 1]
    frac = np.where(hi > lo, (row + u - lo) / np.where(hi > lo, hi - lo, 1.0), 0.5)
    return k - row * width, np.clip(frac, 0.0, 1.0 - 1e-12)


@dataclass(frozen=True, eq=False)
class BRDFSampler:
    """Cell densities of one material (see the module docstring).

    The density of a cell is (1 − d) times the table's plus d times the cell mean of
    cos θi / π (d = ``defensive``): piecewise constant, so the two-level inversion of
    :meth:`sample` (θi row by its marginal, then Δφ in the row, each remainder placing the
    point in the cell uniformly in solid angle; pbrt's ``Distribution2D``) draws exactly
    it, and keeps the stratification of the uniforms it is given.

    Attributes
    ----------
    density : (B, T, P) float64, sr⁻¹, per view bin b, θi row t, Δφ column.
    row_cdf : (B, T + 1), col_cdf : (B, T, P + 1), row-offset cumulative probabilities.
    """

    density: np.ndarray
    row_cdf: np.ndarray
    col_cdf: np.ndarray

    @classmethod
    def of(cls, material, *, n_theta_o: int = N_THETA_O, n_theta: int = N_THETA,
           n_phi: int = N_PHI, defensive: float = DEFENSIVE) -> BRDFSampler:
        """Tables of ``material`` (anything with ``evaluate(θi, φi, θo, φo) -> (..., N)``)."""
        if not 0.0 < defensive <= 1.0:
            raise SpectralError(f"defensive share must be in (0, 1], got {defensive}")
        to = (np.arange(n_theta_o) + 0.5) * HALF_PI / n_theta_o
        cos_edges = np.cos(np.linspace(0.0, HALF_PI, n_theta + 1))
        cos_mid = (cos_edges[:-1] + cos_edges[1:]) / 2.0  # the cell mean of cos θ
        dphi = (np.arange(n_phi) + 0.5) * TWO_PI / n_phi
        TO, TI, DP = np.meshgrid(to, np.arccos(cos_mid), dphi, indexing="ij")
        c = np.asarray(material.evaluate(TI, DP, TO, np.zeros_like(TO)), float)
        value = np.nan_to_num(c.sum(axis=-1), nan=0.0, posinf=0.0, neginf=0.0).clip(min=0.0)
        omega = _cell_solid_angles(n_theta, n_phi)[None, :, None]
        total = (value * omega).sum(axis=(1, 2), keepdims=True)
        cosine = np.broadcast_to(cos_mid[None, :, None] / np.pi, value.shape)
        table = np.where(total > 0, value / np.where(total > 0, total, 1.0), cosine)
        density = (1.0 - defensive) * table + defensive * cosine
        cells = density * omega
        return cls(density, _row_cdfs(cells.sum(axis=2)), _row_cdfs(cells))

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.density.shape

    def _view_bin(self, theta_o) -> np.ndarray:
        b = self.shape[0]
        return np.clip((np.asarray(theta_o, float) / HALF_PI * b).astype(np.int64), 0, b - 1)

    def pdf(self, theta_o, phi_o, theta_i, phi_i) -> np.ndarray:
        """Density (sr⁻¹) of drawing direction (θi, φi) for view (θo, φo); 0 below the horizon.

        All arguments broadcast; radians in the local shading frame.
        """
        _, nt, nph = self.shape
        ti = np.asarray(theta_i, float)
        it = np.clip((np.clip(ti, 0.0, HALF_PI) / HALF_PI * nt).astype(np.int64), 0, nt - 1)
        dphi = np.mod(np.asarray(phi_i, float) - np.asarray(phi_o, float), TWO_PI)
        ip = np.clip((dphi / TWO_PI * nph).astype(np.int64), 0, nph - 1)
        return np.where(ti < HALF_PI, self.density[self._view_bin(theta_o), it, ip], 0.0)

    def sample(self, theta_o, phi_o, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Directions for views (n,) from uniforms u (n, 2) in [0, 1): (θi, φi, pdf), each (n,).

        u[:, 0] picks the θi row (its remainder: cos θ in the row), u[:, 1] the Δφ column
        (its remainder: φ in the cell). The compiled kernel (:func:`_sample_kernel`) does
        the same arithmetic per sample as :meth:`sample_numpy`, which tests compare it with.
        """
        if numba is None:
            return self.sample_numpy(theta_o, phi_o, u)
        theta_o, phi_o = (np.ascontiguousarray(a, float).reshape(-1) for a in (theta_o, phi_o))
        u = np.ascontiguousarray(u, float).reshape(-1, 2)
        out = tuple(np.empty(theta_o.size) for _ in range(3))
        _sample_kernel(self.row_cdf.reshape(self.shape[0], -1), self.col_cdf.reshape(-1, self.shape[2] + 1),
                       self.density, theta_o, phi_o, u, *out)
        return out

    def sample_numpy(self, theta_o, phi_o, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The numpy reference of :meth:`sample`."""
        theta_o, phi_o, u = (np.asarray(a, float) for a in (theta_o, phi_o, u))
        _, nt, nph = self.shape
        b = self._view_bin(theta_o)
        it, f_t = _invert(self.row_cdf, b, u[:, 0])
        ip, f_p = _invert(self.col_cdf, b * nt + it, u[:, 1])
        c0, c1 = np.cos(it * HALF_PI / nt), np.cos((it + 1) * HALF_PI / nt)
        theta_i = np.arccos(np.clip(c0 + f_t * (c1 - c0), 1e-7, 1.0))
        phi_i = np.mod(phi_o + (ip + f_p) * TWO_PI / nph, TWO_PI)
        return theta_i, phi_i, self.pdf(theta_o, phi_o, theta_i, phi_i)


def _search(row, u: float) -> tuple[int, float]:
    """Bin of ``u`` in one row of a normalised cdf (offset removed) and the fraction through it."""
    lo, hi = 0, row.size - 1  # invariant: row[lo] - row[0] <= u < row[hi] - row[0]
    base = row[0]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if row[mid] - base <= u:
            lo = mid
        else:
            hi = mid
    width = row[lo + 1] - row[lo]
    frac = (u - (row[lo] - base)) / width if width > 0 else 0.5
    return lo, min(max(frac, 0.0), 1.0 - 1e-12)


def _sample_kernel_py(row_cdf, col_cdf, density, theta_o, phi_o, u, theta_i, phi_i, pdf):
    b_n, nt, nph = density.shape
    for k in range(theta_o.size):
        b = min(max(int(theta_o[k] / HALF_PI * b_n), 0), b_n - 1)
        it, f_t = _search(row_cdf[b], u[k, 0])
        ip, f_p = _search(col_cdf[b * nt + it], u[k, 1])
        c0, c1 = np.cos(it * HALF_PI / nt), np.cos((it + 1) * HALF_PI / nt)
        ti = np.arccos(min(max(c0 + f_t * (c1 - c0), 1e-7), 1.0))
        pi = (phi_o[k] + (ip + f_p) * TWO_PI / nph) % TWO_PI
        theta_i[k], phi_i[k] = ti, pi
        row_t = min(int(ti / HALF_PI * nt), nt - 1)  # as pdf(): the cell of the point drawn
        col_p = min(int(((pi - phi_o[k]) % TWO_PI) / TWO_PI * nph), nph - 1)
        pdf[k] = density[b, row_t, col_p]


if numba is not None:
    _search = numba.njit(cache=True, nogil=True)(_search)
    _sample_kernel = numba.njit(cache=True, nogil=True)(_sample_kernel_py)
else:  # pragma: no cover - numba ships with cadquery
    _sample_kernel = _sample_kernel_py
