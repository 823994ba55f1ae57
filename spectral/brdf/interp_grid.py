"""Grid interpolation of measured BRDF tables: nearest and multilinear, and their kernels.

The registry of methods is :data:`spectral.brdf.interpolation.INTERPOLATORS`.
An interpolator is built once per table (``INTERPOLATORS[name](table, grid)``, cached by
:class:`spectral.MeasuredBRDF`) and then called with flat arrays of query angles already
inside the measured θ range; it returns (P, N) signals. The grazing-angle and horizon
policy lives in :meth:`spectral.MeasuredBRDF.evaluate`, shared by every method.

Both grid methods treat the axes by their type:

- θ: clamped to the node range; if the first node is θ = 0 the table row there is
  averaged over the paired azimuth axis (φ is undefined at the pole), so every method
  is continuous across the pole;
- φ: periodic with period 2π (the last node interpolates towards the first);
- dphi (isotropic grids): mirror-symmetric, queries are folded into [0, π] first.
"""

from __future__ import annotations

import numpy as np

from spectral.brdf.angles import TWO_PI
from spectral.brdf.grid import AngleGrid, axis_type

#: queries per block: keeps the per-corner temporaries in cache
CHUNK = 1 << 16
#: relative tolerance for treating node spacing as uniform (fast index path)
UNIFORM_RTOL = 1e-9


class Axis:
    """Lookup along one grid axis: nodes, periodicity, and a fast path for uniform spacing."""

    def __init__(self, nodes: np.ndarray, kind: str):
        self.nodes = np.asarray(nodes, dtype=float)
        self.n = self.nodes.size
        self.periodic = kind == "phi" and self.n > 1
        x = np.append(self.nodes, self.nodes[0] + TWO_PI) if self.periodic else self.nodes
        self.x = x
        d = np.diff(x)
        uniform = d.size > 0 and np.allclose(d, d[0], rtol=UNIFORM_RTOL)
        self.inv_step = 1.0 / d[0] if uniform else None
        # uniform run from the first node (kernel fast path of a non-uniform axis)
        run = int(np.argmin(np.isclose(d, d[0], rtol=UNIFORM_RTOL))) if d.size else 0
        self.prefix = (1.0 / d[0], float(x[run])) if not uniform and run >= 1 else (0.0, 0.0)

    def locate(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(i0, i1, t): table indices of the bracketing nodes and the weight of i1, in [0, 1]."""
        if self.n == 1:
            zero = np.zeros(q.shape, dtype=np.int32)
            return zero, zero, np.zeros(q.shape)
        u = self._unit(q)
        k = u.astype(np.int32)
        last = self.x.size - 2
        np.minimum(k, last, out=k)
        t = u - k
        np.clip(t, 0.0, 1.0, out=t)
        k1 = k + 1
        if self.periodic:
            k1[k1 == self.n] = 0
        return k, k1, t

    def _unit(self, q: np.ndarray) -> np.ndarray:
        """Query in node units: node k at u = k (fractional in between), clamped to the range."""
        lo = self.x[0]
        if self.periodic:
            # q - 2π floor(q/2π) is a cheaper np.mod
            q = q - lo
            q = q - TWO_PI * np.floor(q * (1.0 / TWO_PI))
            q = q + lo
        if self.inv_step is not None:
            u = (q - lo) * self.inv_step
            return np.clip(u, 0.0, self.x.size - 1.0, out=u)
        q = np.clip(q, lo, self.x[-1])
        k = np.clip(np.searchsorted(self.x, q, side="right") - 1, 0, self.x.size - 2)
        x0 = self.x[k]
        return k + (q - x0) / (self.x[k + 1] - x0)


def pole_averaged(table: np.ndarray, grid: AngleGrid) -> np.ndarray:
    """Copy of ``table`` (grid shape + (N,)) with θ = 0 rows averaged over their azimuth axis."""
    out = np.array(table, copy=True)
    names = grid.names
    pairs = {"full4d": (("theta_i", "phi_i"), ("theta_o", "phi_o")),
             "isotropic3d": (("theta_i", "dphi"), ("theta_o", "dphi")),
             # φd is undefined at θd = 0, and an isotropic f does not depend on it at θh = 0
             "halfdiff3d": (("theta_h", "phi_d"), ("theta_d", "phi_d"))}[grid.kind]
    for theta_name, phi_name in pairs:
        if grid[theta_name][0] != 0.0:
            continue
        t_ax, p_ax = names.index(theta_name), names.index(phi_name)
        row = [slice(None)] * out.ndim
        row[t_ax] = slice(0, 1)
        out[tuple(row)] = out[tuple(row)].mean(axis=p_ax, keepdims=True)
    return out


class _GridInterpolator:
    """Shared set-up of the grid methods: flat table, strides and one :class:`Axis` per axis.

    Lookups run in the compiled kernel :func:`spectral.render.kernels.grid_rows` (one pass per
    query, threads over query blocks) when numba is there and ``use_kernel`` is true;
    otherwise in the numpy reference below, which tests compare the kernel against: there
    the weighted sum over corners is a sparse (P × K) @ (K × N) product (scipy's CSR
    kernel, several times faster than numpy gathers with broadcast weights).
    """

    #: False: always the numpy reference path (tests set it per instance)
    use_kernel = True
    #: nearest node instead of the 2^d-corner multilinear sum (kernel path)
    nearest = False

    def __init__(self, table: np.ndarray, grid: AngleGrid):
        table = pole_averaged(table, grid)
        self.grid = grid
        self.n_bands = table.shape[-1]
        self.flat = np.ascontiguousarray(table.reshape(-1, self.n_bands))
        self.strides = [int(np.prod(grid.shape[k + 1:])) for k in range(len(grid.shape))]
        self.axes = [Axis(grid[n], axis_type(n)) for n in grid.names]

    def coordinates(self, theta_i, phi_i, theta_o, phi_o):
        """Query angles -> (coordinates along each table axis, extra row scale or None)."""
        return self.grid.coordinates(theta_i, phi_i, theta_o, phi_o), None

    def __call__(self, theta_i, phi_i, theta_o, phi_o, scale=None) -> np.ndarray:
        """(P, N) signals at flat query angles; ``scale`` (P,) multiplies each result row."""
        from spectral.render import kernels

        kernel = self.use_kernel and kernels.AVAILABLE
        coords, extra = (self._kernel_coordinates if kernel else self.coordinates)(
            theta_i, phi_i, theta_o, phi_o)
        if extra is not None:
            scale = extra if scale is None else scale * extra
        if kernel:
            return self._kernel_call(coords, scale, np.size(theta_i))
        # zeros: calloc'd pages that the kernel accumulates into (no separate fill pass)
        out = np.zeros((np.size(theta_i), self.n_bands), dtype=self.flat.dtype)
        for start in range(0, out.shape[0], CHUNK):
            sl = slice(start, start + CHUNK)
            locs = [ax.locate(np.asarray(c, dtype=float)[sl])
                    for ax, c in zip(self.axes, coords, strict=True)]
            index, weight = self._corners(locs, None if scale is None else scale[sl])
            _sparse_rows(index, weight, self.flat, out[sl])
        return out

    def _kernel_coordinates(self, theta_i, phi_i, theta_o, phi_o):
        """:meth:`coordinates` for the kernel path: the isotropic dphi fold, or a halfdiff3d
        grid's half/difference angles, in one compiled pass (numpy's take 5 and ~40 array
        operations). Subclasses with their own coordinates (the resampled half/difference
        interpolator) keep them."""
        from spectral.render import kernels

        if type(self).coordinates is not _GridInterpolator.coordinates or \
                self.grid.kind == "full4d":
            return self.coordinates(theta_i, phi_i, theta_o, phi_o)
        pi, po = (np.ascontiguousarray(a, dtype=float) for a in (phi_i, phi_o))
        if pi.ndim != 1 or pi.shape != po.shape:
            return self.coordinates(theta_i, phi_i, theta_o, phi_o)
        if self.grid.kind == "halfdiff3d":
            return _halfdiff_kernel(theta_i, pi, theta_o, po), None
        dphi = np.empty_like(pi)
        kernels.fold_dphi_into(pi, po, dphi)
        return (theta_i, theta_o, dphi), None

    def _kernel_call(self, coords, scale, n: int) -> np.ndarray:
        from spectral.render import kernels

        if getattr(self, "_kernel_axes", None) is None:
            self._kernel_axes = _kernel_axes(self.axes, self.strides)
        # contiguous float64 columns (no copy when they already are), as a tuple: no stacking
        cols = tuple(np.ascontiguousarray(np.broadcast_to(np.asarray(c, dtype=float), (n,)))
                     for c in coords)
        scale = np.empty(0) if scale is None else np.ascontiguousarray(
            np.broadcast_to(np.asarray(scale, dtype=float), (n,)))
        out = np.empty((n, self.n_bands), dtype=self.flat.dtype)
        kernels.run_blocks(kernels.grid_rows, n, cols, *self._kernel_axes, scale, self.flat,
                           out, self.nearest)
        return out


def _halfdiff_kernel(theta_i, phi_i, theta_o, phi_o) -> tuple[np.ndarray, ...]:
    """(θh, θd, φd folded) of flat float64 queries (φ already contiguous), compiled."""
    from spectral.render import kernels

    ti, to = (np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), phi_i.shape))
              for a in (theta_i, theta_o))
    out = tuple(np.empty_like(phi_i) for _ in range(3))
    kernels.run_blocks(kernels.halfdiff_rows, phi_i.size, ti, phi_i, to, phi_o, *out)
    return out


def _kernel_axes(axes: list[Axis], strides) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The axes as the kernel's arrays: (d, 6) rows (x size, n, periodic, 1/step or 0, and
    1/step and last node of a uniform run from the first node, or 0, 0), (d, M) node arrays
    (zero-padded) and (d,) int64 strides."""
    rows = np.array([(ax.x.size, ax.n, ax.periodic, ax.inv_step or 0.0, *ax.prefix)
                     for ax in axes], float)
    x = np.zeros((len(axes), max(ax.x.size for ax in axes)))
    for a, ax in enumerate(axes):
        x[a, :ax.x.size] = ax.x
    return rows, x, np.asarray(strides, dtype=np.int64)


class Multilinear(_GridInterpolator):
    """Multilinear interpolation in the angle grid (2^d corners, d = 3 or 4)."""

    def _corners(self, locs, scale):
        """Row-major (P, 2^d) flat indices and weights, built axis by axis with 1-D ops."""
        dtype = self.flat.dtype
        i0, i1, t = locs[0]
        t = t.astype(dtype)
        w0 = 1 - t if scale is None else (1 - t) * scale.astype(dtype)
        w1 = t if scale is None else t * scale.astype(dtype)
        index, weight = [i0 * self.strides[0], i1 * self.strides[0]], [w0, w1]
        for (i0, i1, t), stride in zip(locs[1:], self.strides[1:], strict=True):
            t = t.astype(dtype)
            a, b, u = i0 * stride, i1 * stride, 1 - t
            index = [x + y for x in index for y in (a, b)]
            weight = [x * y for x in weight for y in (u, t)]
        return np.stack(index, axis=1), np.stack(weight, axis=1)


class Nearest(_GridInterpolator):
    """Value of the nearest node along each axis (piecewise constant)."""

    nearest = True

    def _corners(self, locs, scale):
        idx = sum(np.where(t < 0.5, i0, i1) * s
                  for (i0, i1, t), s in zip(locs, self.strides, strict=True))
        w = np.ones(idx.size, dtype=self.flat.dtype) if scale is None else scale
        return idx[:, None], w[:, None].astype(self.flat.dtype)


def _sparse_rows(index: np.ndarray, weight: np.ndarray, flat: np.ndarray,
                 out: np.ndarray) -> None:
    """out[p] += Σ_c weight[p, c] · flat[index[p, c]] for every query p: out (P, N), zeroed
    by the caller.

    ``index`` (int32) and ``weight`` are (P, C): exactly the CSR layout of the matrix.
    """
    try:  # the C kernel behind csr_matrix @ dense: called directly it accumulates in place
        from scipy.sparse._sparsetools import csr_matvecs as _csr_matvecs
    except ImportError:  # pragma: no cover - private scipy API moved: use the public product
        _csr_matvecs = None
    p, c = index.shape
    indptr = np.arange(0, p * c + 1, c, dtype=np.int32)
    cols, data = index.astype(np.int32, copy=False).ravel(), weight.ravel()
    if _csr_matvecs is not None and out.flags.c_contiguous and data.dtype == flat.dtype:
        _csr_matvecs(p, flat.shape[0], flat.shape[1], indptr, cols, data, flat.ravel(),
                     out.reshape(-1))
        return
    from scipy.sparse import csr_matrix

    out += csr_matrix((data, cols, indptr), shape=(p, flat.shape[0])) @ flat
