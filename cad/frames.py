"""Local shading frames and angles, vectorised over hit pixels (float32).

Every function takes flat (n, 3) arrays of hit pixels only, so no work is spent
on missed pixels and no NaN can come from them.
"""

from __future__ import annotations

import numpy as np

#: 2π rounded to float32 (slightly above the true value): φ at or above it wraps to 0.
TWO_PI_F32 = np.float32(2.0 * np.pi)
#: A tangent shorter than this after removing its normal component is degenerate.
DEGENERATE = np.float32(1e-6)


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (n, 3) arrays (either may be (1, 3)) -> (n,)."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays -> (n, 3), without np.cross's overhead."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), dtype=np.result_type(a, b))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def normalize(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Unit rows of ``v``; rows shorter than :data:`DEGENERATE` or non-finite take ``fallback``."""
    length = np.sqrt(dot(v, v))
    good = length > DEGENERATE  # False for NaN too
    out = v / np.where(good, length, np.float32(1))[:, None]
    if not good.all():
        out[~good] = np.broadcast_to(fallback, v.shape)[~good]
    return out


def any_perpendicular(n: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to each unit row of ``n`` (n, 3): the fallback tangent."""
    # Cross with the world axis least aligned with n, so the result never vanishes.
    use_x = np.abs(n[:, 0]) < np.float32(0.9)
    axis = np.zeros_like(n)
    axis[use_x, 0] = 1
    axis[~use_x, 1] = 1
    t = cross(axis, n)
    return t / np.sqrt(dot(t, t))[:, None]


def orient_frame(n_geo, n_shade, t_raw, view):
    """The right-handed shading frame of each hit, facing the viewer.

    Parameters
    ----------
    n_geo : (n, 3) float32, unit geometric normals (triangle winding side).
    n_shade : (n, 3) float32, interpolated vertex normals (not necessarily unit).
    t_raw : (n, 3) float32, interpolated tangents (not necessarily unit or orthogonal).
    view : (n, 3) or (1, 3) float32, unit directions towards the eye.

    Returns
    -------
    n_geo, normal, tangent, bitangent : (n, 3) float32, unit; ``bitangent = normal × tangent``.
        Where the triangle is seen from its back (``n_geo · view < 0``) the geometric
        normal is flipped; the shading normal is then put on the geometric normal's side,
        which also repairs vertex normals that disagree with the winding.
    """
    back = dot(n_geo, view) < 0
    n_geo = np.where(back[:, None], -n_geo, n_geo)
    n = normalize(n_shade, n_geo)
    n = np.where((dot(n, n_geo) < 0)[:, None], -n, n)
    t = t_raw - dot(t_raw, n)[:, None] * n  # Gram-Schmidt against the shading normal
    length = np.sqrt(dot(t, t))
    good = length > DEGENERATE
    t = t / np.where(good, length, np.float32(1))[:, None]
    if not good.all():
        t[~good] = any_perpendicular(n[~good])
    return n_geo, n, t, cross(n, t)


def local_angles(w, normal, tangent, bitangent):
    """Spherical angles of unit directions ``w`` in the local frame (normal = z, tangent = x).

    Parameters
    ----------
    w : (n, 3) or (1, 3) float32, unit.
    normal, tangent, bitangent : (n, 3) float32, orthonormal frame.

    Returns
    -------
    theta : (n,) float32 in [0, π]; phi : (n,) float32 in [0, 2π), measured from the tangent.
    cos_theta : (n,) float32, ``w · normal`` (before clipping).
    """
    z = dot(w, normal)
    theta = np.arccos(np.clip(z, np.float32(-1), np.float32(1)))
    phi = np.arctan2(dot(w, bitangent), dot(w, tangent))
    phi += np.where(phi < 0, TWO_PI_F32, np.float32(0))
    phi[phi >= TWO_PI_F32] = 0  # a tiny negative φ rounds up to 2π in float32
    return theta, phi, z
