"""Ours versus Mitsuba 3 in a light booth, a grey floor (issue 12): under two area lights
(D65, A) or under an environment (a grey sky with a window).

Benchmark-only dependency (``pip install -e .[bench]``, i.e. ``pip install mitsuba``). The
``llvm_ad_spectral`` variant needs LLVM: ``apt-get install -y libllvm19`` and
``DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1`` (set here when the file
exists; without it :func:`bench.accuracy.mitsuba_compare.mitsuba` falls back to
``scalar_spectral``, much slower). Run ``python -m bench.accuracy.booth_compare``
(``--lighting environment`` for the environment; results
``bench/results/booth_compare[_environment][_accuracy].json``, chart
``docs/bench/booth_compare.png`` with a row per lighting, :mod:`bench.accuracy.booth_chart`).

The scene, the same in both renderers, is :mod:`bench.accuracy.booth_scene` (part, floor,
camera, lighting, radiance scale), one timed render of it in each
:mod:`bench.accuracy.booth_render`; the environment's maps, orientation and spectra are
:mod:`bench.accuracy.booth_environment`. Mitsuba integrates direct light only (``direct``,
one emitter and one BSDF sample per pixel sample, MIS), as we do (no bounce yet); emitters
are hidden from the camera.

Figures per scene: ΔE00 mean/p95/max of ours (``spp_ours`` passes) against Mitsuba
(``spp_ref``), over interior pixels both see (part and floor, and each apart); Mitsuba's own
noise at ``spp_ref`` from a second seed (ΔE between the two seeds / √2); then mean ΔE00
against Mitsuba's reference versus wall time at 1, 2, 4, … spp for both (warm: mesh, BVH and
Mitsuba's kernels kept), the time each first reaches mean ΔE00 ≤ 1, and where one of our
passes spends its time (ray casting versus shading).
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np

import spectral
from bench.accuracy.booth_render import mitsuba_at, ours_at, scene_pair
from bench.accuracy.booth_scene import FLOOR_ALBEDO, SCENES, BoothLighting
from bench.accuracy.mitsuba_compare import MitsubaSample, erode, measured_material, mitsuba, orient
from spectral import colorimetry

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "bench" / "results" / "booth_compare.json"
CHART = ROOT / "docs" / "bench" / "booth_compare.png"
LIGHTINGS = ("booth", "environment")


def make_lighting(name: str, tmp: Path):
    """The lighting ``name`` (:data:`LIGHTINGS`); the environment writes its maps into ``tmp``."""
    if name == "environment":
        from bench.accuracy.booth_environment import EnvironmentLighting

        return EnvironmentLighting.write(tmp)
    if name == "booth":
        return BoothLighting()
    raise ValueError(f"unknown lighting {name!r}; known: {', '.join(LIGHTINGS)}")


# ---------------------------------------------------------------------- renders
def _white() -> np.ndarray:
    return colorimetry.illuminant_white_XYZ(spectral.illuminant("D65", spectral.WAVELENGTHS),
                                            spectral.WAVELENGTHS)


def delta(XYZ_a, XYZ_b, mask) -> np.ndarray:
    """Per-pixel ΔE00 over ``mask`` (reference white: D65 at Y = 100)."""
    return colorimetry.delta_E00_XYZ(np.asarray(XYZ_a, float)[mask], np.asarray(XYZ_b, float)[mask],
                                     _white())


def _stats(d: np.ndarray) -> dict:
    return {"mean": float(d.mean()), "p95": float(np.percentile(d, 95)), "max": float(d.max()),
            "pixels": int(d.size)}


def systematic(d1: float, n1: int, d2: float, n2: int) -> float:
    """The part of a mean ΔE00 against Mitsuba that its noise does not explain: the fit
    ΔE(n) = a + b/√n through references of n1 and n2 samples per pixel, returns a (as
    :func:`bench.accuracy.mitsuba_compare.compare` does)."""
    b = (d1 - d2) / (1 / np.sqrt(n1) - 1 / np.sqrt(n2))
    return float(d2 - b / np.sqrt(n2))


def pass_profile(pipe, passes: int = 8) -> dict:
    """Median ms of one pass split into ray casting (primary + shadow rays) and shading."""
    import cad
    from app.core import stages

    cam, s = pipe.camera(), pipe.settings
    tracer = pipe._tracer_for(pipe._last_mesh)
    ray_ms, shade_ms = [], []
    for p in range(1, passes + 1):
        t0 = time.perf_counter()
        gb = cad.raycast(tracer, cam.jittered(*cad.pixel_jitter(p)), pipe._pass_lights(p))
        t1 = time.perf_counter()
        stages.shade(gb, pipe._shading_materials(gb), s.interpolation)
        ray_ms.append((t1 - t0) * 1e3)
        shade_ms.append((time.perf_counter() - t1) * 1e3)
    return {"raycast_ms": float(np.median(ray_ms)), "shade_ms": float(np.median(shade_ms)),
            "raycast_stats_ms": {k: float(v) for k, v in gb.stats.items() if k.endswith("_ms")}}


def _first_below(curve: list, limit: float = 1.0):
    hit = next((c for c in curve if c["dE00_mean"] <= limit), None)
    return None if hit is None else {"spp": hit["spp"], "ms": hit["ms"]}


def compare_scene(mi, name: str, material: Path, tmp: Path, size, spp_ours: int, spp_ref: int,
                  ladder_ours, ladder_mi, lighting, sampling: str = "auto") -> dict:
    pipe, scene, floor_index = scene_pair(mi, name, material, tmp, size, lighting, sampling)
    mesh = pipe._last_mesh
    seed0, ref_ms = mitsuba_at(mi, scene, spp_ref, seed=0)
    seed1, _ = mitsuba_at(mi, scene, spp_ref, seed=1)
    flip, overlap = orient(pipe.coverage(), seed0[..., 3])
    if flip:
        seed0, seed1 = seed0[:, ::-1], seed1[:, ::-1]
    ref = (seed0 + seed1) / 2.0  # the reference: 2 × spp_ref samples per pixel
    gb = pipe.gbuffer()
    mask = erode(gb.hit & (seed0[..., 3] > 0.999) & (seed1[..., 3] > 0.999))
    # noise of one spp_ref image (ΔE between two seeds / √2) and of the reference (/ 2)
    noise = delta(seed0[..., :3], seed1[..., :3], mask)
    ladder, frame = _ladder(mi, scene, pipe, ref, mask, flip, ladder_ours, ladder_mi)
    on_floor = gb.hit & (gb.part_id == floor_index)
    regions = {"all": mask, "part": mask & ~on_floor, "floor": mask & on_floor}
    d = {k: _stats(delta(frame.XYZ, ref[..., :3], m)) for k, m in regions.items()}
    sys_est = {k: systematic(delta(frame.XYZ, seed0[..., :3], m).mean(), spp_ref,
                             d[k]["mean"], 2 * spp_ref) for k, m in regions.items()}
    ratio_Y = {k: float(np.median(frame.XYZ[m][:, 1] / np.maximum(ref[..., 1][m], 1e-9)))
               for k, m in regions.items()}
    return {"triangles": int(mesh.n_triangles), "size": list(size), "spp_ours": spp_ours,
            "spp_mitsuba_ref": 2 * spp_ref, "mirrored": flip, "mask_overlap": overlap,
            "dE00": d, "mitsuba_noise_dE00": _stats(noise / 2.0),
            "mitsuba_noise_dE00_one_seed": _stats(noise / np.sqrt(2.0)),
            "dE00_mean_systematic": sys_est, "median_Y_ratio_ours_over_mitsuba": ratio_Y,
            "ours_ms": ladder["ours"][-1]["ms"], "mitsuba_ref_ms_per_seed": ref_ms, "ladder": ladder,
            "time_to_dE1": {"ours": _first_below(ladder["ours"]),
                            "mitsuba": _first_below(ladder["mitsuba"])},
            "ours_pass_profile": pass_profile(pipe), "ours_frame_timings_ms": frame.timings}


def _ladder(mi, scene, pipe, ref, mask, flip, ladder_ours, ladder_mi) -> tuple[dict, object]:
    """Mean/p95 ΔE00 against Mitsuba's reference versus warm wall time at each spp, and our
    frame at the last (largest) spp."""
    out, frame = {"ours": [], "mitsuba": []}, None
    for spp in ladder_ours:
        frame, ms = ours_at(pipe, spp)
        d = delta(frame.XYZ, ref[..., :3], mask)
        out["ours"].append({"spp": spp, "ms": ms, "dE00_mean": float(d.mean()),
                            "dE00_p95": float(np.percentile(d, 95))})
    for spp in ladder_mi:
        if spp <= 8:
            mitsuba_at(mi, scene, spp, seed=7)  # any kernel for this spp compiled outside the timing
        img, ms = mitsuba_at(mi, scene, spp, seed=2)
        img = img[:, ::-1] if flip else img
        d = delta(img[..., :3], ref[..., :3], mask)
        out["mitsuba"].append({"spp": spp, "ms": ms, "dE00_mean": float(d.mean()),
                               "dE00_p95": float(np.percentile(d, 95))})
    return out, frame


def compare(size=(320, 240), spp_ours: int = 256, spp_ref: int = 1024, max_mi: int = 1024,
            scenes=tuple(SCENES), ladder: bool = True, lighting: str = "booth",
            sampling: str = "auto") -> dict:
    """Both scenes (see the module docstring) under ``lighting`` (:data:`LIGHTINGS`): ours up
    to ``spp_ours`` (powers of 2, the last is the converged render), Mitsuba's reference two
    seeds × ``spp_ref``, its ladder up to ``max_mi`` on a third seed. ``ladder=False``: ours at
    ``spp_ours`` only, no Mitsuba ladder (an accuracy-only run against a larger reference).
    ``sampling``: our ``quality.sampling`` (auto, light or mis)."""
    import os

    mi = mitsuba()
    ladder_ours = [2 ** k for k in range(int(np.log2(spp_ours)) + 1)]
    ladder_mi = [2 ** k for k in range(int(np.log2(max_mi)) + 1)]
    if not ladder:
        ladder_ours, ladder_mi = [spp_ours], []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        mat = tmp / "mitsuba-roughplastic.h5"
        measured_material(MitsubaSample(mi)).save(mat)
        tab_s = time.perf_counter() - t0
        light = make_lighting(lighting, tmp)
        extra = light.checks(mi, mat, tmp)
        out = {name: compare_scene(mi, name, mat, tmp, size, spp_ours, spp_ref, ladder_ours, ladder_mi,
                                   light, sampling) for name in scenes}
    return {"variant": mi.variant(), "mitsuba": mi.__version__, "cpus": os.cpu_count(),
            "load_average": os.getloadavg(), "tabulate_s": tab_s, **light.describe(),
            "floor_albedo": FLOOR_ALBEDO, "sampling": sampling, **extra, "scenes": out}


def results_path(lighting: str, accuracy_only: bool, sampling: str = "auto") -> Path:
    """bench/results/booth_compare[_environment][_<sampling>][_accuracy].json"""
    tail = (("" if lighting == "booth" else f"_{lighting}") + ("" if sampling == "auto" else f"_{sampling}")
            + ("_accuracy" if accuracy_only else ""))
    return RESULTS.with_name(f"booth_compare{tail}.json")


def main(argv=None) -> int:
    import argparse

    from app.core.settings_fields import LIGHT_SAMPLING

    ap = argparse.ArgumentParser(description="Ours versus Mitsuba 3 in a booth (soap box and "
                                             "demo part, grey floor): two area lights or an "
                                             "environment.")
    ap.add_argument("--lighting", choices=LIGHTINGS, default="booth",
                    help="booth: two area lights D65 + A; environment: a grey sky with a window")
    ap.add_argument("--sampling", choices=list(LIGHT_SAMPLING), default="auto",
                    help="our quality.sampling (default: %(default)s; not auto: its own results file)")
    ap.add_argument("--quick", action="store_true",
                    help="160×120, ours 64 spp, Mitsuba 2 × 256 spp reference")
    ap.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"))
    ap.add_argument("--spp-ours", type=int, default=256, help="power of 2")
    ap.add_argument("--spp-ref", type=int, default=1024, help="per seed (two seeds)")
    ap.add_argument("--max-mitsuba", type=int, default=1024, help="top of Mitsuba's ladder")
    ap.add_argument("--scenes", nargs="+", choices=list(SCENES), default=list(SCENES))
    ap.add_argument("--accuracy-only", action="store_true",
                    help="ours at --spp-ours only, no ladders; writes "
                         "booth_compare[_environment]_accuracy.json")
    ap.add_argument("--no-write", action="store_true", help="print only (no JSON, no chart)")
    args = ap.parse_args(argv)
    if args.quick:
        res = compare((160, 120), 64, 256, 256, tuple(args.scenes), lighting=args.lighting,
                      sampling=args.sampling)
    else:
        res = compare(tuple(args.size), args.spp_ours, args.spp_ref, args.max_mitsuba,
                      tuple(args.scenes), ladder=not args.accuracy_only, lighting=args.lighting,
                      sampling=args.sampling)
    text = json.dumps(res, indent=1, default=_json)
    print(text)
    if not args.no_write:
        results_path(args.lighting, args.accuracy_only, args.sampling).write_text(text + "\n")
    if not (args.no_write or args.accuracy_only):
        from bench.accuracy import booth_chart

        booth_chart.chart(booth_chart.load_results(), CHART)
    return 0


def _json(o):
    return o.tolist() if isinstance(o, np.ndarray) else float(o)


if __name__ == "__main__":
    raise SystemExit(main())
