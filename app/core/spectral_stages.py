"""Pure spectral stages: materials, the render grid, H and G, shading, relighting, the pixel probe.

Every function here takes what it needs as arguments and keeps nothing: the pipeline
(:class:`app.core.pipeline.Pipeline`) owns every cache. :mod:`app.core.stages` hands these
names on, so callers keep importing them from there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import spectral
from app.core.sample_priors import resolve_prior
from spectral import colorimetry
from spectral.core.specs import NoiseSpec
from spectral.render import pixel_kernels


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


def floor_material(band_model, albedo: float):
    """A Lambertian grey of ``albedo`` seen through the shared band model (its native grid)."""
    grey = spectral.GreyMaterial.from_H(band_model.H, albedo)
    grey.H = band_model.H
    return grey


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
