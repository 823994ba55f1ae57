"""Ground-truth reference renders: the virtual samples' spectral BRDFs at 1 nm, per pixel.

An independent path for measuring the product's error (issue 7, §1). Per sub-pixel it
evaluates the *virtual sample* (``rig.sim.samples.AnalyticSample`` around the analytic
model the bundled material was generated from) at the exact local angles, on a 1 nm grid,
multiplies by the illuminant SPD, cos θi, the light's intensity and visibility, and
integrates with the CIE colour-matching functions; sub-pixels are box-filtered to pixels.
No band model, no estimation matrix, no angle table, no interpolation, no relight matrix.

Absolute scale (the product's, ``spectral.relight`` docstring): a white diffuser facing a
unit light has Y = 100 · exposure, i.e.

    XYZ = 100 π · exposure · Σ_λ A(λ) S(λ) f(λ) cos θi s V / Σ_λ ȳ(λ) S(λ).

Code shared with the product path (stated exactly, as the issue asks):
``cad.load``, ``cad.tessellate`` (at a much finer chord error), ``cad.deflection_for``,
``cad.raycast`` (geometry, shading frames, shadow rays), the camera of the product view
(``Pipeline.camera()`` resized for supersampling), ``spectral.colorimetry.cmfs`` (the CIE
tables through colour-science), ``spectral.illuminant`` (the SPD, at 1 nm) and the analytic
BRDF models of ``spectral.analytic`` (they *define* the materials: the bundled tables are
generated from them). Directions are rebuilt from the G-buffer angles here, not with
``spectral.analytic.angles_to_dirs``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import cad
import spectral
from spectral import colorimetry

#: Reference settings: 1 nm, chord error 0.1 px, 3×3 sub-pixels.
GT_STEP_NM = 1.0
GT_PIXEL_FRACTION = 0.1
GT_SUPERSAMPLE = 3
CHUNK = 8192  # sub-pixels per BRDF evaluation (CHUNK × 401 float64 ≈ 26 MB)


def virtual_sample(material: str):
    """The virtual sample behind a bundled analytic material (e.g. "red-satin")."""
    from resources.materials import make_materials as module
    from rig.sim.samples import AnalyticSample

    base = material[:-4] if material.endswith("-5deg") else material
    if base not in module.MATERIALS:
        raise ValueError(f"no virtual sample for material {material!r}; analytic materials: "
                         f"{', '.join(module.MATERIALS)}")
    return AnalyticSample(module.MATERIALS[base].model, material)


def _dirs(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    s = np.sin(theta)
    return np.stack([s * np.cos(phi), s * np.sin(phi), np.cos(theta)], axis=-1)


@dataclass
class Reference:
    """A ground-truth image: XYZ (H, W, 3) 0–100 scale and sub-pixel coverage (H, W)."""

    XYZ: np.ndarray
    coverage: np.ndarray
    part_id: np.ndarray
    seconds: float


def _integrate(gb, samples: dict, illuminants: dict, wl: np.ndarray, exposure: float) -> np.ndarray:
    """Sub-pixel XYZ (h, w, 3) from a G-buffer: spectral BRDF × SPD × CMFs, per light."""
    A = colorimetry.cmfs(wl)
    out = np.zeros(gb.hit.shape + (3,))
    for li, group in enumerate(gb.light_groups):
        S = illuminants[group]
        weight = (A * S[:, None]) * (100.0 * np.pi * exposure / float(A[:, 1] @ S))
        lit = gb.hit & (gb.visibility[li] > 0)
        for pid, name in enumerate(gb.part_names):
            ys, xs = np.nonzero(lit & (gb.part_id == pid))
            sample = samples[name]
            for s in range(0, ys.size, CHUNK):
                y, x = ys[s:s + CHUNK], xs[s:s + CHUNK]
                ti = gb.theta_i[li, y, x].astype(float)
                wi = _dirs(ti, gb.phi_i[li, y, x].astype(float))
                wo = _dirs(gb.theta_o[y, x].astype(float), gb.phi_o[y, x].astype(float))
                f = sample.brdf(wi, wo, wl)
                scale = np.cos(ti) * gb.light_scale[li, y, x] * gb.visibility[li, y, x]
                out[y, x] += (f * scale[:, None]) @ weight
    return out


def _box(a: np.ndarray, k: int) -> np.ndarray:
    h, w = a.shape[0] // k, a.shape[1] // k
    return a.reshape(h, k, w, k, *a.shape[2:]).mean(axis=(1, 3))


def reference_gbuffer(pipe, *, supersample: int = GT_SUPERSAMPLE,
                      pixel_fraction: float = GT_PIXEL_FRACTION):
    """The reference G-buffer: the product view's camera at k× resolution, fine mesh."""
    s = pipe.settings
    cam = pipe.camera().resized(s.width * supersample, s.height * supersample)
    deflection = cad.deflection_for(pipe.scene, cam, pixel_fraction)
    mesh = cad.tessellate(pipe.scene, deflection=deflection)
    return cad.raycast(mesh, cam, pipe.lights())


def reference(pipe, *, supersample: int = GT_SUPERSAMPLE, pixel_fraction: float = GT_PIXEL_FRACTION,
              step_nm: float = GT_STEP_NM, materials: dict | None = None, gbuffer=None,
              illuminant: str | None = None) -> Reference:
    """Ground truth of a :class:`app.core.pipeline.Pipeline`'s current view, at its resolution.

    Parameters
    ----------
    pipe : Pipeline (scene, camera, lights, materials per part, illuminants, exposure).
    supersample : k, k × k sub-pixels per pixel (box filter).
    pixel_fraction : chord error of the reference tessellation, in (sub-)pixels.
    step_nm : wavelength step of the spectral integration, nm.
    materials : part name -> virtual sample; default :func:`virtual_sample` of each part's
        material name.
    gbuffer : a :func:`reference_gbuffer` to reuse (same view, same ``supersample``).
    illuminant : override every light group's illuminant (e.g. "FL11").
    """
    t0 = time.perf_counter()
    s = pipe.settings
    gb = gbuffer if gbuffer is not None else reference_gbuffer(
        pipe, supersample=supersample, pixel_fraction=pixel_fraction)
    if gb.hit.shape != (s.height * supersample, s.width * supersample):
        raise ValueError(f"reference G-buffer {gb.hit.shape} is not {supersample}× the view")
    if materials is None:
        materials = {n: virtual_sample(s.material_map.get(n, s.material)) for n in gb.part_names}
    wl = spectral.make_grid(380.0, 780.0, step_nm)
    illum = {g: spectral.illuminant(illuminant or pipe.illuminant_of(g), wl)
             for g in set(gb.light_groups)}
    XYZ = _integrate(gb, materials, illum, wl, s.exposure)
    k = supersample
    return Reference(_box(XYZ, k), _box(gb.hit.astype(float), k),
                     gb.part_id[k // 2::k, k // 2::k], time.perf_counter() - t0)


def white_XYZ(pipe, illuminant: str | None = None) -> np.ndarray:
    """Reference white of the view's key illuminant at the view's exposure (Y = 100·exposure)."""
    wl = spectral.WAVELENGTHS
    spec = illuminant or pipe.settings.illuminant
    w = colorimetry.illuminant_white_XYZ(spectral.illuminant(spec, wl), wl)
    return np.asarray(w, float) * pipe.settings.exposure


def delta_E(XYZ: np.ndarray, ref: Reference, white: np.ndarray, *, interior: bool = True,
            hit: np.ndarray | None = None) -> dict:
    """ΔE00 statistics of an image against a reference.

    ``interior``: only pixels fully covered by the reference (and hit by the product, if
    ``hit`` is given), i.e. no silhouette pixels; otherwise every pixel either covers.
    Returns mean, p95, max, pixel count and the NaN/inf count of ``XYZ``.
    """
    XYZ = np.asarray(XYZ, float)
    bad = ~np.isfinite(XYZ).all(axis=-1)
    mask = ref.coverage >= 1.0 - 1e-9 if interior else ref.coverage > 0
    if hit is not None:
        mask = mask & hit if interior else mask | hit
    d = colorimetry.delta_E00_XYZ(np.where(bad[..., None], 0.0, XYZ)[mask], ref.XYZ[mask], white)
    return {"mean": float(np.mean(d)), "p95": float(np.percentile(d, 95)), "max": float(np.max(d)),
            "pixels": int(mask.sum()), "nonfinite": int(bad.sum())}
