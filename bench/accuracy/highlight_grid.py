"""Highlight cores of imported RGL materials: ΔE00 against Mitsuba per import grid (issue 15, §4).

Each shared RGL ``.bsdf`` file is imported on a grid (regular 5°, regular 2.5°, the adaptive
half-vector grid) and looked at as an orthographic sphere under a directional light at
several angles from the view; every lit pixel is one (ωi, ωo) pair. Reference: Mitsuba 3's
``measured`` plugin (``llvm_ad_rgb``/``scalar_rgb``: the RGB-only files need an RGB variant)
evaluated at the same pairs, linear sRGB → XYZ × 100π (a white diffuser facing a unit light
at Y = 100, as ours). Ours: the table's band signals through the default Wiener G under D65
(:func:`spectral.relight_matrix`). The ``floor`` row is the VMSC conversion alone (the exact
tensor value at each pixel converted to bands): what no grid can remove.

Run: ``PYTHONPATH=. python -m bench.accuracy.highlight_grid [--size 160]`` (about 1 min).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

import spectral
from spectral import colorimetry
from spectral.brdf.importers import load_rgl_bsdf
from spectral.brdf.importers.rgb_source import rgb_to_bands_matrix
from spectral.brdf.importers.rgl_warp import RGLBRDF
from spectral.brdf.importers.tensor_file import read_tensor_file

DATA = Path(__file__).resolve().parents[2] / "tests" / "data" / "brdf"
FILES = ("satin_rosaline_rgb.bsdf", "cardboard_rgb.bsdf")
#: pixels whose half vector is this close to the normal (degrees) are the highlight core
CORE_THETA_H_DEG = 5.0
#: light angles from the view direction (degrees)
LIGHT_DEG = (0.0, 20.0, 45.0, 70.0)
LLVM = "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1"
WL = spectral.WAVELENGTHS


def sphere_pairs(size: int, light_deg: float) -> tuple[np.ndarray, ...]:
    """(θi, φi, θo, φo) of the lit, visible pixels of an orthographic unit sphere, (P,) each.

    View along +z; light in the x-z plane at ``light_deg`` from the view. The local frame's
    tangent is the projection of a fixed vector (y) on the tangent plane.
    """
    u = (np.arange(size) + 0.5) / size * 2 - 1
    x, y = np.meshgrid(u, -u)
    inside = x * x + y * y < 1
    n = np.stack([x[inside], y[inside], np.sqrt(1 - x[inside] ** 2 - y[inside] ** 2)], -1)
    a = np.radians(light_deg)
    light, view = np.array([np.sin(a), 0.0, np.cos(a)]), np.array([0.0, 0.0, 1.0])
    t = np.array([0.0, 1.0, 0.0]) - n[:, 1:2] * n
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(n, t)
    lit = n @ light > 1e-3
    local = lambda w: np.stack([t @ w, b @ w, n @ w], -1)[lit]  # noqa: E731
    ti, pi = spectral.brdf.angles.direction_to_angles(local(light))
    to, po = spectral.brdf.angles.direction_to_angles(local(view))
    return ti, pi, to, po


def mitsuba_rgb(path: Path, ti, pi, to, po) -> np.ndarray:
    """Mitsuba's ``measured`` value (f cos θ_light, linear sRGB) at our angle pairs, (P, 3)."""
    if os.path.exists(LLVM):
        os.environ.setdefault("DRJIT_LIBLLVM_PATH", LLVM)
    import drjit as dr
    import mitsuba as mi

    for v in ("llvm_ad_rgb", "scalar_rgb"):
        try:
            mi.set_variant(v)
            break
        except (ImportError, AttributeError, RuntimeError):
            continue
    bsdf = mi.load_dict({"type": "measured", "filename": str(path)})
    d = spectral.brdf.angles.angles_to_direction
    wl, wv = d(ti, pi), d(to, po)
    si = dr.zeros(mi.SurfaceInteraction3f, len(ti))
    si.sh_frame = mi.Frame3f(mi.Normal3f(0.0, 0.0, 1.0))
    si.wi = mi.Vector3f(*(np.ascontiguousarray(wv[:, k]) for k in range(3)))
    v = bsdf.eval(mi.BSDFContext(), si, mi.Vector3f(*(np.ascontiguousarray(wl[:, k])
                                                      for k in range(3))))
    return np.array(v).reshape(3, -1).T.astype(float)


def colour_of_bands(bands) -> np.ndarray:
    """(3, N) band signals -> XYZ under D65 with the default estimator (Wiener, ohta prior)."""
    G = spectral.estimation_matrix("wiener", bands.H, prior="ohta", noise=1e-4,
                                   wavelengths=np.asarray(bands.wavelengths, float))
    return spectral.relight_matrix(G, spectral.illuminant("D65", WL), WL)


def stats(d: np.ndarray, core: np.ndarray) -> dict:
    """ΔE00 mean, p95, max over all pixels, and p95 / max over the highlight core."""
    return {"mean": float(d.mean()), "p95": float(np.percentile(d, 95)), "max": float(d.max()),
            "core_p95": float(np.percentile(d[core], 95)), "core_max": float(d[core].max()),
            "pixels": int(d.size), "core_pixels": int(core.sum())}


def lookup_ns(brdf, pairs, repeat: int = 3) -> float:
    """Best-of-``repeat`` time of one multilinear lookup of every pixel, ns per sample."""
    q = [np.concatenate(a) for a in zip(*pairs, strict=True)]
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        brdf.evaluate(*q)
        best = min(best, time.perf_counter() - t0)
    return best / q[0].size * 1e9


def run(size: int, grids: dict) -> dict:
    bands = spectral.BandModel.default()
    M, T = colour_of_bands(bands), rgb_to_bands_matrix(bands)
    rgb_to_xyz = np.linalg.inv(colorimetry.XYZ_to_RGB_matrix("sRGB")) * 100 * np.pi
    white = colorimetry.illuminant_white_XYZ(spectral.illuminant("D65", WL), WL)
    pairs = [sphere_pairs(size, a) for a in LIGHT_DEG]
    theta_h = np.concatenate([spectral.brdf.angles.angles_to_half_diff(*p)[0] for p in pairs])
    core = theta_h < np.radians(CORE_THETA_H_DEG)
    out = {"size": size, "light_deg": list(LIGHT_DEG), "core_theta_h_deg": CORE_THETA_H_DEG,
           "load_average": os.getloadavg(), "files": {}}
    for name in FILES:
        path = DATA / name
        ref = np.concatenate([mitsuba_rgb(path, *p) for p in pairs]) @ rgb_to_xyz.T
        ours_exact = np.concatenate([RGLBRDF(read_tensor_file(path)).eval(
            spectral.brdf.angles.angles_to_direction(p[2], p[3]),
            spectral.brdf.angles.angles_to_direction(p[0], p[1])) for p in pairs])
        floor = np.maximum(ours_exact @ T.T, 0) @ M.T
        res = {"floor": stats(colorimetry.delta_E00_XYZ(floor, ref, white), core)}
        for label, kwargs in grids.items():
            t0 = time.perf_counter()
            brdf = load_rgl_bsdf(path, bands=bands, **kwargs)
            import_s = time.perf_counter() - t0
            c = np.concatenate([brdf.evaluate(*p).astype(float) for p in pairs])
            d = colorimetry.delta_E00_XYZ(c @ M.T, ref, white)
            res[label] = {**stats(d, core), "cells": int(brdf.grid.size),
                          "grid": brdf.grid.describe(), "import_s": import_s,
                          "lookup_ns_per_sample": lookup_ns(brdf, pairs)}
        out["files"][name] = res
    return out


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=160, help="sphere image side (pixels)")
    ap.add_argument("--grids", default="5,2.5,adaptive",
                    help="comma list: regular steps in degrees and/or 'adaptive'")
    ap.add_argument("--out", help="also write the JSON here (bench/results/highlight_grid.json)")
    args = ap.parse_args(argv)
    grids = {}
    for g in args.grids.split(","):
        grids[g] = {"grid_step_deg": None if g == "adaptive" else float(g)}
    res = run(args.size, grids)
    print(json.dumps(res, indent=1))
    if args.out:
        Path(args.out).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
