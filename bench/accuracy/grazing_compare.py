"""Terminator and grazing light on a sphere (issue 15.3): ours against an analytic Lambertian
answer and against Mitsuba 3 (``diffuse``; ``measured`` with an RGL file, RGB variant).

The scene: a sphere (r = 10 mm, a cadquery BRep), a camera on −y, one directional light
45° off the camera, so the terminator crosses the visible disk. Three comparisons:

- ``lambert-analytic``: matte-paint (the bundled Lambertian table) against
  :func:`bench.accuracy.ground_truth.reference` (its analytic model at 1 nm, fine mesh);
- ``lambert-mitsuba``: the same against Mitsuba ``diffuse`` with the paint's spectral
  reflectance (spectral variant, our mesh as PLY with its vertex normals);
- ``rgl-mitsuba``: the RGL satin imported (``load_rgl_bsdf``) against Mitsuba ``measured``
  on the same ``.bsdf`` (``llvm_ad_rgb``, white light: D65 under sRGB).

ΔE00 statistics over all pixels both hit (eroded) and in the terminator bands of our
G-buffer: cos θi < 0.02 and 0.02–0.05 (lit side of the shading normal), each also without
the pixels our shadow ray self-shadows (the terminator problem, not the table's), plus the
mean Y there. ``--rgl-theta-max 85`` imports the RGL file with the old cut (then the evaluation
extends it). ``--mitsuba-shape sphere`` (default) gives Mitsuba its analytic ``sphere``
shape (the mesh's centre and radius, exact normals, shadow rays leaving the true surface),
the fair reference at the terminator; ``mesh`` gives it our mesh as PLY, whose flat
triangles self-shadow Mitsuba's terminator as ours did before :mod:`cad.terminator`. With
the sphere, ``lambert-mitsuba`` also reports ``mitsuba-vs-analytic`` (Mitsuba ``diffuse``
against the analytic answer: the reference checked first). ``--ours-spp N`` renders ours
with N jittered passes (the product's box filter, ``quality.spp``) instead of the pixel
centre: Mitsuba and the analytic reference average each pixel's area, and where the
radiance steps (the satin is bright up to the terminator, black past it) a centre sample
differs from the area mean by up to the step. ``--ours-pixel-fraction`` sets our
tessellation's chord error (px; the product's default 0.5): at the terminator the shading
normal interpolated on the coarser mesh is a few thousandths off in cos θi, which the
near-black lightness there magnifies. Run on the main branch (its
importer has no cut argument) for the figures before issue 15.3.
Mitsuba: ``export DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

import cad
import spectral
from bench.accuracy import ground_truth, mitsuba_compare
from spectral import colorimetry

RADIUS = 10.0
RGL = Path(__file__).resolve().parents[2] / "tests" / "data" / "brdf" / "satin_rosaline_rgb.bsdf"
#: light travel direction: from +x, −y (45° off the camera on −y)
LIGHT = (-1.0, 1.0, 0.0)
BANDS = {"cos<0.02": (0.0, 0.02), "0.02-0.05": (0.02, 0.05)}
WL = spectral.WAVELENGTHS
SHAPES = ("sphere", "mesh")


def sphere_step(tmp: Path) -> Path:
    import cadquery as cq

    path = tmp / "sphere.step"
    cq.exporters.export(cq.Workplane("XY").sphere(RADIUS), str(path))
    return path


def pipeline(step: Path, material: str, size, spp: int = 1, pixel_fraction: float | None = None):
    from app.core.pipeline import Pipeline

    kw = {} if pixel_fraction is None else {"pixel_fraction": pixel_fraction}
    pipe = Pipeline.from_file(step, size=size, material=material, illuminant="D65", spp=spp, **kw)
    pipe.set_camera(cad.Camera(eye=(0.0, -80.0, 0.0), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0),
                               fov_deg=18.0, width=size[0], height=size[1]))
    pipe.set_lights([cad.DirectionalLight(direction=LIGHT)])
    return pipe


def stats(d: np.ndarray, Y: np.ndarray, Y_ref: np.ndarray, masks: dict) -> dict:
    """ΔE00 mean/p95/max and mean Y (ours, reference) per pixel set."""
    out = {}
    for name, m in masks.items():
        if not m.any():
            out[name] = {"pixels": 0}
            continue
        out[name] = {"pixels": int(m.sum()), "dE00_mean": float(d[m].mean()),
                     "dE00_p95": float(np.percentile(d[m], 95)), "dE00_max": float(d[m].max()),
                     "Y_ours": float(Y[m].mean()), "Y_ref": float(Y_ref[m].mean())}
    return out


def band_masks(pipe, mask: np.ndarray) -> dict:
    """All compared pixels and the terminator bands of our G-buffer (cos θi of light 0)."""
    gb = pipe.gbuffer()
    cos_i = np.cos(gb.theta_i[0].astype(float))
    lit = gb.visibility[0] > 0
    masks = {"all": mask}
    for name, (lo, hi) in BANDS.items():
        masks[name] = mask & (cos_i > lo) & (cos_i < hi)
        # the table's share: pixels our shadow ray reaches (self-shadowing is the terminator's)
        masks[name + " unshadowed"] = masks[name] & lit
    return masks


def compare_xyz(pipe, XYZ, XYZ_ref, mask) -> dict:
    """Statistics of ΔE00 between ``XYZ`` and ``XYZ_ref`` ((H, W, 3), our scale) over ``mask``."""
    white = colorimetry.illuminant_white_XYZ(spectral.illuminant("D65", WL), WL)
    d = np.zeros(mask.shape)
    d[mask] = colorimetry.delta_E00_XYZ(np.asarray(XYZ, float)[mask], XYZ_ref[mask], white)
    return stats(d, XYZ[..., 1], XYZ_ref[..., 1], band_masks(pipe, mask))


def lambert_analytic(step: Path, size, ours: dict) -> dict:
    pipe = pipeline(step, "matte-paint", size, **ours)
    frame = pipe.render()
    ref = ground_truth.reference(pipe)
    mask = frame.hit & (ref.coverage >= 1.0 - 1e-9)
    return compare_xyz(pipe, frame.XYZ, ref.XYZ, mask)


def mitsuba_shape(kind: str, mesh, ply: Path, bsdf: dict) -> dict:
    """Mitsuba's analytic ``sphere`` through the mesh's vertices (centre: bounding-box
    middle, radius: largest distance, mm; the tessellation's vertices lie on the BRep
    sphere) or the mesh itself as ``ply``."""
    if kind == "mesh":
        mitsuba_compare.write_ply(mesh, ply)
        return {"type": "ply", "filename": str(ply), "bsdf": bsdf}
    if kind != "sphere":
        raise ValueError(f"mitsuba shape: expected one of {SHAPES}, got {kind!r}")
    v = np.asarray(mesh.vertices, float)
    centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
    radius = float(np.linalg.norm(v - centre, axis=1).max())
    return {"type": "sphere", "center": centre.tolist(), "radius": radius, "bsdf": bsdf}


def _mitsuba_scene(mi, shape: dict, camera, spp: int, rgb: bool) -> dict:
    S = spectral.illuminant("D65", WL)
    return {
        "type": "scene",
        "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0},
        "sensor": mitsuba_compare.sensor_dict(mi, camera, spp, "rgba" if rgb else "xyza"),
        "shape": shape,
        "light": {"type": "directional", "direction": list(LIGHT),
                  "irradiance": 1.0 if rgb else mitsuba_compare.spectrum_dict(S)},
    }


def _mitsuba_XYZ(img: np.ndarray, rgb: bool) -> np.ndarray:
    if not rgb:
        return img[..., :3] * mitsuba_compare.mitsuba_scale()
    import colour

    # linear sRGB radiance of a unit white irradiance: a white diffuser gives 1/π -> Y = 100
    return colour.RGB_to_XYZ(img[..., :3], "sRGB", apply_cctf_decoding=False) * 100.0 * np.pi


def against_mitsuba(step: Path, tmp: Path, material: str, bsdf: dict, variant: str, size,
                    spp: int, shape: str = "sphere", analytic: bool = False,
                    ours: dict | None = None) -> dict:
    """Ours against Mitsuba on ``shape``; ``analytic``: also Mitsuba against the analytic
    Lambertian answer (``mitsuba-vs-analytic``, same pixels plus the reference's full cover)."""
    pipe = pipeline(step, material, size, **(ours or {}))
    frame = pipe.render()
    mi = mitsuba_compare.mitsuba(variant)
    rgb = "rgb" in variant
    scene = _mitsuba_scene(mi, mitsuba_shape(shape, pipe._last_mesh, tmp / "sphere.ply", bsdf),
                           pipe.camera(), spp, rgb)
    img = np.array(mi.render(mi.load_dict(scene)))
    flip, _ = mitsuba_compare.orient(frame.hit, img[..., 3])
    img = img[:, ::-1] if flip else img
    mask = mitsuba_compare.erode(frame.hit & (img[..., 3] > 0.999))
    XYZ_mi = _mitsuba_XYZ(img, rgb)
    out = compare_xyz(pipe, frame.XYZ, XYZ_mi, mask)
    out["mitsuba_shape"] = shape
    if analytic:
        ref = ground_truth.reference(pipe)
        both = mask & (ref.coverage >= 1.0 - 1e-9)
        out["mitsuba-vs-analytic"] = compare_xyz(pipe, XYZ_mi, ref.XYZ, both)
    return out


def rgl_material(tmp: Path, theta_max: float | None) -> str:
    from spectral.brdf.importers import load_rgl_bsdf

    kw = {} if theta_max is None else {"theta_max_deg": theta_max}
    brdf = load_rgl_bsdf(RGL, grid_step_deg=5.0, **kw)
    path = tmp / "rgl-satin.h5"
    brdf.save(path)
    return str(path)


def run(size=(320, 240), spp: int = 64, rgl_theta_max: float | None = None,
        only=("lambert-analytic", "lambert-mitsuba", "rgl-mitsuba"), shape: str = "sphere",
        ours_spp: int = 1, ours_pixel_fraction: float | None = None) -> dict:
    from resources.materials.make_materials import matte_paint_reflectance

    out = {"size": list(size), "spp": spp, "rgl_theta_max": rgl_theta_max, "mitsuba_shape": shape,
           "ours_spp": ours_spp, "ours_pixel_fraction": ours_pixel_fraction}
    ours = {"spp": ours_spp, "pixel_fraction": ours_pixel_fraction}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        step = sphere_step(tmp)
        if "lambert-analytic" in only:
            out["lambert-analytic"] = lambert_analytic(step, size, ours)
        if "lambert-mitsuba" in only:
            bsdf = {"type": "diffuse",
                    "reflectance": mitsuba_compare.spectrum_dict(matte_paint_reflectance(WL))}
            out["lambert-mitsuba"] = against_mitsuba(step, tmp, "matte-paint", bsdf,
                                                     "llvm_ad_spectral", size, spp, shape,
                                                     analytic=shape == "sphere", ours=ours)
        if "rgl-mitsuba" in only:
            out["rgl-mitsuba"] = against_mitsuba(
                step, tmp, rgl_material(tmp, rgl_theta_max),
                {"type": "measured", "filename": str(RGL)}, "llvm_ad_rgb", size, spp, shape,
                ours=ours)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, nargs=2, default=(320, 240))
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--rgl-theta-max", type=float, default=None,
                    help="cut the RGL import at this θ (deg); default: the importer's (90)")
    ap.add_argument("--only", nargs="*", default=("lambert-analytic", "lambert-mitsuba",
                                                  "rgl-mitsuba"))
    ap.add_argument("--mitsuba-shape", choices=SHAPES, default="sphere",
                    help="Mitsuba's analytic sphere (the fair reference) or our mesh as PLY")
    ap.add_argument("--ours-spp", type=int, default=1,
                    help="our passes per pixel (jittered, box filter); 1: the pixel centre")
    ap.add_argument("--ours-pixel-fraction", type=float, default=None,
                    help="our tessellation chord error, px; default: the product's")
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    args = ap.parse_args(argv)
    res = run(tuple(args.size), args.spp, args.rgl_theta_max, tuple(args.only), args.mitsuba_shape,
              args.ours_spp, args.ours_pixel_fraction)
    text = json.dumps(res, indent=1)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
