"""Small adapters between :class:`app.settings.RenderSettings` and the pure stages.

They translate plain settings into ``cad``/``spectral`` objects, and cache what is
costly to rebuild (material files, estimation matrices, display profiles).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

import cad
import spectral
from app.settings import CameraSpec, LightSpec
from spectral import colorimetry
from spectral.render import pixel_kernels

RGB_DISPLAYS = {"srgb": "sRGB", "p3": "Display P3", "display p3": "Display P3"}


# ---------------------------------------------------------------------- geometry
def make_camera(spec: CameraSpec, bounds, width: int, height: int):
    """A ``cad.Camera`` from settings: explicit eye/target, or a standard view framing bounds.

    Cached (cameras are immutable): the pipeline asks for its camera several times per
    render, and building one costs ~0.7 ms, as much as a relight's whole display stage.
    """
    lo, hi = (tuple(map(float, np.ravel(b))) for b in bounds)
    try:
        hash(spec)
    except TypeError:  # a hand-built spec with list fields: not cacheable
        return _camera_cached.__wrapped__(spec, (lo, hi), int(width), int(height))
    return _camera_cached(spec, (lo, hi), int(width), int(height))


@lru_cache(maxsize=32)
def _camera_cached(spec: CameraSpec, bounds: tuple, width: int, height: int):
    if spec.eye is not None and spec.target is not None:
        return cad.Camera(eye=spec.eye, target=spec.target, up=spec.up, fov_deg=spec.fov_deg,
                          width=width, height=height)
    view = spec.view if spec.view in cad.VIEW_NAMES else "iso"
    return cad.standard_view(bounds, view, width=width, height=height, fov_deg=spec.fov_deg)


def spec_to_light(spec: LightSpec):
    if spec.kind == "directional":
        return cad.DirectionalLight(direction=spec.vector, intensity=spec.intensity, group=spec.group)
    if spec.kind == "point":
        return cad.PointLight(position=spec.vector, intensity=spec.intensity, group=spec.group)
    raise ValueError(f"unknown light kind {spec.kind!r} (directional or point)")


def light_to_spec(light) -> LightSpec:
    if isinstance(light, LightSpec):
        return light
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
_REGISTERED: dict[str, object] = {}


def register_material(name: str, material_obj) -> None:
    """Make a material object (e.g. ``spectral.AnalyticMaterial``) usable by name in settings."""
    if not hasattr(material_obj, "evaluate") or not hasattr(material_obj, "H"):
        raise TypeError("a material needs .evaluate(theta_i, phi_i, theta_o, phi_o) and .H")
    _REGISTERED[name] = material_obj


def material(name: str):
    """A material by registered name, bundled name or file path (files are loaded once)."""
    if name in _REGISTERED:
        return _REGISTERED[name]
    return _load_material(name)


@lru_cache(maxsize=32)
def _load_material(name: str):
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
    """The render grid 380–780 nm at ``step`` nm (5 nm: ``spectral.WAVELENGTHS`` itself)."""
    if step == spectral.wavelengths.grid_step(spectral.WAVELENGTHS):
        return spectral.WAVELENGTHS
    return _grid_cached(float(step))


@lru_cache(maxsize=8)
def _grid_cached(step: float) -> np.ndarray:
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
    """A material's H (N, M) on the render grid, each band's integral kept (cached)."""
    H = np.ascontiguousarray(material_like.H, dtype=float)
    src = _band_wavelengths(material_like)
    wl = np.asarray(wavelengths, float)
    if src.shape == wl.shape and np.array_equal(src, wl):
        return H
    return _band_matrix_cached(H.tobytes(), H.shape, src.tobytes(), wl.tobytes())


@lru_cache(maxsize=16)
def _band_matrix_cached(H_bytes: bytes, shape: tuple, src_bytes: bytes, wl_bytes: bytes):
    H = spectral.wavelengths.resample_weights(np.frombuffer(src_bytes), np.frombuffer(H_bytes).reshape(shape),
                                              np.frombuffer(wl_bytes))
    H.setflags(write=False)
    return H


def _noise_value(noise):
    """"camera": the default camera's noise variance at mid-scale signal (12-bit, KAF-8300)."""
    if noise == "camera":
        model = spectral.BandModel.default().noise
        return float(np.mean(model.variance(0.5)))
    return noise


@lru_cache(maxsize=64)
def _estimation_cached(H_bytes: bytes, shape: tuple, estimator: str, prior: str, noise, wl_bytes: bytes):
    H = np.frombuffer(H_bytes).reshape(shape)
    wl = np.frombuffer(wl_bytes)
    G = spectral.estimation_matrix(estimator, H, prior=prior, noise=noise, wavelengths=wl)
    G.setflags(write=False)
    return G


def estimation_matrix(material_like, estimator: str, prior: str, noise, wavelengths) -> np.ndarray:
    """G (M, N) on ``wavelengths`` for a material's band model (cached on H, method, prior, noise)."""
    H = band_matrix(material_like, wavelengths)
    noise = _noise_value(noise)
    return _estimation_cached(H.tobytes(), H.shape, estimator, prior, noise,
                              np.ascontiguousarray(wavelengths, float).tobytes())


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
        return _profile_cached(str(name))
    return _profile_cached(str(name), spectral.wavelengths.grid_step(wavelengths))


@lru_cache(maxsize=16)
def _profile_cached(name: str, step: float | None = None):
    if step is None:
        return spectral.DisplayProfile.load(name)
    return spectral.DisplayProfile.load(name, wavelength_grid(step))


def display(XYZ: np.ndarray, pipeline, settings) -> Shown:
    """XYZ -> what the monitor shows, plus display signals (six-primary: P = 6).

    Only pixels that show a part are converted; the background is black (zero drive).
    The spectral method matches each pixel's estimated spectrum v = W G c.
    """
    profile = display_profile(settings.display, pipeline.wavelengths)
    hit, index = _coverage(XYZ, pipeline)
    if isinstance(profile, str):  # a monitor: its encoded RGB is the signal
        srgb, oog = pixel_kernels.XYZ_to_sRGB8_pixels(XYZ, hit, profile, index)
        return Shown(srgb, None, oog)
    from spectral.display import XYZ_to_display_signals, softproof_sRGB8

    kwargs = {}
    if settings.display_method == "spectral":
        kwargs["spectra"] = pipeline.spectral_samples(hit)
    sig_hit, mask_hit = XYZ_to_display_signals(np.asarray(XYZ)[hit], profile, settings.display_method,
                                               return_mask=True, **kwargs)
    signals = np.zeros(hit.shape + (profile.n_primaries,), np.float32)
    signals[hit] = sig_hit
    mask = np.zeros(hit.shape, bool)
    mask[hit] = mask_hit
    srgb = np.zeros(hit.shape + (3,), np.uint8)
    srgb[hit] = softproof_sRGB8(sig_hit, profile)
    return Shown(srgb, signals, mask)


def _coverage(XYZ: np.ndarray, pipeline) -> tuple[np.ndarray, np.ndarray]:
    """(hit, flat index) of a relit image: remembered by the kernels' buffer pool, else
    asked of the pipeline (whose G-buffer lookup rebuilds the camera: ~1 ms per call)."""
    known = pixel_kernels.coverage(XYZ)
    if known is not None and known[0].shape == XYZ.shape[:2]:
        return known
    return pipeline.gbuffer().hit, pipeline.hit_index()


# ---------------------------------------------------------------------- probe
def probe(pipeline, x: int, y: int) -> dict:
    """Part, material, local angles, band signals, spectrum v = W G c, XYZ and Lab of one pixel."""
    gb = pipeline.gbuffer()
    h, w = gb.shape
    if not (0 <= x < w and 0 <= y < h):
        raise ValueError(f"pixel ({x}, {y}) outside the {w}×{h} image")
    out = {"x": x, "y": y, "hit": bool(gb.hit[y, x])}
    if not out["hit"]:
        return out
    name = gb.part_names[gb.part_id[y, x]]
    s = pipeline.settings
    bands = pipeline.band_images()
    G = pipeline.G()
    wl = pipeline.wavelengths
    v = np.zeros(wl.size)
    XYZ = np.zeros(3)
    for group, img in bands.items():
        S = spectral.illuminant(pipeline.illuminant_of(group), wl)
        c = img[y, x].astype(float)
        v += spectral.spectral_radiance(c, G, S, wl, exposure=s.exposure)
        XYZ += spectral.relight_matrix(G, S, wl, exposure=s.exposure) @ c
    white = colorimetry.illuminant_white_XYZ(spectral.illuminant(s.illuminant, wl), wl)
    out.update(
        part=name, material=s.material_map.get(name, s.material),
        theta_i_deg=np.degrees(gb.theta_i[:, y, x]), phi_i_deg=np.degrees(gb.phi_i[:, y, x]),
        theta_o_deg=float(np.degrees(gb.theta_o[y, x])), phi_o_deg=float(np.degrees(gb.phi_o[y, x])),
        visibility=gb.visibility[:, y, x].copy(),
        bands={g: img[y, x].copy() for g, img in bands.items()},
        wavelengths=wl, spectrum=v, XYZ=XYZ, Lab=colorimetry.XYZ_to_Lab(XYZ, white),
    )
    return out
