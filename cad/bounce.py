"""One bounce of light off Lambertian reflectors (a booth's floor and walls) as virtual point lights.

A neutral Lambertian reflector of albedo ρ under the irradiance E_k(y) of light group k
reflects the radiance ρ E_k(y) / π with the spectrum ρ s_k: proportional to s_k, so its
light belongs to group k's band image and relights with it exactly. Each render pass takes
``count`` points y_j, uniform by area on the reflecting triangles (:func:`reflector_samples`),
measures E_k(y_j) from that pass's light samples with shadow rays (:func:`irradiance_at`),
and turns each into a one-sided cosine emitter per group (:func:`bounce_lights`): a
:class:`cad.PointLight` at y_j with normal n_j and intensity ρ/π · E_k(y_j) · A / count (A
the reflectors' area, m²). The mean over passes converges to the one-bounce irradiance

    E_b(x) = ∫_A ρ E_k(y) / π · cos θy cos θx V(x, y) / r² dA(y)

(Keller's instant radiosity with one light path per pass). Bounce lights do not bounce again.

Singularity: the kernel cos θy cos θx / r² has an infinite second moment where a receiver
touches a reflector (a part standing on the floor, the floor–wall corners), which shows as
bright blotches around each point. ``min_distance_mm`` bounds it: the falloff uses
max(r, r_min) (:class:`cad.PointLight`). The bias is confined to receivers closer than r_min;
a receiver at height h < r_min facing a uniform infinite plane keeps the fraction
(h / r_min)² (1 + 2 ln(r_min / h)) of its bounce (:func:`clamped_plane_fraction`).

Sample points are dimensions 3 and 4 (bases 5, 7) of a scrambled 4-D Halton sequence with
the seed :data:`BOUNCE_SEED`, so they are not correlated with the area-light samples of the
same pass (bases 2, 3 of :data:`cad.emitters.SAMPLE_SEED`) nor with the pixel jitter.

References
----------
Keller, A. (1997). Instant radiosity. SIGGRAPH '97, 49–56. doi:10.1145/258734.258769
Dachsbacher, C. et al. (2014). Scalable realistic rendering with many-light methods.
Computer Graphics Forum 33(1), 88–104. doi:10.1111/cgf.12256 (the clamping bias)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from cad.cast import SHADOW_OFFSET, SHADOW_TFAR_MARGIN
from cad.lights import MM_PER_M, DirectionalLight, PointLight

#: Seed of the scrambled Halton sequence of the bounce points.
BOUNCE_SEED = 3137
#: Bounce lights sit this fraction of the tracer's extent off their surface (along its
#: normal), clear of float error in the shadow rays that end at them. A receiver on the
#: same plane is then behind the light's emitting side (cos θe = −ε/r): a reflector never
#: lights itself, and casts no shadow rays towards its own bounce lights.
LIFT = 1e-4


@dataclass(frozen=True, eq=False)
class Reflectors:
    """Flat Lambertian triangles that reflect light once, one-sided (facing their normal).

    Attributes
    ----------
    corners : (T, 3, 3) float64 mm
    normals : (T, 3) float64, unit (the winding normal: the lit side)
    albedo : (T,) float64 in [0, 1]
    cdf : (T,) float64, cumulative area fraction (the last is 1)
    area_m2 : float, total area
    """

    corners: np.ndarray
    normals: np.ndarray
    albedo: np.ndarray
    cdf: np.ndarray
    area_m2: float


def reflectors(mesh, albedo_by_part: dict) -> Reflectors:
    """The triangles of the named parts of ``mesh`` with their albedo.

    Parameters
    ----------
    mesh : cad.Mesh
    albedo_by_part : {part name: albedo in [0, 1]}; every name must be a part of ``mesh``.
    """
    names = tuple(mesh.part_names)
    missing = sorted(set(albedo_by_part) - set(names))
    if missing:
        raise ValueError(f"no reflecting part {missing} in the mesh's parts {names}")
    ids = {names.index(n): float(a) for n, a in albedo_by_part.items()}
    if not all(0.0 <= a <= 1.0 for a in ids.values()):
        raise ValueError(f"albedo must lie in [0, 1], got {albedo_by_part}")
    part_ids = np.asarray(mesh.part_ids)
    tri = np.flatnonzero(np.isin(part_ids, list(ids)))
    corners = np.asarray(mesh.vertices, float)[np.asarray(mesh.triangles)[tri]]
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    area = np.linalg.norm(cross, axis=1) / 2.0
    keep = area > 0
    if not keep.any():
        raise ValueError(f"the reflecting parts {sorted(albedo_by_part)} have no area")
    corners, cross, area = corners[keep], cross[keep], area[keep]
    albedo = np.array([ids[i] for i in part_ids[tri][keep]])
    return Reflectors(corners=corners, normals=cross / (2.0 * area[:, None]), albedo=albedo,
                      cdf=np.cumsum(area) / area.sum(), area_m2=float(area.sum()) / MM_PER_M**2)


def bounce_square_samples(count: int, start: int = 0, seed: int = BOUNCE_SEED) -> np.ndarray:
    """Points ``start ..`` of dimensions 3–4 (bases 5, 7) of a scrambled Halton sequence: (count, 2)."""
    if int(count) != count or count < 0 or int(start) != start or start < 0:
        raise ValueError(f"count and start must be integers >= 0, got {count!r}, {start!r}")
    engine = qmc.Halton(d=4, scramble=True, seed=seed)
    if start:
        engine.fast_forward(int(start))
    return engine.random(int(count))[:, 2:]


def reflector_samples(refl: Reflectors, count: int, start: int = 0, seed: int = BOUNCE_SEED):
    """``count`` points uniform by area on the reflectors (sample indices ``start`` ..).

    The first coordinate picks the triangle by its area (and is rescaled within it), both
    then place the point uniformly in it (square-root map).

    Returns
    -------
    points (count, 3) mm, normals (count, 3), albedo (count,)
    """
    u, v = bounce_square_samples(count, start, seed).T
    k = np.minimum(np.searchsorted(refl.cdf, u, side="right"), len(refl.cdf) - 1)
    lo = np.where(k > 0, refl.cdf[k - 1], 0.0)
    s = np.sqrt(np.clip((u - lo) / (refl.cdf[k] - lo), 0.0, 1.0))[:, None]
    a, b, c = (refl.corners[k, j] for j in range(3))
    points = (1.0 - s) * a + s * ((1.0 - v[:, None]) * b + v[:, None] * c)
    return points, refl.normals[k], refl.albedo[k]


def irradiance_at(tracer, points, normals, lights, *, shadows: bool = True) -> np.ndarray:
    """Irradiance of each light at points on one-sided surfaces, shadowed by the tracer's mesh.

    Parameters
    ----------
    tracer : cad.Tracer
    points : (P, 3) mm
    normals : (P, 3) unit; only light arriving on this side counts.
    lights : sequence of cad.DirectionalLight / cad.PointLight (point-like: area lights give
        their samples first, ``light.samples``).
    shadows : bool
        False: no shadow rays (every light above the horizon counts).

    Returns
    -------
    (L, P) float64: ``light_scale · max(0, n·ω) · V`` (the G-buffer's units), V the
    visibility of a shadow ray lifted off the surface by :data:`cad.cast.SHADOW_OFFSET` of
    the tracer's extent.
    """
    p = tracer.to_frame(np.asarray(points, float).reshape(-1, 3))
    n = np.asarray(normals, float).reshape(-1, 3)
    out = np.zeros((len(tuple(lights)), len(p)))
    origins = (p + float(SHADOW_OFFSET) * n).astype(np.float32)
    for k, light in enumerate(lights):
        if not isinstance(light, (DirectionalLight, PointLight)):
            raise TypeError(f"irradiance_at takes point-like lights (samples of area lights), "
                            f"got {type(light).__name__}")
        dirs, dist_mm, scale = light.towards(p, tracer.origin, tracer.scale)
        dirs = np.broadcast_to(dirs, p.shape)
        e = scale * np.maximum(np.einsum("ij,ij->i", dirs, n), 0.0)
        lit = np.flatnonzero(e > 0)
        if shadows and len(lit) and tracer.scene is not None:
            tfar = None
            if np.isfinite(dist_mm).any():
                tfar = (dist_mm[lit] / tracer.scale * float(SHADOW_TFAR_MARGIN)).astype(np.float32)
            hit = tracer.scene.run(np.ascontiguousarray(origins[lit]),
                                   np.ascontiguousarray(dirs[lit], np.float32), dists=tfar,
                                   query="OCCLUDED")
            e[lit[np.asarray(hit) >= 0]] = 0.0
        out[k] = e
    return out


def bounce_lights(tracer, refl: Reflectors, lights, count: int, start: int = 0, *,
                  min_distance_mm: float = 0.0, seed: int = BOUNCE_SEED) -> tuple[PointLight, ...]:
    """The bounce lights of one pass: per sample point and light group, a one-sided emitter.

    Parameters
    ----------
    tracer : cad.Tracer (shadows of the lights at the sample points)
    refl : Reflectors (:func:`reflectors`), parts of ``tracer.mesh``
    lights : the pass's point-like lights (the groups they name are the groups lit)
    count : int, sample points (sample indices ``start .. start + count - 1``)
    min_distance_mm : float, the falloff clamp of every bounce light (module notes)

    Returns
    -------
    tuple of cad.PointLight
        ``count × groups``, group-major in the order groups first appear in ``lights``; of
        intensity ρ/π · E_k(y) · A / count (0 for a point no light of the group reaches), at
        ``y`` lifted by :data:`LIFT` of the tracer's extent along ``n``, normal ``n``.
    """
    lights = tuple(lights)
    points, normals, albedo = reflector_samples(refl, count, start, seed)
    E = irradiance_at(tracer, points, normals, lights)
    groups = list(dict.fromkeys(light.group for light in lights))
    which = np.array([groups.index(light.group) for light in lights], int)
    lifted = points + LIFT * tracer.scale * normals
    weight = albedo / np.pi * refl.area_m2 / max(count, 1)
    return tuple(
        PointLight(position=tuple(y), intensity=float(w * e), group=g, normal=tuple(n),
                   min_distance_mm=min_distance_mm)
        for k, g in enumerate(groups)
        for y, n, w, e in zip(lifted, normals, weight, E[which == k].sum(axis=0), strict=True))


def clamped_plane_fraction(height_mm, min_distance_mm) -> np.ndarray:
    """The share of the bounce a receiver keeps under the falloff clamp, in closed form.

    A small surface at height h facing a uniform infinite Lambertian plane (irradiance π L
    unclamped) gets, with the falloff max(r, r_min), the fraction
    ``(h / r_min)² (1 + 2 ln(r_min / h))`` for h < r_min and 1 otherwise (the disk r < r_min
    integrated with 1/r_min², the rest as the unclamped form factor h² / r_min²).

    Parameters
    ----------
    height_mm, min_distance_mm : array_like, >= 0, broadcast together; NaN gives NaN.

    Examples
    --------
    >>> clamped_plane_fraction([0.5, 1.0, 2.0], 1.0).round(4)
    array([0.5966, 1.    , 1.    ])
    """
    h, r = np.broadcast_arrays(np.asarray(height_mm, float), np.asarray(min_distance_mm, float))
    q = np.divide(h, r, out=np.full(h.shape, np.inf), where=r > 0)  # r = 0: no clamp
    inside = (q >= 0) & (q < 1)
    safe = np.where(inside & (q > 0), q, 1.0)
    out = np.where(inside, safe**2 * (1.0 + 2.0 * np.log(1.0 / safe)), 1.0)
    out = np.where(q == 0, 0.0, out)  # a receiver in the reflector's plane gets nothing
    return np.where(np.isnan(h) | np.isnan(r), np.nan, out)
