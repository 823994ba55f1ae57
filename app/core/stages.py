"""Pure stages between :class:`app.core.settings.RenderSettings` and the ``cad``/``spectral`` packages.

Every function here takes what it needs as arguments and keeps nothing: the pipeline
(:class:`app.core.pipeline.Pipeline`) owns every cache and decides, from the settings
sections, what to recompute.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import cad
import spectral
from app.core.sample_priors import resolve_prior
from app.core.settings import CameraSpec, LightSpec
from spectral import colorimetry, register_material  # noqa: F401 (public name: app.stages.register_material)
from spectral.core.specs import NoiseSpec
from spectral.render import pixel_kernels

RGB_DISPLAYS = {"srgb": "sRGB", "p3": "Display P3", "display p3": "Display P3"}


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


def floor_material(band_model, albedo: float):
    """A Lambertian grey of ``albedo`` seen through the shared band model (its native grid)."""
    grey = spectral.GreyMaterial.from_H(band_model.H, albedo)
    grey.H = band_model.H
    return grey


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


# ---------------------------------------------------------------------- spectral
def material(name: str):
    """A material by registered name, bundled name or file path (loaded anew: callers cache)."""
    return spectral.load_material(name)


def common_band_model(materials: list):
    """The (H, band centres) all materials share; a clear error when they differ."""
    first = materials[0]
    for m in materials[1:]:
        if m.H.shape != first.H.shape or not np.allclose(m.H, first.H):
            raise ValueError(
                f"materials {first.name!r} and {m.name!r} were measured with different band "
                "models; import one through VMSC into the other's bands"
            )
    return first


def wavelength_grid(step: float) -> np.ndarray:
    """The render grid 380–780 nm at ``step`` nm (5 nm: ``spectral.WAVELENGTHS`` itself), read-only."""
    if step == spectral.wavelengths.grid_step(spectral.WAVELENGTHS):
        return spectral.WAVELENGTHS
    wl = spectral.make_grid(380.0, 780.0, step)
    wl.setflags(write=False)
    return wl


def _band_wavelengths(material_like) -> np.ndarray:
    """Grid of a material's H: measured files carry ``band_wavelengths``, analytic ones ``wavelengths``."""
    for name in ("band_wavelengths", "wavelengths"):
        wl = getattr(material_like, name, None)
        if wl is not None:
            return np.asarray(wl, float)
    return spectral.WAVELENGTHS


def band_matrix(material_like, wavelengths) -> np.ndarray:
    """A material's H (N, M) on the render grid, each band's integral kept (read-only)."""
    H = np.ascontiguousarray(material_like.H, dtype=float)
    src = _band_wavelengths(material_like)
    wl = np.asarray(wavelengths, float)
    if src.shape == wl.shape and np.array_equal(src, wl):
        return H
    H = spectral.wavelengths.resample_weights(src, H, wl)
    H.setflags(write=False)
    return H


def noise_argument(noise):
    """The ``noise`` argument of :func:`spectral.estimation_matrix` for a :class:`NoiseSpec`.

    "camera": the default camera's noise variance at mid-scale signal (12-bit, KAF-8300).
    """
    spec = NoiseSpec.parse(noise)
    if spec.kind == "camera":
        model = spectral.BandModel.default().noise
        return float(np.mean(model.variance(0.5)))
    return spec.to_json()


def estimation_matrix(material_like, estimator: str, prior: str, noise, wavelengths,
                      materials=()) -> np.ndarray:
    """G (M, N) on ``wavelengths`` for a material's band model (read-only).

    Prior ``sample``: the sample priors of ``materials`` (else of ``material_like``), see
    :func:`app.core.sample_priors.scene_sample_prior`.
    """
    H = band_matrix(material_like, wavelengths)
    G = spectral.estimation_matrix(estimator, H,
                                   prior=resolve_prior(prior, list(materials) or [material_like]),
                                   noise=noise_argument(noise),
                                   wavelengths=np.asarray(wavelengths, float))
    G.setflags(write=False)
    return G


class _Interpolated:
    """A measured material evaluated with a chosen interpolation method."""

    def __init__(self, material, method: str):
        self.material, self.method = material, method
        self.n_bands, self.H = material.n_bands, material.H

    def evaluate(self, theta_i, phi_i, theta_o, phi_o):
        return self.material.evaluate(theta_i, phi_i, theta_o, phi_o, method=self.method)


def _with_method(material, method: str):
    if material is None or method == "multilinear" or not hasattr(material, "grid"):
        return material
    return _Interpolated(material, method)


def shade(gb, materials_by_part: dict, interpolation: str, on_evaluate=None) -> dict:
    """Band images per light group from a G-buffer (``spectral.shade``)."""
    mats = [_with_method(materials_by_part.get(name), interpolation) for name in gb.part_names]
    return spectral.shade(
        gb.theta_i, gb.phi_i, gb.theta_o, gb.phi_o, gb.visibility, gb.light_scale,
        gb.part_id, gb.hit, mats, gb.light_groups, on_evaluate=on_evaluate,
    )


def relight(bands: dict, matrices: dict, hit: np.ndarray, index: np.ndarray) -> np.ndarray:
    """XYZ (K, 3) float32 of the hit pixels, one row per flat index in ``index``."""
    return pixel_kernels.relight_hits(bands, matrices, hit, index)


# ---------------------------------------------------------------------- display
@dataclass(frozen=True)
class Shown:
    srgb: np.ndarray
    signals: np.ndarray | None
    gamut_mask: np.ndarray | None


def display_profile(name: str, wavelengths: np.ndarray | None = None):
    """"sRGB"/"P3" (monitor spaces) or a ``spectral.DisplayProfile`` by name or JSON path.

    ``wavelengths``: the render grid its spectra are resampled onto (default 5 nm).
    """
    if str(name).lower() in RGB_DISPLAYS:
        return RGB_DISPLAYS[str(name).lower()]
    if wavelengths is None or np.array_equal(wavelengths, spectral.WAVELENGTHS):
        return spectral.DisplayProfile.load(str(name))
    step = spectral.wavelengths.grid_step(wavelengths)
    return spectral.DisplayProfile.load(str(name), wavelength_grid(step))


def display(XYZ: np.ndarray, hit: np.ndarray, index: np.ndarray, profile, method: str,
            spectra=None, projected=None, projection=None) -> Shown:
    """XYZ -> what the monitor shows, plus display signals (six-primary: P = 6).

    Parameters
    ----------
    XYZ : (K, 3) rows of the hit pixels (:func:`relight`); hit (H, W) bool and index (K,)
        the pixels that show a part, in the rows' order.
    profile : "sRGB"/"Display P3" or a ``spectral.DisplayProfile`` (:func:`display_profile`).
    method : conversion method (``spectral.DISPLAY_METHODS``).
    spectra : callable returning the hit pixels' spectra v = W G c (K, M), for the spectral
        method (called only when needed), or
    projected : callable returning them projected, (K, P + 3) ``v @
        spectral.display.spectral_fast.target_projection(profile)`` (no (K, M)), or
    projection : callable returning (band images {group: (H, W, N)}, matrices {group:
        (N, P + 3)}) whose ``pixel_kernels.project_hits`` are those rows (preferred: the
        compiled pass ``spectral.display.fused`` projects per pixel, no (K, P + 3) rows).

    Only pixels that show a part are converted; the background is black (zero drive). The
    soft proof is the drives' XYZ through the sRGB kernel (float32, the encode table of
    ``spectral.colorimetry``: within one 8-bit level of ``softproof_sRGB8``).
    """
    if isinstance(profile, str):  # a monitor: its encoded RGB is the signal
        srgb, oog = pixel_kernels.XYZ_hits_to_sRGB8(XYZ, hit, profile, index)
        return Shown(srgb, None, oog)
    from spectral.display import fused
    from spectral.display.methods import XYZ_to_linear_drives

    if method == "spectral" and projection is not None and fused.supports(profile):  # one pass
        bands, matrices = projection()
        return Shown(*fused.show_hits(XYZ, hit, index, profile, bands=bands, matrices=matrices))
    if method == "spectral" and projected is not None and fused.supports(profile):
        return Shown(*fused.show_hits(XYZ, hit, index, profile, projected=projected()))
    if projection is not None:
        projected = lambda: pixel_kernels.project_hits(*projection(), hit, index)  # noqa: E731
    kwargs = {}
    if method == "spectral" and projected is not None:
        kwargs["projected_spectra"] = projected()
    elif method == "spectral" and spectra is not None:
        kwargs["spectra"] = spectra()
    drives, mask_hit = XYZ_to_linear_drives(np.asarray(XYZ), profile, method, **kwargs)
    drives = drives.astype(np.float32)
    signals = np.zeros((hit.size, profile.n_primaries), np.float32)
    signals[index] = profile.tone.to_signals(drives)
    mask = np.zeros(hit.size, bool)
    mask[index] = mask_hit
    shown = profile.black_XYZ().astype(np.float32) + drives @ profile.primaries_XYZ().astype(np.float32)
    srgb, _ = pixel_kernels.XYZ_hits_to_sRGB8(shown, hit, "sRGB", index)
    return Shown(srgb, signals.reshape(hit.shape + (-1,)), mask.reshape(hit.shape))


def display_reference(XYZ: np.ndarray, hit: np.ndarray, profile, method: str, spectra=None) -> Shown:
    """:func:`display` as it was before the compiled spectral solver (benchmarks, tests):
    the reference solver on full (K, M) spectra, the float64 soft proof."""
    from spectral.display import methods, softproof_sRGB8, spectral_method

    solve = spectral_method.linear_drive if method == "spectral" else methods.DISPLAY_METHODS[method]
    X, mask_hit = methods.map_lab_neutral(np.asarray(XYZ, float), profile)
    v = spectra() if method == "spectral" and spectra is not None else None
    a = np.clip(solve(X - profile.black_XYZ(), profile, v), 0.0, 1.0)
    a[a < methods._SNAP] = 0.0
    a[a > 1.0 - methods._SNAP] = 1.0
    sig_hit = profile.tone.to_signals(a)
    signals = np.zeros(hit.shape + (profile.n_primaries,), np.float32)
    signals[hit] = sig_hit
    mask = np.zeros(hit.shape, bool)
    mask[hit] = mask_hit
    srgb = np.zeros(hit.shape + (3,), np.uint8)
    srgb[hit] = softproof_sRGB8(sig_hit, profile)
    return Shown(srgb, signals, mask)


# ---------------------------------------------------------------------- probe
@dataclass(frozen=True)
class ProbeInputs:
    """What a pixel probe needs, gathered by the pipeline."""

    gbuffer: object
    bands: dict
    G: np.ndarray
    wavelengths: np.ndarray
    illuminants: dict  # group -> (M,) SPD
    factors: dict  # group -> intensity factor (0: switched off)
    white_illuminant: np.ndarray  # (M,) SPD of the Lab white
    exposure: float
    material_of: dict  # part name -> material name


def probe(inputs: ProbeInputs, x: int, y: int) -> dict:
    """Part, material, local angles, band signals, spectrum v = W G c, XYZ and Lab of one pixel."""
    gb = inputs.gbuffer
    h, w = gb.shape
    if not (0 <= x < w and 0 <= y < h):
        raise ValueError(f"pixel ({x}, {y}) outside the {w}×{h} image")
    out = {"x": x, "y": y, "hit": bool(gb.hit[y, x])}
    if not out["hit"]:
        return out
    name = gb.part_names[gb.part_id[y, x]]
    G, wl, exposure = inputs.G, inputs.wavelengths, inputs.exposure
    v = np.zeros(wl.size)
    XYZ = np.zeros(3)
    for group, img in inputs.bands.items():
        S, f = inputs.illuminants[group], inputs.factors[group]
        c = img[y, x].astype(float)
        v += f * spectral.spectral_radiance(c, G, S, wl, exposure=exposure)
        XYZ += f * (spectral.relight_matrix(G, S, wl, exposure=exposure) @ c)
    white = colorimetry.illuminant_white_XYZ(inputs.white_illuminant, wl)
    out.update(
        part=name, material=inputs.material_of[name],
        theta_i_deg=np.degrees(gb.theta_i[:, y, x]), phi_i_deg=np.degrees(gb.phi_i[:, y, x]),
        theta_o_deg=float(np.degrees(gb.theta_o[y, x])), phi_o_deg=float(np.degrees(gb.phi_o[y, x])),
        visibility=gb.visibility[:, y, x].copy(),
        bands={g: img[y, x].copy() for g, img in inputs.bands.items()},
        wavelengths=wl, spectrum=v, XYZ=XYZ, Lab=colorimetry.XYZ_to_Lab(XYZ, white),
    )
    return out
