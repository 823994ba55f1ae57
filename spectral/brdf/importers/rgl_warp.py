"""Evaluation of an RGL (Dupuy & Jakob 2018) adaptive-parameterisation BRDF, vectorised.

This follows Mitsuba 3's ``measured`` plugin (src/bsdfs/measured.cpp) and its
``Marginal2D`` warps (include/mitsuba/core/distr_2d.h): the half vector is mapped to the
unit square (θ → √(2θ/π), φ → (φ + π)/2π), the conditional VNDF warp of the incident
direction is inverted to find the sample position, the RGB table is bilinearly looked up
there, and the Jacobian NDF / (4 σ) is applied. Tables depend on the parameters (φi, θi),
interpolated linearly between their nodes.

Reference: J. Dupuy, W. Jakob, "An Adaptive Parameterization for Efficient Material
Acquisition and Rendering", ACM TOG 37(6) 2018, doi:10.1145/3272127.3275059.
"""

from __future__ import annotations

import numpy as np

HALF_PI = 0.5 * np.pi


def theta2u(theta):
    return np.sqrt(np.asarray(theta) * (2.0 / np.pi))


def phi2u(phi):
    return (np.asarray(phi) + np.pi) / (2.0 * np.pi)


def elevation(d: np.ndarray) -> np.ndarray:
    """Angle from +z of unit vectors (..., 3), accurate near the pole (Mitsuba's form)."""
    dist = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + (d[..., 2] - 1.0) ** 2)
    return 2.0 * np.arcsin(np.clip(0.5 * dist, -1.0, 1.0))


def param_weights(values: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(index, weight of index + 1) per parameter value (Distribution2D::interpolate_weights)."""
    if values.size == 1:
        return np.zeros(p.shape, dtype=np.intp), np.zeros(p.shape)
    k = np.clip(np.searchsorted(values, p, side="left") - 1, 0, values.size - 2)
    w = np.clip((p - values[k]) / (values[k + 1] - values[k]), 0.0, 1.0)
    return k, w


class Warp2D:
    """A Marginal2D over slices (P0, P1, ..., ny, nx), continuous variant.

    ``normalize``/``cdf`` as in Mitsuba: the VNDF is normalised and has CDFs (for
    invert), the RGB and NDF tables are plain bilinear interpolants.
    """

    def __init__(self, data: np.ndarray, params: list[np.ndarray], cdf: bool):
        data = np.asarray(data, dtype=float)
        self.params = [np.asarray(p, dtype=float) for p in params]
        self.ny, self.nx = data.shape[-2:]
        self.data = data
        if cdf:
            cond = np.zeros_like(data)
            cond[..., 1:] = np.cumsum(0.5 * (data[..., :-1] + data[..., 1:]), axis=-1)
            rows = cond[..., -1]
            marg = np.zeros(rows.shape)
            marg[..., 1:] = np.cumsum(0.5 * (rows[..., :-1] + rows[..., 1:]), axis=-1)
            norm = 1.0 / marg[..., -1:]
            self.data = data * norm[..., None]
            self.cond = cond * norm[..., None]
            self.marg = marg * norm

    def _slices(self, param_values):
        """Corner slice indices and weights of the parameter interpolation."""
        corners = [((), 1.0)]
        for values, p in zip(self.params, param_values, strict=True):
            k, w = param_weights(values, np.asarray(p, float))
            step = [(k, 1.0 - w)] if values.size == 1 else [(k, 1.0 - w), (k + 1, w)]
            corners = [(idx + (ki,), wc * wk) for idx, wc in corners for ki, wk in step]
        return corners

    def _lookup(self, table, corners, *index):
        out = 0.0
        for idx, w in corners:
            out = out + w * table[idx + index]
        return out

    def _cell(self, pos: np.ndarray):
        """Patch indices (ix, iy) and position inside it of points in [0, 1]² (x then y)."""
        u = np.clip(pos, 0.0, 1.0) * np.array([self.nx - 1, self.ny - 1])
        ix = np.minimum(u[..., 0].astype(np.intp), self.nx - 2)
        iy = np.minimum(u[..., 1].astype(np.intp), self.ny - 2)
        return ix, iy, u[..., 0] - ix, u[..., 1] - iy

    def eval(self, pos: np.ndarray, param_values) -> np.ndarray:
        """Bilinear value at ``pos`` (..., 2) in [0, 1]² (x then y)."""
        corners = self._slices(param_values)
        ix, iy, wx, wy = self._cell(pos)
        v00 = self._lookup(self.data, corners, iy, ix)
        v10 = self._lookup(self.data, corners, iy, ix + 1)
        v01 = self._lookup(self.data, corners, iy + 1, ix)
        v11 = self._lookup(self.data, corners, iy + 1, ix + 1)
        return (1 - wy) * ((1 - wx) * v00 + wx * v10) + wy * ((1 - wx) * v01 + wx * v11)

    def invert(self, sample: np.ndarray, param_values) -> np.ndarray:
        """Inverse of the continuous marginal/conditional warp (Marginal2D::invert_continuous)."""
        corners = self._slices(param_values)
        ix, iy, sx, sy = self._cell(sample)
        d = lambda j, i: self._lookup(self.data, corners, j, i)  # noqa: E731
        v00, v10, v01, v11 = d(iy, ix), d(iy, ix + 1), d(iy + 1, ix), d(iy + 1, ix + 1)
        c0 = (1 - sy) * v00 + sy * v01
        c1 = (1 - sy) * v10 + sy * v11
        sx = sx * (c0 + 0.5 * sx * (c1 - c0))
        cond = lambda j, i: self._lookup(self.cond, corners, j, i)  # noqa: E731
        sx = sx + (1 - sy) * cond(iy, ix) + sy * cond(iy + 1, ix)
        last = np.full_like(ix, self.nx - 1)
        r0, r1 = cond(iy, last), cond(iy + 1, last)
        sx = sx / ((1 - sy) * r0 + sy * r1)
        sy = sy * (r0 + 0.5 * sy * (r1 - r0))
        sy = sy + self._lookup(self.marg, corners, iy)
        return np.stack([sx, sy], axis=-1)


class RGLBRDF:
    """An isotropic RGL tensor BRDF: ``eval(wi, wo)`` as Mitsuba's measured plugin (RGB)."""

    def __init__(self, fields: dict[str, np.ndarray]):
        phi_i, theta_i = fields["phi_i"], fields["theta_i"]
        self.jacobian = bool(fields["jacobian"][0])
        self.ndf = Warp2D(fields["ndf"], [], cdf=False)
        self.sigma = Warp2D(fields["sigma"], [], cdf=False)
        self.vndf = Warp2D(fields["vndf"], [phi_i, theta_i], cdf=True)
        rgb = np.asarray(fields["rgb"], float)
        # channel is a discrete parameter: one warp per channel
        self.rgb = [Warp2D(rgb[:, :, c], [phi_i, theta_i], cdf=False) for c in range(rgb.shape[2])]

    def eval(self, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
        """RGB f·cos θ(wo) for unit vectors wi (towards the viewer) and wo (towards the light).

        Mitsuba's convention: the tensor is parameterised by wi; the value includes the
        cosine of wo. Returns (..., 3); 0 where either direction is below the horizon.
        """
        active = (wi[..., 2] > 0) & (wo[..., 2] > 0)
        m = wi + wo
        m = m / np.linalg.norm(m, axis=-1, keepdims=True)
        theta_i, phi_i = elevation(wi), np.arctan2(wi[..., 1], wi[..., 0])
        theta_m, phi_m = elevation(m), np.arctan2(m[..., 1], m[..., 0])
        u_wi = np.stack([theta2u(theta_i), phi2u(phi_i)], axis=-1)
        um_y = phi2u(phi_m - phi_i)
        u_m = np.stack([theta2u(theta_m), um_y - np.floor(um_y)], axis=-1)
        params = (phi_i, theta_i)
        sample = self.vndf.invert(u_m, params)
        rgb = np.stack([w.eval(sample, params) for w in self.rgb], axis=-1)
        if self.jacobian:
            rgb = rgb * (self.ndf.eval(u_m, ()) / (4.0 * self.sigma.eval(u_wi, ())))[..., None]
        return np.where(active[..., None], rgb, 0.0)
