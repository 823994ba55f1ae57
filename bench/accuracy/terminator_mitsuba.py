"""The terminator sphere (:mod:`bench.accuracy.terminator`) in Mitsuba 3, ``diffuse`` BSDF.

Same mesh (PLY with our vertex normals), camera, light and albedo; Mitsuba's ``direct``
integrator in ``llvm_ad_rgb`` (a grey needs no spectra). Mitsuba's luminance × 100 π / ρ is
the Lambertian's geometric factor cos θi · V on our scale (a white diffuser facing a unit
light is Y = 100), compared with ours (knob on and off) and with the analytic sphere, as
ΔE00 over the interior pixels all three hit and in the terminator band.
``--mitsuba-shape sphere`` (default) renders Mitsuba's analytic ``sphere`` shape (same
radius and centre, exact normals, shadow rays leaving the true surface): the fair
reference. ``mesh`` renders our PLY, whose flat triangles self-shadow Mitsuba's own
terminator (the artefact :mod:`cad.terminator` fixes in ours). Mitsuba averages each
pixel over its area (``spp`` samples, box filter), we sample its centre: along the
terminator the two differ by the pixel's share of the clipped cosine ramp.

``python -m bench.accuracy.terminator_mitsuba [--size 320] [--spp 64] [--mitsuba-shape sphere|mesh]``
prints JSON.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

import cad
from bench.accuracy import mitsuba_compare as mc
from bench.accuracy import terminator as T

#: linear sRGB luminance weights (Mitsuba's RGB variants render linear sRGB)
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
SHAPES = ("sphere", "mesh")


def shape_dict(kind: str, ply: Path | None, bsdf: dict, center=(0.0, 0.0, 0.0),
               radius: float = T.RADIUS) -> dict:
    """Mitsuba shape: the analytic ``sphere`` (centre, radius in mm) or our mesh as ``ply``."""
    if kind == "sphere":
        return {"type": "sphere", "center": list(map(float, center)), "radius": float(radius),
                "bsdf": bsdf}
    if kind == "mesh":
        return {"type": "ply", "filename": str(ply), "bsdf": bsdf}
    raise ValueError(f"mitsuba shape: expected one of {SHAPES}, got {kind!r}")


def scene_dict(ply: Path, camera, spp: int, shape: str = "sphere") -> dict:
    return {
        "type": "scene",
        "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0},
        "sensor": {"type": "perspective", "fov": float(camera.fov_deg), "fov_axis": "y",
                   "to_world": _look_at(camera),
                   "film": {"type": "hdrfilm", "width": camera.width, "height": camera.height,
                            "pixel_format": "rgba", "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "shape": shape_dict(shape, ply, {"type": "diffuse",
                                         "reflectance": {"type": "rgb", "value": T.ALBEDO}}),
        "light": {"type": "directional", "direction": list(map(float, T.LIGHT.direction)),
                  "irradiance": {"type": "rgb", "value": 1.0}},
    }


def _look_at(camera):
    mi = mc.mitsuba("llvm_ad_rgb")
    return mi.ScalarTransform4f().look_at(origin=list(map(float, camera.eye)),
                                          target=list(map(float, camera.target)),
                                          up=list(map(float, camera.up)))


def mitsuba_cos(name: str, camera, spp: int, shape: str = "sphere") -> tuple[np.ndarray, np.ndarray]:
    """(geometric factor (H, W), alpha (H, W)) of Mitsuba's render of sphere ``name``
    (``shape`` "mesh") or of the analytic sphere of radius :data:`T.RADIUS` ("sphere")."""
    mi = mc.mitsuba("llvm_ad_rgb")
    with tempfile.TemporaryDirectory() as tmp:
        ply = Path(tmp) / "sphere.ply"
        mc.write_ply(T.sphere(name), ply)
        img = np.array(mi.render(mi.load_dict(scene_dict(ply, camera, spp, shape))))
    return img[..., :3] @ LUMINANCE * np.pi / T.ALBEDO, img[..., 3]


def _stats(d: np.ndarray, band: np.ndarray) -> dict:
    return {"p95": float(np.percentile(d, 95)), "max": float(d.max()),
            "band_p95": float(np.percentile(d[band], 95)), "band_max": float(d[band].max())}


def compare(name: str, size: int = 320, spp: int = 64, shape: str = "sphere") -> dict:
    cam = T.view(size)
    cos_mi, alpha = mitsuba_cos(name, cam, spp, shape)
    hit_a, cos_a = T.analytic_cos(cam)
    flip, overlap = mc.orient(hit_a, alpha)
    if flip:
        cos_mi, alpha = cos_mi[:, ::-1], alpha[:, ::-1]
    ours = {on: cad.raycast(T.sphere(name), cam, [T.LIGHT], terminator=on) for on in (True, False)}
    mask = mc.erode(hit_a & (alpha > 0.999) & ours[True].hit)
    band = np.abs(cos_a[mask]) < T.BAND_COS
    out = {"sphere": name, "mitsuba_shape": shape,
           "triangles": int(ours[True].stats["n_triangles"]), "size": size,
           "spp": spp, "pixels": int(mask.sum()), "mirrored": flip, "overlap": overlap,
           "mitsuba_vs_analytic": _stats(T.delta_E(cos_mi[mask], cos_a[mask]), band)}
    for on, gb in ours.items():
        key = "ours_on" if on else "ours_off"
        out[f"{key}_vs_mitsuba"] = _stats(T.delta_E(T.ours_cos(gb)[mask], cos_mi[mask]), band)
    return out


def main(argv=None) -> int:
    import argparse
    import json

    ap = argparse.ArgumentParser(description="Terminator sphere: ours vs Mitsuba 3 vs analytic.")
    ap.add_argument("--size", type=int, default=320)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--mitsuba-shape", choices=SHAPES, default="sphere",
                    help="Mitsuba's analytic sphere (the fair reference) or our mesh as PLY")
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    args = ap.parse_args(argv)
    res = [compare(n, args.size, args.spp, args.mitsuba_shape) for n in T.SPHERES]
    text = json.dumps(res, indent=1)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
