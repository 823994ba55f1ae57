"""The terminator sphere (:mod:`bench.accuracy.terminator`) in Mitsuba 3, ``diffuse`` BSDF.

Same mesh (PLY with our vertex normals), camera, light and albedo; Mitsuba's ``direct``
integrator in ``llvm_ad_rgb`` (a grey needs no spectra). Mitsuba's luminance × 100 π / ρ is
the Lambertian's geometric factor cos θi · V on our scale (a white diffuser facing a unit
light is Y = 100), compared with ours (knob on and off) and with the analytic sphere, as
ΔE00 over the interior pixels all three hit and in the terminator band. Mitsuba averages
each pixel over its area (``spp`` samples, box filter), we sample its centre: along the
terminator the two differ by the pixel's share of the clipped cosine ramp.

``python -m bench.accuracy.terminator_mitsuba [--size 320] [--spp 64]`` prints JSON.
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


def scene_dict(ply: Path, camera, spp: int) -> dict:
    return {
        "type": "scene",
        "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0},
        "sensor": {"type": "perspective", "fov": float(camera.fov_deg), "fov_axis": "y",
                   "to_world": _look_at(camera),
                   "film": {"type": "hdrfilm", "width": camera.width, "height": camera.height,
                            "pixel_format": "rgba", "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "shape": {"type": "ply", "filename": str(ply),
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": T.ALBEDO}}},
        "light": {"type": "directional", "direction": list(map(float, T.LIGHT.direction)),
                  "irradiance": {"type": "rgb", "value": 1.0}},
    }


def _look_at(camera):
    mi = mc.mitsuba("llvm_ad_rgb")
    return mi.ScalarTransform4f().look_at(origin=list(map(float, camera.eye)),
                                          target=list(map(float, camera.target)),
                                          up=list(map(float, camera.up)))


def mitsuba_cos(name: str, camera, spp: int) -> tuple[np.ndarray, np.ndarray]:
    """(geometric factor (H, W), alpha (H, W)) of Mitsuba's render of sphere ``name``."""
    mi = mc.mitsuba("llvm_ad_rgb")
    with tempfile.TemporaryDirectory() as tmp:
        ply = Path(tmp) / "sphere.ply"
        mc.write_ply(T.sphere(name), ply)
        img = np.array(mi.render(mi.load_dict(scene_dict(ply, camera, spp))))
    return img[..., :3] @ LUMINANCE * np.pi / T.ALBEDO, img[..., 3]


def _stats(d: np.ndarray, band: np.ndarray) -> dict:
    return {"p95": float(np.percentile(d, 95)), "max": float(d.max()),
            "band_p95": float(np.percentile(d[band], 95)), "band_max": float(d[band].max())}


def compare(name: str, size: int = 320, spp: int = 64) -> dict:
    cam = T.view(size)
    cos_mi, alpha = mitsuba_cos(name, cam, spp)
    hit_a, cos_a = T.analytic_cos(cam)
    flip, overlap = mc.orient(hit_a, alpha)
    if flip:
        cos_mi, alpha = cos_mi[:, ::-1], alpha[:, ::-1]
    ours = {on: cad.raycast(T.sphere(name), cam, [T.LIGHT], terminator=on) for on in (True, False)}
    mask = mc.erode(hit_a & (alpha > 0.999) & ours[True].hit)
    band = np.abs(cos_a[mask]) < T.BAND_COS
    out = {"sphere": name, "triangles": int(ours[True].stats["n_triangles"]), "size": size,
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
    args = ap.parse_args(argv)
    print(json.dumps([compare(n, args.size, args.spp) for n in T.SPHERES], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
