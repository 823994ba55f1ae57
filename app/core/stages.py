"""Pure stages between :class:`app.core.settings.RenderSettings` and the ``cad``/``spectral`` packages.

Every function here takes what it needs as arguments and keeps nothing: the pipeline
(:class:`app.core.pipeline.Pipeline`) owns every cache and decides, from the settings
sections, what to recompute. This module holds the geometry and light stages (camera,
lights, environment maps, floor, walls and their bounce, the pass accumulation); the
spectral stages (:mod:`app.core.spectral_stages`) and the display stage
(:mod:`app.core.display_stage`) are handed on from here under their usual names.
"""

from __future__ import annotations

import numpy as np

import cad
from app.core.display_stage import RGB_DISPLAYS, Shown, display, display_profile, display_reference  # noqa: F401
from app.core.settings import CameraSpec, LightSpec
from app.core.spectral_stages import (  # noqa: F401  (the stages' names, as callers import them)
    ProbeInputs,
    band_matrix,
    common_band_model,
    estimation_matrix,
    floor_material,
    material,
    noise_argument,
    probe,
    relight,
    shade,
    wavelength_grid,
)
from spectral import register_material  # noqa: F401 (public name: app.stages.register_material)


# ---------------------------------------------------------------------- geometry
def make_camera(spec: CameraSpec, bounds, width: int, height: int):
    """A ``cad.Camera`` from settings: explicit eye/target, or a standard view framing bounds."""
    if spec.eye is not None and spec.target is not None:
        return cad.Camera(eye=spec.eye, target=spec.target, up=spec.up, fov_deg=spec.fov_deg,
                          width=int(width), height=int(height))
    view = spec.view if spec.view in cad.VIEW_NAMES else "iso"
    lo, hi = (tuple(map(float, np.ravel(b))) for b in bounds)
    return cad.standard_view((lo, hi), view, width=int(width), height=int(height), fov_deg=spec.fov_deg)


def spec_to_light(spec: LightSpec):
    if spec.kind == "directional":
        return cad.DirectionalLight(direction=spec.vector, intensity=spec.intensity, group=spec.group)
    if spec.kind == "point":
        return cad.PointLight(position=spec.vector, intensity=spec.intensity, group=spec.group)
    if spec.kind == "rect":
        return cad.RectLight(center=spec.vector, u=spec.u, v=spec.v, radiance=spec.intensity,
                             group=spec.group)
    if spec.kind == "sphere":
        return cad.SphereLight(center=spec.vector, radius=spec.radius, radiance=spec.intensity,
                               group=spec.group)
    if spec.kind == "environment":
        return environment_light(spec)
    raise ValueError(f"unknown light kind {spec.kind!r} (directional, point, rect, sphere or environment)")


def read_environment(path):
    """The components of an environment file (``spectral.io.spectral_environment.load_environment``):
    an RGB map's three channels, or a spectral EXR split into K ≤ 8 non-negative components."""
    from spectral.io.spectral_environment import load_environment

    return load_environment(path)


def environment_light(spec: LightSpec, components=None):
    """The ``cad.EnvironmentLight`` of an environment spec: one light group per component
    (``components``: the file's :func:`read_environment`, read here if not given)."""
    components = read_environment(spec.file) if components is None else components
    return cad.EnvironmentLight(components.maps, rotation_deg=spec.rotation_deg or 0.0,
                                scale=spec.intensity, prefix=spec.group, components=components.names)


def environment_groups(prefix: str, components, wavelengths) -> dict:
    """Light group -> (illuminant, luminance factor) of every component of one environment.

    A component's group ``<prefix>:<name>`` takes the component's emission as illuminant
    (RGB: the basis ``mallett2019:R|G|B``; spectral: its spectrum s_k as a
    ``spectral.SampledIlluminant``) and the factor ``components.factors()[k]``: the relight
    normalises each group's illuminant to its own luminance, the factor puts the components
    back in proportion (RGB: the basis' luminance shares).
    """
    factors = components.factors(wavelengths)
    return {f"{prefix}:{name}": (emission, float(factor))
            for name, emission, factor in zip(components.names, components.emission, factors, strict=True)}


def pass_lights(lights: list, p: int) -> list:
    """The point-like lights of pass ``p``: area lights give their sample number ``p``, an
    environment one directional sample ``p`` per component."""
    return [sample for light in lights
            for sample in (light.samples(1, start=p) if isinstance(light, cad.SAMPLED_LIGHTS) else (light,))]


#: name of the floor part (``scene.floor``)
FLOOR = "floor"


def with_floor(mesh):
    """The mesh with a floor part under it (:func:`cad.with_floor`)."""
    return cad.with_floor(mesh, mesh.part_names, name=FLOOR)[0]


#: name of the booth walls' part (``scene.walls``)
WALL = "wall"
#: the bounce lights' falloff clamp r_min as a fraction of the floor's edge (cad.bounce:
#: bounded blotches where the part touches the floor, bias only closer than r_min)
BOUNCE_MIN_DISTANCE = 0.02


def with_walls(mesh):
    """The mesh (with its floor) inside booth walls (:func:`cad.with_booth_walls`)."""
    return cad.with_booth_walls(mesh, mesh.part_names, floor=FLOOR, name=WALL)[0]


def bounce_reflectors(mesh, albedo: float):
    """The floor and walls of ``mesh`` as the reflectors of the bounce (``cad.reflectors``)."""
    return cad.reflectors(mesh, {name: albedo for name in (FLOOR, WALL) if name in mesh.part_names})


def bounce_min_distance(refl) -> float:
    """r_min (mm) of the bounce lights: :data:`BOUNCE_MIN_DISTANCE` of the floor's edge."""
    horizontal = refl.normals[:, 2] > 0.5
    corners = refl.corners[horizontal] if horizontal.any() else refl.corners
    xy = corners.reshape(-1, 3)[:, :2]
    return BOUNCE_MIN_DISTANCE * float(np.max(xy.max(axis=0) - xy.min(axis=0)))


def bounce_lights(tracer, refl, lights: list, p: int, count: int) -> list:
    """The bounce lights of pass ``p`` (``count`` points, :func:`cad.bounce_lights`) lit by
    that pass's point-like ``lights``."""
    return list(cad.bounce_lights(tracer, refl, lights, count, start=p * count,
                                  min_distance_mm=bounce_min_distance(refl)))


class Accumulator:
    """Running sum of per-pass band images; the mean over passes is the box-filtered image.

    The first pass's float32 images become the sum (added to in place, not copied): the
    caller hands them over.
    """

    def __init__(self, bands: dict, hit: np.ndarray, copy: bool = True):
        # float32 sums: K groups of (H, W, N) at 1024×768 are 200 MB at K = 4 (400 MB in float64);
        # the relative rounding of a sum of n passes stays below n · 6e-8. The first pass's
        # images are taken over (added into, not copied: 200 MB at K = 4); its hit mask is
        # the cached G-buffer's, so it is copied before the passes widen it.
        self.sum = {g: np.asarray(b, np.float32) for g, b in bands.items()}
        self.hit = hit.copy() if copy else hit
        self.n = 1

    def add(self, bands: dict, hit: np.ndarray) -> None:
        for g, b in bands.items():
            self.sum[g] += b
        self.hit |= hit
        self.n += 1

    def mean(self) -> tuple[dict, np.ndarray]:
        """The mean, computed in place (the accumulator is done: no second set of images)."""
        if self.n > 1:
            for b in self.sum.values():
                b /= np.float32(self.n)
        return self.sum, self.hit

    def mean_copy(self) -> tuple[dict, np.ndarray]:
        """The mean so far, leaving the sums to accumulate further (progressive display)."""
        return {g: b / np.float32(self.n) for g, b in self.sum.items()}, self.hit.copy()


def light_to_spec(light) -> LightSpec:
    if isinstance(light, LightSpec):
        return light
    if isinstance(light, cad.EnvironmentLight):
        raise TypeError("an environment light has no file to save: give it as "
                        "LightSpec(kind='environment', file=...)")
    if isinstance(light, cad.RectLight):
        return LightSpec("rect", tuple(map(float, light.center)), float(light.radiance), light.group,
                         u=tuple(map(float, light.u)), v=tuple(map(float, light.v)))
    if isinstance(light, cad.SphereLight):
        return LightSpec("sphere", tuple(map(float, light.center)), float(light.radiance), light.group,
                         radius=float(light.radius))
    if isinstance(light, cad.DirectionalLight):
        return LightSpec("directional", tuple(map(float, light.direction)), float(light.intensity),
                         light.group)
    if isinstance(light, cad.PointLight):
        return LightSpec("point", tuple(map(float, light.position)), float(light.intensity), light.group)
    raise TypeError(f"not a light: {light!r}")


def visible_parts(scene, hidden: tuple[str, ...]) -> list[str] | None:
    """Names of the parts to mesh (None: all of them)."""
    if not hidden:
        return None
    names = [n for n in scene.part_names if n not in set(hidden)]
    if not names:
        raise ValueError("every part is hidden: nothing to render")
    return names
