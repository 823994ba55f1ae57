"""Rig geometry: stage angles <-> local (sample-frame) illumination and viewing angles.

The rig (lab frame, right-handed, origin at the sample centre, z up)::

    camera      fixed, on the +x axis: view direction (sample -> camera) C = (1, 0, 0)
    light arm   rotates about the lab z axis in the horizontal plane:
                light direction L(a) = (cos a, sin a, 0), a = "arm" angle
    sample      on a three-stage table: yaw about lab z, then tilt about the (yawed) y axis,
                then spin about the sample's own normal. At all zeros the sample faces the
                camera: sample z (normal) = lab x, sample x = lab y, sample y = lab z.

The sample-to-lab rotation is ``R = Rz(yaw) @ Ry(tilt) @ Rx(spin) @ B`` with ``B`` the
zero-pose axis map above. Stage vectors are ordered as :data:`AXES` = (arm, yaw, tilt, spin),
in degrees. Local angles follow the usual convention: theta from the sample normal, phi
from the sample x axis, counter-clockwise about the normal, radians.

Reachability: the phase angle between light and camera equals ``|arm|``, so the light arm
can only be placed where ``|arm| >= min_separation_deg`` (below that the arm and its lens
block the camera's view: retro-reflection is not measurable), and every stage must be
inside its travel (cable) limits. The arm never crosses the camera (its limits keep one
sign), which is why the default arm range is ``[min_separation, 170]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from rig.errors import RigError

#: stage axis names, in the order of stage vectors
AXES = ("arm", "yaw", "tilt", "spin")

#: zero-pose map from sample axes (columns) to lab axes
_B = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
_CAMERA = np.array([1.0, 0.0, 0.0])

_DEFAULT_LIMITS = {"arm": (10.0, 170.0), "yaw": (-95.0, 95.0), "tilt": (-95.0, 95.0),
                   "spin": (-180.0, 180.0)}


class UnreachableError(RigError):
    """A requested geometry is outside the rig's reach (arm blocking the camera, travel limits)."""


@dataclass(frozen=True)
class RigGeometry:
    """Travel limits of the four stages and the minimum light-camera separation.

    Attributes
    ----------
    limits_deg : dict axis -> (low, high), degrees
    min_separation_deg : float
        Smallest angle between light and camera directions that does not block the view.
    """

    limits_deg: Mapping[str, tuple[float, float]] = field(
        default_factory=lambda: dict(_DEFAULT_LIMITS))
    min_separation_deg: float = 10.0

    def within_limits(self, stage_deg: np.ndarray) -> np.ndarray:
        """Boolean mask (...) of stage vectors (..., 4) inside every limit (1e-9° slack)."""
        stage_deg = np.asarray(stage_deg, dtype=float)
        ok = np.abs(stage_deg[..., 0]) >= self.min_separation_deg - 1e-9
        for k, axis in enumerate(AXES):
            lo, hi = self.limits_deg[axis]
            ok &= (stage_deg[..., k] >= lo - 1e-9) & (stage_deg[..., k] <= hi + 1e-9)
        return ok


DEFAULT_GEOMETRY = RigGeometry()


def angles_to_vectors(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 3) from polar angle ``theta`` and azimuth ``phi`` (radians, (...))."""
    theta, phi = np.broadcast_arrays(np.asarray(theta, float), np.asarray(phi, float))
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta)], axis=-1)


def vectors_to_angles(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(theta, phi) in radians of vectors (..., 3); phi in [0, 2π)."""
    v = np.asarray(v, dtype=float)
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    theta = np.arctan2(np.hypot(v[..., 0], v[..., 1]), v[..., 2])   # exact near the poles
    phi = np.mod(np.arctan2(v[..., 1], v[..., 0]), 2 * np.pi)
    return theta, phi


def _rot(axis: int, ang: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about lab axis ``axis`` (0=x, 1=y, 2=z) by ``ang`` rad."""
    c, s = np.cos(ang), np.sin(ang)
    m = np.zeros(np.shape(ang) + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[..., axis, axis] = 1.0
    m[..., i, i] = c
    m[..., j, j] = c
    m[..., i, j] = -s
    m[..., j, i] = s
    return m


def sample_rotation(stage_deg: np.ndarray) -> np.ndarray:
    """Sample-to-lab rotations (..., 3, 3) for stage vectors (..., 4) in degrees."""
    a = np.radians(np.asarray(stage_deg, dtype=float))
    return _rot(2, a[..., 1]) @ _rot(1, a[..., 2]) @ _rot(0, a[..., 3]) @ _B


def _as_stage_array(stage_deg) -> np.ndarray:
    if isinstance(stage_deg, Mapping):
        missing = [a for a in AXES if a not in stage_deg]
        if missing:
            raise RigError(f"stage positions need axes {AXES}, missing {missing}")
        return np.array([float(stage_deg[a]) for a in AXES])
    arr = np.asarray(stage_deg, dtype=float)
    if arr.shape[-1:] != (4,):
        raise RigError(f"stage vectors must have shape (..., 4) ordered {AXES}, got {arr.shape}")
    return arr


def stage_to_sample_angles(stage_deg) -> tuple[np.ndarray, ...]:
    """Forward kinematics: local angles seen by the sample for given stage positions.

    Parameters
    ----------
    stage_deg : array (..., 4) ordered as :data:`AXES`, or a mapping axis -> degrees

    Returns
    -------
    theta_i, phi_i, theta_o, phi_o : arrays (...), radians
        Light (incident) and camera (outgoing) directions in the sample frame.
    """
    s = _as_stage_array(stage_deg)
    rt = np.swapaxes(sample_rotation(s), -1, -2)            # lab -> sample
    arm = np.radians(s[..., 0])
    light = np.stack([np.cos(arm), np.sin(arm), np.zeros_like(arm)], axis=-1)
    wi = np.einsum("...ij,...j->...i", rt, light)
    wo = np.einsum("...ij,...j->...i", rt, np.broadcast_to(_CAMERA, light.shape))
    return (*vectors_to_angles(wi), *vectors_to_angles(wo))


def _zyx_angles(m: np.ndarray) -> np.ndarray:
    """(yaw, tilt, spin) radians (..., 3) with m = Rz(yaw) Ry(tilt) Rx(spin), |tilt| <= 90°."""
    tilt = np.arcsin(np.clip(-m[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    spin = np.arctan2(m[..., 2, 1], m[..., 2, 2])
    return np.stack([yaw, tilt, spin], axis=-1)


def _frame(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Orthonormal frames (..., 3, 3), columns (a, b⊥a, a×b⊥) for unit a and b not parallel to a."""
    b_perp = b - np.sum(a * b, axis=-1, keepdims=True) * a
    norm = np.linalg.norm(b_perp, axis=-1, keepdims=True)
    b_perp = b_perp / np.where(norm > 0, norm, 1.0)
    return np.stack([a, b_perp, np.cross(a, b_perp)], axis=-1)


def sample_to_stage_angles(theta_i, phi_i, theta_o, phi_o,
                           geometry: RigGeometry = DEFAULT_GEOMETRY):
    """Inverse kinematics: stage positions that realise the requested local angles.

    Parameters
    ----------
    theta_i, phi_i, theta_o, phi_o : array_like (...), radians, broadcast together
    geometry : RigGeometry

    Returns
    -------
    stage_deg : (..., 4) degrees ordered as :data:`AXES` (NaN where unreachable)
    reachable : (...) bool
        False where the light-camera angle is below ``min_separation_deg``, either
        direction is at or below the horizon, or a stage would leave its travel.
    """
    wi = angles_to_vectors(theta_i, phi_i)
    wo = angles_to_vectors(theta_o, phi_o)
    wi, wo = np.broadcast_arrays(wi, wo)
    phase = phase_angle(wi, wo)
    rotation = _frame(np.broadcast_to(_CAMERA, wo.shape), _arm_direction(phase)) \
        @ np.swapaxes(_frame(wo, wi), -1, -2)               # sample -> lab
    m = rotation @ _B.T
    stage = np.concatenate([np.degrees(phase)[..., None], np.degrees(_zyx_angles(m))], axis=-1)
    upper = (wi[..., 2] > 1e-9) & (wo[..., 2] > 1e-9)
    ok = upper & (np.degrees(phase) < 180.0 - 1e-9) & geometry.within_limits(stage)
    stage = np.where(ok[..., None], stage, np.nan)
    return stage, ok


def phase_angle(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """Angle (radians, (...)) between unit vectors (..., 3); atan2 keeps small angles exact."""
    return np.arctan2(np.linalg.norm(np.cross(wi, wo), axis=-1), np.sum(wi * wo, axis=-1))


def _arm_direction(phase: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(phase), np.sin(phase), np.zeros_like(phase)], axis=-1)


def check_reachable(theta_i, phi_i, theta_o, phi_o,
                    geometry: RigGeometry = DEFAULT_GEOMETRY) -> np.ndarray:
    """Stage vector (4,) for one geometry, or :class:`UnreachableError` saying why not."""
    stage, ok = sample_to_stage_angles(theta_i, phi_i, theta_o, phi_o, geometry)
    if bool(ok):
        return stage
    wi, wo = angles_to_vectors(theta_i, phi_i), angles_to_vectors(theta_o, phi_o)
    phase = float(np.degrees(phase_angle(wi, wo)))
    raise UnreachableError(
        f"geometry (θi, φi, θo, φo) = {np.degrees([theta_i, phi_i, theta_o, phi_o]).round(2)}° "
        f"unreachable: light-camera angle {phase:.2f}° (minimum "
        f"{geometry.min_separation_deg}°), limits {dict(geometry.limits_deg)}")
