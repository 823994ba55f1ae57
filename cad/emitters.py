"""Area lights (a light booth's panels and bulbs) as point samples, one set per render pass.

An area light of radiance L (relative units) and area A (m²) is integrated by the
pipeline progressively: each pass asks for a few samples (usually one) with
:meth:`RectLight.samples`, ray casts them as one-sided :class:`cad.PointLight` patches
(``light_scale = I cos θe / r²``, :mod:`cad.lights`), shades and accumulates. A sample
of a set of ``count`` has ``I = L A / count``, so the mean over passes of the summed
contributions converges to the irradiance of the Lambertian emitter,

    E(x) = ∫ L cos θe cos θi / r² dA,

cos θi being applied by shading. Sample points come from a 2-D Halton sequence
scrambled with the fixed seed :data:`SAMPLE_SEED`: sample ``i`` is the same point in
every process, whatever ``count`` and ``start`` split the range into.

References
----------
Owen, A. B. (2017). A randomized Halton algorithm in R. arXiv:1706.02808.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy.stats import qmc

from cad.lights import MM_PER_M, PointLight, _check_common, _vector3

#: Seed of the scrambled Halton sequence behind every area-light sample.
SAMPLE_SEED = 1212


def unit_square_samples(count: int, start: int = 0) -> np.ndarray:
    """Points ``start .. start + count - 1`` of the scrambled 2-D Halton sequence: (count, 2) in [0, 1)."""
    if int(count) != count or count < 0 or int(start) != start or start < 0:
        raise ValueError(f"count and start must be integers >= 0, got {count!r}, {start!r}")
    engine = qmc.Halton(d=2, scramble=True, seed=SAMPLE_SEED)
    if start:
        engine.fast_forward(int(start))
    return engine.random(int(count))


def _check_radiance(radiance, group) -> None:
    if not np.isfinite(radiance) or radiance < 0:
        raise ValueError(f"radiance must be finite and >= 0, got {radiance!r}")
    _check_common(1.0, group)


def _patches(points, normals, intensity, group) -> tuple[PointLight, ...]:
    return tuple(PointLight(position=tuple(p), intensity=intensity, group=group, normal=tuple(n))
                 for p, n in zip(points, normals, strict=True))


@dataclass(frozen=True)
class RectLight:
    """A one-sided Lambertian rectangle (a light panel).

    Parameters
    ----------
    center : (3,) mm
    u, v : (3,) mm
        Edge vectors; the rectangle is ``center + s u + t v``, s, t in [-½, ½]. It emits
        on the side of ``n = u × v / |u × v|``.
    radiance : float
        Radiance L (relative units): a patch of area A m² acts as intensity L·A at
        normal emission.
    group : str
        Spectral group of its samples.
    """

    center: tuple
    u: tuple
    v: tuple
    radiance: float = 1.0
    group: str = "key"

    kind: ClassVar[str] = "rect"

    def __post_init__(self):
        for name in ("center", "u", "v"):
            object.__setattr__(self, name, _vector3(getattr(self, name), name))
        if not np.linalg.norm(np.cross(self.u, self.v)) > 0:
            raise ValueError(f"u and v must span a rectangle, got {self.u}, {self.v}")
        _check_radiance(self.radiance, self.group)

    @property
    def normal(self) -> tuple[float, float, float]:
        """Unit normal of the emitting side, ``u × v / |u × v|``."""
        n = np.cross(self.u, self.v)
        return tuple(float(x) for x in n / np.linalg.norm(n))

    @property
    def area_m2(self) -> float:
        return float(np.linalg.norm(np.cross(self.u, self.v))) / MM_PER_M**2

    def samples(self, count: int, start: int = 0) -> tuple[PointLight, ...]:
        """``count`` one-sided point samples (indices ``start`` ..), each of intensity
        ``radiance · area_m2 / count``, at ``center + (s − ½) u + (t − ½) v``."""
        st = unit_square_samples(count, start) - 0.5
        points = np.asarray(self.center) + st[:, :1] * self.u + st[:, 1:] * self.v
        normals = np.broadcast_to(self.normal, points.shape)
        return _patches(points, normals, self.radiance * self.area_m2 / max(count, 1), self.group)

    def intersect(self, origins, directions) -> tuple[np.ndarray, np.ndarray]:
        """(t mm, cos θe) of rays (n, 3) meeting the emitting side; t = inf where they miss it."""
        o, d = np.asarray(origins, float), np.asarray(directions, float)
        c, n = np.asarray(self.center), np.asarray(self.normal)
        u, v = np.asarray(self.u), np.asarray(self.v)
        dn = d @ n
        cos_e = -dn  # > 0: the ray meets the emitting side
        front = cos_e > 0
        t = np.divide((c @ n) - o @ n, dn, out=np.full(dn.shape, -1.0), where=front)
        # the meeting point's coordinates along u and v, from projections (no (n, 3) temporaries)
        s = (o @ u + t * (d @ u) - c @ u) / (u @ u)
        r = (o @ v + t * (d @ v) - c @ v) / (v @ v)
        inside = front & (t > 0) & (np.abs(s) <= 0.5) & (np.abs(r) <= 0.5)
        return np.where(inside, t, np.inf), np.where(inside, cos_e, 0.0)

    def pdf(self, distance_mm, cos_e) -> np.ndarray:
        """Solid-angle density (sr⁻¹) of :meth:`samples` (uniform in area) at a point seen at
        ``distance_mm`` under emission cosine ``cos_e``: r² / (A cos θe); 0 where cos θe ≤ 0."""
        area_mm2 = self.area_m2 * MM_PER_M**2
        return _solid_angle_pdf(distance_mm, cos_e, area_mm2)


@dataclass(frozen=True)
class SphereLight:
    """A Lambertian sphere (a frosted bulb), emitting outwards.

    Samples are uniform on the surface (the Halton points mapped by z = 1 − 2s,
    φ = 2πt), each of intensity ``radiance · 4πR² / count`` (R in m) with the outward
    normal. Samples on the far side of the sphere from a point contribute 0 there
    (correct, but a variance cost: about half of them are wasted on every point).

    Parameters
    ----------
    center : (3,) mm
    radius : float, mm, > 0
    radiance : float, relative units (as :class:`RectLight`)
    group : str
    """

    center: tuple
    radius: float
    radiance: float = 1.0
    group: str = "key"

    kind: ClassVar[str] = "sphere"

    def __post_init__(self):
        object.__setattr__(self, "center", _vector3(self.center, "center"))
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"radius must be finite and > 0 mm, got {self.radius!r}")
        _check_radiance(self.radiance, self.group)

    @property
    def area_m2(self) -> float:
        return 4.0 * np.pi * (self.radius / MM_PER_M) ** 2

    def samples(self, count: int, start: int = 0) -> tuple[PointLight, ...]:
        """``count`` outward-facing point samples (indices ``start`` ..), uniform on the sphere."""
        s, t = unit_square_samples(count, start).T
        z, phi = 1.0 - 2.0 * s, 2.0 * np.pi * t
        rho = np.sqrt(np.maximum(0.0, 1.0 - z * z))
        normals = np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)
        points = np.asarray(self.center) + self.radius * normals
        return _patches(points, normals, self.radiance * self.area_m2 / max(count, 1), self.group)

    def intersect(self, origins, directions) -> tuple[np.ndarray, np.ndarray]:
        """(t mm, cos θe) of rays (n, 3) at their first meeting with the outside of the sphere;
        t = inf where they miss it or start inside it."""
        o = np.asarray(origins, float) - np.asarray(self.center)
        d = np.asarray(directions, float)
        b = np.einsum("ij,ij->i", o, d)
        c = np.einsum("ij,ij->i", o, o) - self.radius**2
        disc = b * b - c
        t = -b - np.sqrt(np.maximum(disc, 0.0))
        ok = (disc > 0) & (c > 0) & (t > 0)
        hit = o + np.where(ok, t, 0.0)[:, None] * d
        cos_e = -np.einsum("ij,ij->i", hit, d) / self.radius
        ok &= cos_e > 0
        return np.where(ok, t, np.inf), np.where(ok, cos_e, 0.0)

    def pdf(self, distance_mm, cos_e) -> np.ndarray:
        """Solid-angle density (sr⁻¹) of :meth:`samples` (uniform in area, both sides) at a
        front point: r² / (A cos θe); far-side samples reach no point (their patch faces away)."""
        return _solid_angle_pdf(distance_mm, cos_e, self.area_m2 * MM_PER_M**2)


def _solid_angle_pdf(distance_mm, cos_e, area_mm2: float) -> np.ndarray:
    r, c = np.asarray(distance_mm, float), np.asarray(cos_e, float)
    ok = (c > 0) & np.isfinite(r)
    return np.where(ok, np.where(ok, r, 0.0) ** 2 / (area_mm2 * np.where(ok, c, 1.0)), 0.0)


#: The area-light types (each has ``kind``, ``area_m2`` and ``samples(count, start)``).
AREA_LIGHTS = (RectLight, SphereLight)
