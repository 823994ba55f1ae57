"""The G-buffer: what ray casting tells shading about every pixel."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class GBuffer:
    """Per-pixel geometry of one camera view, and per-light local angles.

    Image arrays are (H, W, ...); per-light arrays are (L, H, W). Values of missed
    pixels are 0 (angles, vectors) or -1 (ids) and must be masked with ``hit``.
    Angles are radians in the local shading frame (normal = z, tangent = x,
    bitangent = y); φ is measured from the tangent, in [0, 2π).

    Attributes
    ----------
    hit : (H, W) bool
    depth : (H, W) float32, distance from the eye along the ray (mm); inf on misses.
    part_id, face_id : (H, W) int32, -1 on misses.
    position : (H, W, 3) float32, world mm.
    geometric_normal, shading_normal, tangent, bitangent : (H, W, 3) float32, unit.
        The shading frame is flipped towards the viewer where a surface is seen from its back.
    uv : (H, W, 2) float32, surface parameters.
    theta_o, phi_o : (H, W) float32, view direction (towards the eye) in the local frame.
    theta_i, phi_i : (L, H, W) float32, direction towards each light in the local frame.
    visibility : (L, H, W) float32, 1 lit, 0 shadowed (or below the horizon).
    light_scale : (L, H, W) float32, the light's scalar intensity at the pixel
        (``intensity``, times 1/r² for point lights with r in metres, times the emission
        cosine max(0, cos θe) for point lights with a ``normal``; 0 behind such a patch,
        where ``visibility`` is 0 too and no shadow ray is cast).
    light_groups : tuple of str, length L: the spectral group (SPD name) of each light.
    part_names : tuple of str, indexed by ``part_id``.
    stats : dict, ray counts and per-stage timings (ms).
    """

    hit: np.ndarray
    depth: np.ndarray
    part_id: np.ndarray
    face_id: np.ndarray
    position: np.ndarray
    geometric_normal: np.ndarray
    shading_normal: np.ndarray
    tangent: np.ndarray
    bitangent: np.ndarray
    uv: np.ndarray
    theta_o: np.ndarray
    phi_o: np.ndarray
    theta_i: np.ndarray
    phi_i: np.ndarray
    visibility: np.ndarray
    light_scale: np.ndarray
    light_groups: tuple[str, ...] = ()
    part_names: tuple[str, ...] = ()
    stats: dict = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) in pixels."""
        return self.hit.shape

    def save_npz(self, path) -> None:
        """Write every array (and names) to an ``.npz`` file."""
        arrays = {k: v for k, v in self.__dict__.items() if isinstance(v, np.ndarray)}
        np.savez_compressed(
            path,
            light_groups=np.array(self.light_groups, dtype=str),
            part_names=np.array(self.part_names, dtype=str),
            **arrays,
        )
