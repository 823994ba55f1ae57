"""Angles of a BRDF query in the local frame: directions, azimuth folding, and the
Rusinkiewicz half/difference parameterisation.

Conventions (DESIGN.md): local frame with the normal along z and the tangent along x;
angles in radians; θ from the normal in [0, π/2] (above the surface); φ from the
tangent, counter-clockwise, in [0, 2π). Every function broadcasts over leading shapes.

Reference: S. Rusinkiewicz, "A New Change of Variables for Efficient BRDF
Representation", Eurographics Workshop on Rendering 1998, doi:10.1007/978-3-7091-6453-2_2.
"""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi


def wrap_phi(phi) -> np.ndarray:
    """Azimuth wrapped into [0, 2π) (radians, any shape)."""
    out = np.mod(np.asarray(phi, dtype=float), TWO_PI)
    # mod can return exactly 2π for tiny negative inputs: fold that back onto 0
    return np.where(out >= TWO_PI, 0.0, out)


def fold_dphi(phi_i, phi_o) -> np.ndarray:
    """|φo − φi| folded into [0, π]: the azimuth difference of an isotropic BRDF."""
    d = np.abs(np.asarray(phi_o, dtype=float) - np.asarray(phi_i, dtype=float))
    if d.size and not d.max() <= TWO_PI:  # rare: azimuths outside [0, 2π) (or NaN)
        d = np.mod(d, TWO_PI)
    # distance to the nearest multiple of 2π for d in [0, 2π]
    return np.pi - np.abs(np.pi - d)


def angles_to_direction(theta, phi) -> np.ndarray:
    """Unit vector (..., 3) of the direction with polar angle ``theta`` and azimuth ``phi``."""
    theta, phi = np.broadcast_arrays(np.asarray(theta, float), np.asarray(phi, float))
    s = np.sin(theta)
    return np.stack([s * np.cos(phi), s * np.sin(phi), np.cos(theta)], axis=-1)


def direction_to_angles(v) -> tuple[np.ndarray, np.ndarray]:
    """(θ, φ) of direction vectors (..., 3); they need not be normalised.

    θ is computed with atan2 of the transverse and normal parts, which stays accurate
    near the normal (acos of z does not); φ is 0 on the normal itself.
    """
    v = np.asarray(v, dtype=float)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    theta = np.arctan2(np.hypot(x, y), z)
    return theta, wrap_phi(np.arctan2(y, x))


def _rotate_z(v: np.ndarray, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    x, y = v[..., 0], v[..., 1]
    return np.stack([c * x - s * y, s * x + c * y, v[..., 2]], axis=-1)


def _rotate_y(v: np.ndarray, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    x, z = v[..., 0], v[..., 2]
    return np.stack([c * x + s * z, v[..., 1], -s * x + c * z], axis=-1)


def angles_to_half_diff(theta_i, phi_i, theta_o, phi_o) -> tuple[np.ndarray, ...]:
    """Rusinkiewicz coordinates (θh, φh, θd, φd) of a pair of directions.

    h = normalise(ωi + ωo); d is ωi expressed in the frame where h is the pole
    (rotate by −φh about the normal, then by −θh about the binormal).
    θh ∈ [0, π/2], θd ∈ [0, π/2], φh and φd ∈ [0, 2π).
    """
    wi = angles_to_direction(theta_i, phi_i)
    h = wi + angles_to_direction(theta_o, phi_o)
    rho = np.hypot(h[..., 0], h[..., 1])
    norm = np.hypot(rho, h[..., 2])
    theta_h, phi_h = np.arctan2(rho, h[..., 2]), np.arctan2(h[..., 1], h[..., 0])
    # the rotations' sines and cosines come from h itself: no further trigonometry
    safe = np.where(rho > 0, rho, 1.0)
    cp, sp = np.where(rho > 0, h[..., 0] / safe, 1.0), np.where(rho > 0, h[..., 1] / safe, 0.0)
    ct, st = h[..., 2] / norm, rho / norm
    x = cp * wi[..., 0] + sp * wi[..., 1]
    y = cp * wi[..., 1] - sp * wi[..., 0]
    dx, dz = ct * x - st * wi[..., 2], st * x + ct * wi[..., 2]
    theta_d = np.arctan2(np.hypot(dx, y), dz)
    return theta_h, wrap_phi(phi_h), theta_d, wrap_phi(np.arctan2(y, dx))


def half_diff_to_angles(theta_h, phi_h, theta_d, phi_d) -> tuple[np.ndarray, ...]:
    """Inverse of :func:`angles_to_half_diff`: (θi, φi, θo, φo).

    Directions that fall below the horizon (θ > π/2) are returned as they are; the caller
    decides what they mean (a BRDF is zero there).
    """
    d = angles_to_direction(theta_d, phi_d)
    wi = _rotate_z(_rotate_y(d, np.asarray(theta_h, float)), np.asarray(phi_h, float))
    h = angles_to_direction(theta_h, phi_h)
    wo = 2.0 * np.sum(wi * h, axis=-1, keepdims=True) * h - wi
    theta_i, phi_i = direction_to_angles(wi)
    theta_o, phi_o = direction_to_angles(wo)
    return theta_i, phi_i, theta_o, phi_o
