"""Light sources for ray casting: where they are and how strong they arrive.

Scene units are millimetres; point-light falloff is 1/r² with r in metres, so a
``PointLight(intensity=1)`` delivers 1 at 1 m (1000 mm) and 4 at 0.5 m. A point light
with a ``normal`` is a one-sided Lambertian patch (the samples of :mod:`cad.emitters`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Millimetres per metre: the unit of the point-light falloff distance.
MM_PER_M = 1000.0
#: Distances (mm) below this are clamped so 1/r² stays finite at the light itself.
MIN_DISTANCE_MM = 1e-6


def _vector3(value, what: str) -> tuple[float, float, float]:
    v = np.asarray(value, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{what} must be 3 finite numbers, got {value!r}")
    return float(v[0]), float(v[1]), float(v[2])


def _check_common(intensity, group) -> None:
    if not np.isfinite(intensity) or intensity < 0:
        raise ValueError(f"intensity must be finite and >= 0, got {intensity!r}")
    if not isinstance(group, str) or not group:
        raise ValueError(f"group must be a non-empty string, got {group!r}")


@dataclass(frozen=True)
class DirectionalLight:
    """A light at infinity (sun, distant lamp).

    Parameters
    ----------
    direction : (3,)
        The direction the light travels, e.g. ``(0, 0, -1)`` shines straight down.
        Stored normalised.
    intensity : float
        Scalar intensity (``light_scale`` of every lit pixel).
    group : str
        Spectral group: lights sharing an SPD share a group.
    """

    direction: tuple = (0.0, 0.0, -1.0)
    intensity: float = 1.0
    group: str = "key"

    def __post_init__(self):
        d = np.asarray(_vector3(self.direction, "direction"))
        n = np.linalg.norm(d)
        if n == 0:
            raise ValueError("direction must be a non-zero vector")
        object.__setattr__(self, "direction", tuple(float(x) for x in d / n))
        _check_common(self.intensity, self.group)

    def towards(self, points, origin=(0.0, 0.0, 0.0), scale=1.0):
        """As :meth:`PointLight.towards`, but ``dirs`` is (1, 3) (the same for every
        point; it broadcasts), distances are inf and intensities constant."""
        n = len(points)
        dirs = -np.asarray(self.direction, dtype=float)[None, :]
        return dirs, np.full(n, np.inf), np.full(n, float(self.intensity))


@dataclass(frozen=True)
class PointLight:
    """A point source: isotropic, or a one-sided Lambertian emitter patch.

    Parameters
    ----------
    position : (3,) mm
    intensity : float
        Intensity at 1 m; falls off as 1/r² with r in metres.
    group : str
        Spectral group: lights sharing an SPD share a group.
    normal : (3,) or None
        None: isotropic. Otherwise the patch emits on this side only with a cosine lobe,
        ``light_scale(x) = intensity · max(0, n·(x − p)/|x − p|) / r²`` (the samples of
        :class:`cad.RectLight` and :class:`cad.SphereLight`). Stored normalised.
    min_distance_mm : float, >= 0
        The falloff uses ``max(r, min_distance_mm)``: a bounded contribution near the light
        (the clamp of the bounce lights of :mod:`cad.bounce`); 0 (default) is the plain 1/r².
        Shadow rays still end at the light itself.
    """

    position: tuple = (0.0, 0.0, 1000.0)
    intensity: float = 1.0
    group: str = "key"
    normal: tuple | None = None
    min_distance_mm: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "position", _vector3(self.position, "position"))
        _check_common(self.intensity, self.group)
        if not (np.isfinite(self.min_distance_mm) and self.min_distance_mm >= 0):
            raise ValueError(f"min_distance_mm must be finite and >= 0, got {self.min_distance_mm!r}")
        object.__setattr__(self, "min_distance_mm", float(self.min_distance_mm))
        if self.normal is not None:
            n = np.asarray(_vector3(self.normal, "normal"))
            length = np.linalg.norm(n)
            if length == 0:
                raise ValueError("normal must be a non-zero vector (or None: isotropic)")
            object.__setattr__(self, "normal", tuple(float(x) for x in n / length))

    def towards(self, points, origin=(0.0, 0.0, 0.0), scale=1.0):
        """Unit directions from ``points`` to the light, distances (mm) and intensities.

        Parameters
        ----------
        points : (N, 3)
            Positions in the frame ``x' = (x - origin) / scale`` (plain mm by default).
        origin : (3,) mm
        scale : float, mm per frame unit.

        Returns
        -------
        dirs : (N, 3) float32 (float64 if ``points`` are), unit.
        distance : (N,) mm.
        scale : (N,) ``intensity / max(r, min_distance_mm)²`` with r in metres, times the
            emission cosine ``max(0, n·(x − p)/|x − p|)`` for a light with a ``normal``.
        """
        points = np.asarray(points)
        dtype = np.result_type(points.dtype, np.float32)
        light = (np.asarray(self.position) - np.asarray(origin, dtype=float)) / scale
        delta = light.astype(dtype) - points
        r_frame = np.sqrt(np.einsum("ij,ij->i", delta, delta))
        r = np.maximum(r_frame * dtype.type(scale), MIN_DISTANCE_MM)
        dirs = delta / np.maximum(r_frame, np.finfo(dtype).tiny)[:, None]
        falloff = np.maximum(r.astype(float), self.min_distance_mm) / MM_PER_M
        light_scale = self.intensity / falloff ** 2
        if self.normal is not None:  # dirs point to the light: cos θe = -n·dirs
            light_scale = light_scale * np.maximum(-(dirs.astype(float) @ self.normal), 0.0)
        return dirs, r, light_scale


Light = DirectionalLight | PointLight
