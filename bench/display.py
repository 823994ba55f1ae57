"""Benchmark of the display conversion (issue 4 §6; the relight through the pipeline, issue 13).

    python -m bench.display [XYZ.npy] [--profile six-primary] [--size 1000]
    python -m bench.display --relight-only [--repeat 5]

Input: an (H, W, 3) XYZ image (0–100 scale) from a real render, or by default a synthetic
1 MP image: the 24 ColorChecker patches (Ohta) under D65 with smooth shading gradients
(5–100 % of full light) and a specular highlight per patch (a white component of up to
35 %, pushing the brightest pixels past the display white: out-of-gamut handling is timed).

Prints and writes bench/results/display.json: time per method on all pixels (best of
``--repeat`` interleaved rounds), the ratio of the LUT method's time to a plain
XYZ -> sRGB conversion (spectral.colorimetry.XYZ_to_sRGB8) of the same pixels (target
≤ 3), round-trip ΔE00 of the in-gamut pixels per method (targets: exact methods max
≤ 0.01, LUT mean ≤ 0.3), the gamut volume ratio versus sRGB, Pointer coverage and
observer metamerism per method. The spectral
method with per-pixel target spectra is timed on a 0.25 MP crop (the (H, W, 81) spectra of
1 MP alone are 650 MB).

Relight side by side (:func:`relight_side_by_side`, also alone with ``--relight-only``,
written to bench/results/display_relight.json): a real ``Pipeline`` at 1024×768 on the
soap box (red satin), illuminant changes D65 <-> A, best of ``--repeat`` interleaved
rounds of the display stage and the whole relight (``frame.timings``) for sRGB, the
six-primary spectral method (the fused pass of ``spectral.display.fused``: the default) and the
same relight with the display stage as it was (``app.core.stages.display_reference``:
reference solver on (K, 81) spectra, float64 soft proof; its whole relight is the
relight stage plus that display), and the CPU time of the new relights (all threads;
less sensitive to the load than wall time). Targets: new display ≤ 50 ms, new relight ≤ 3× sRGB's;
the new and old drives and previews are compared on the same frame.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

# Single-threaded BLAS: on this shared 2-core machine multi-threaded OpenBLAS makes the
# many small (N, 3) @ (3, k) products ~10x slower under load. Baseline and methods alike.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

from spectral.core.colorimetry import XYZ_to_sRGB8, delta_E00_XYZ, white_normalisation  # noqa: E402
from spectral.core.wavelengths import WAVELENGTHS  # noqa: E402
from spectral.display.gamut import in_gamut  # noqa: E402
from spectral.display.lut import cached_table  # noqa: E402
from spectral.display.methods import DISPLAY_METHODS, XYZ_to_display_signals  # noqa: E402
from spectral.display.metrics import (  # noqa: E402
    colorchecker_reflectances,
    gamut_volume_ratio,
    observer_metamerism,
    pointer_coverage,
)
from spectral.display.profile import DisplayProfile  # noqa: E402
from spectral.display.softproof import signals_to_XYZ  # noqa: E402

TARGETS = {"lut_over_srgb": 3.0, "exact_max_dE": 0.01, "lut_mean_dE": 0.3}
RELIGHT_TARGETS = {"six_display_ms": 50.0, "six_relight_over_srgb": 3.0}
RELIGHT_SIZE = (1024, 768)


def _d65() -> np.ndarray:
    import colour

    sd = colour.SDS_ILLUMINANTS["D65"].copy().align(colour.SpectralShape(380, 780, 5))
    return np.asarray(sd.values, float)


def synthetic_scene(size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(patch index (H, W), shading (H, W), highlight (H, W)) of the ColorChecker scene."""
    y, x = np.mgrid[0:size, 0:size] / size
    row, col = np.minimum((y * 4).astype(int), 3), np.minimum((x * 6).astype(int), 5)
    u, v = x * 6 - col, y * 4 - row  # position inside the patch, [0, 1)
    shading = 0.05 + 0.95 * np.clip(np.cos(1.3 * (u - 0.3)) * np.cos(1.1 * (v - 0.3)), 0, 1) ** 2
    highlight = 0.35 * np.exp(-((u - 0.3) ** 2 + (v - 0.3) ** 2) / 0.004)
    return row * 6 + col, shading, highlight


def scene_XYZ(size: int):
    S = _d65()
    k = white_normalisation(S)
    R = colorchecker_reflectances(WAVELENGTHS)
    idx, shade, hl = synthetic_scene(size)
    from spectral.core.colorimetry import spectra_to_XYZ

    patch_XYZ = spectra_to_XYZ(R * S, k=k)
    white = spectra_to_XYZ(S, k=k)
    XYZ = shade[..., None] * patch_XYZ[idx] + hl[..., None] * white
    return XYZ, (idx, shade, hl, R, S)


def scene_spectra(parts, crop: slice) -> np.ndarray:
    idx, shade, hl, R, S = parts
    return (shade[crop, crop, None] * R[idx[crop, crop]] + hl[crop, crop, None]) * S


def interleaved_times(runs: dict, repeat: int) -> tuple[dict, dict]:
    """Best time of each callable over ``repeat`` rounds, run in turn so that load changes on
    a shared machine hit the baseline and the methods alike (the ratio is what counts)."""
    best, outs = dict.fromkeys(runs, np.inf), {}
    for _ in range(repeat):
        for name, fn in runs.items():
            t0 = time.perf_counter()
            outs[name] = fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return best, outs


def best_time(fn, repeat: int) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("xyz", nargs="?", help="(H, W, 3) XYZ .npy (default: synthetic scene)")
    ap.add_argument("--profile", default="six-primary")
    ap.add_argument("--size", type=int, default=1000, help="synthetic image side (default 1000)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--lut-size", type=int, default=33)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "display.json"))
    ap.add_argument("--relight-only", action="store_true",
                    help="only the pipeline relight side by side (bench/results/display_relight.json)")
    args = ap.parse_args(argv)
    relight = relight_side_by_side(args.repeat)
    write_relight(relight)
    if args.relight_only:
        return 0

    p = DisplayProfile.load(args.profile)
    if args.xyz:
        XYZ, parts = np.load(args.xyz).astype(float), None
    else:
        XYZ, parts = scene_XYZ(args.size)
    flat = XYZ.reshape(-1, 3)
    inside = in_gamut(flat, p)
    res = {
        "profile": p.name,
        "pixels": int(len(flat)),
        "source": args.xyz or "synthetic ColorChecker",
        "in_gamut_share": float(inside.mean()),
        "targets": TARGETS,
        "methods": {},
    }
    t0 = time.perf_counter()
    cached_table(p, args.lut_size, "spectral")
    res["lut_build_s"] = time.perf_counter() - t0
    runs = {"xyz_to_srgb8": lambda: XYZ_to_sRGB8(XYZ)}
    for m in DISPLAY_METHODS:
        runs[m] = lambda m=m: XYZ_to_display_signals(XYZ, p, m, lut_size=args.lut_size)
    times, outs = interleaved_times(runs, args.repeat)
    res["xyz_to_srgb8_s"] = t_srgb = times["xyz_to_srgb8"]
    for m in DISPLAY_METHODS:
        t, s = times[m], outs[m]
        dE = delta_E00_XYZ(flat[inside], signals_to_XYZ(s.reshape(-1, p.n_primaries)[inside], p),
                           p.white)
        res["methods"][m] = {
            "time_s": t, "ms_per_MP": 1e9 * t / len(flat),
            "round_trip_dE00_mean": float(dE.mean()), "round_trip_dE00_max": float(dE.max()),
        }
    res["lut_over_srgb"] = res["methods"]["lut"]["time_s"] / t_srgb
    if parts is not None:
        crop = slice(0, args.size // 2)
        spectra, X = scene_spectra(parts, crop), XYZ[crop, crop]
        t, s = best_time(
            lambda: XYZ_to_display_signals(X, p, "spectral", spectra=spectra), args.repeat
        )
        ok = in_gamut(X, p)
        dE = delta_E00_XYZ(X[ok], signals_to_XYZ(s[ok], p), p.white)
        res["methods"]["spectral+target"] = {
            "time_s": t,
            "pixels": int(X.size // 3),
            "ms_per_MP": 1e9 * t / (X.size // 3),
            "round_trip_dE00_mean": float(dE.mean()),
            "round_trip_dE00_max": float(dE.max()),
        }
    res["gamut_volume_vs_sRGB"] = gamut_volume_ratio(p, "sRGB")
    res["pointer_coverage"] = pointer_coverage(p)
    meta = observer_metamerism(p)
    res["metamerism_in_gamut"] = int(meta["in_gamut"].sum())
    res["metamerism_dE00_mean"] = {
        m: {o: float(v.mean()) for o, v in meta[m].items()} for m in DISPLAY_METHODS
    }
    report(res)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=1) + "\n")
    print(f"\nwritten {args.out}")
    return 0


def relight_side_by_side(repeat: int) -> dict:
    """Display stage and whole relight, sRGB / six-primary old / new (module docstring)."""
    from app.core import stages
    from app.core.pipeline import Pipeline
    from bench.spectral import default_part

    part = default_part()
    pipes = {name: Pipeline.from_file(part, size=RELIGHT_SIZE, material="red-satin")
             for name in ("srgb", "six")}
    pipes["six"].set_display("six-primary", "spectral")
    for p in pipes.values():
        p.render()
    state = {"ill": "D65"}
    best = {k: np.inf for k in ("srgb_display", "srgb_relight", "six_display", "six_relight",
                                "old_display", "old_relight", "srgb_relight_cpu", "six_relight_cpu")}
    frames = {}
    for _ in range(repeat):
        for ill in ("A", "D65"):
            state["ill"] = ill
            for name, p in pipes.items():
                p.set_illuminant(ill)
                c0 = time.process_time()  # CPU time of all threads: less sensitive to load
                f = p.render()
                best[f"{name}_relight_cpu"] = min(best[f"{name}_relight_cpu"],
                                                  (time.process_time() - c0) * 1e3)
                best[f"{name}_display"] = min(best[f"{name}_display"], f.timings["display"])
                best[f"{name}_relight"] = min(best[f"{name}_relight"], f.timings["total"])
                frames[name] = f
            p = pipes["six"]
            bands, hit = p.shaded()
            t0 = time.perf_counter()
            old = stages.display_reference(frames["six"].XYZ_hits, hit, p.display_profile(), "spectral",
                                           spectra=lambda p=p, b=bands, h=hit: p.spectral_samples(h, b))
            old_ms = (time.perf_counter() - t0) * 1e3
            best["old_display"] = min(best["old_display"], old_ms)
            relight_ms = frames["six"].timings["total"] - frames["six"].timings["display"]
            best["old_relight"] = min(best["old_relight"], relight_ms + old_ms)
    new, prof = frames["six"], pipes["six"].display_profile()
    ok = new.hit & ~new.gamut_mask
    back = signals_to_XYZ(new.signals[ok].astype(float), prof)
    back_old = signals_to_XYZ(old.signals[ok].astype(float), prof)
    res = {"part": part.name, "size": list(RELIGHT_SIZE), "hit_pixels": int(new.hit.sum()),
           "illuminant": state["ill"], "repeat": repeat, "load_average": list(os.getloadavg()),
           "targets": RELIGHT_TARGETS, "ms": best,
           "six_relight_over_srgb": best["six_relight"] / best["srgb_relight"],
           "six_relight_over_srgb_cpu": best["six_relight_cpu"] / best["srgb_relight_cpu"],
           "old_relight_over_srgb": best["old_relight"] / best["srgb_relight"],
           "display_speedup": best["old_display"] / best["six_display"],
           "signals_max_abs_diff_new_old": float(np.abs(new.signals - old.signals).max()),
           "srgb_pixels_differing": int((new.srgb != old.srgb).any(-1).sum()),
           "srgb_max_level_diff": int(np.abs(new.srgb.astype(int) - old.srgb).max()),
           "round_trip_dE00_max_new": float(delta_E00_XYZ(back, new.XYZ[ok], prof.white).max()),
           "round_trip_dE00_max_old": float(delta_E00_XYZ(back_old, new.XYZ[ok], prof.white).max()),
           "gamut_mask_equal": bool(np.array_equal(new.gamut_mask, old.gamut_mask))}
    report_relight(res)
    return res


def report_relight(res: dict) -> None:
    ms = res["ms"]
    print(f"relight side by side: {res['part']} {res['size'][0]}×{res['size'][1]}, "
          f"{res['hit_pixels']} hit pixels, best of {res['repeat']} (load {res['load_average'][0]:.1f})")
    print(f"{'':24s} {'display ms':>11s} {'relight ms':>11s}")
    for label, key in (("sRGB", "srgb"), ("six-primary old", "old"), ("six-primary new", "six")):
        print(f"{label:24s} {ms[key + '_display']:11.1f} {ms[key + '_relight']:11.1f}")
    print(f"six-primary relight / sRGB: new {res['six_relight_over_srgb']:.2f}, old "
          f"{res['old_relight_over_srgb']:.2f} (target ≤ {RELIGHT_TARGETS['six_relight_over_srgb']:g}); "
          f"display speed-up {res['display_speedup']:.0f}×")
    print(f"CPU time per relight (all threads): sRGB {ms['srgb_relight_cpu']:.1f} ms, six-primary "
          f"{ms['six_relight_cpu']:.1f} ms, ratio {res['six_relight_over_srgb_cpu']:.2f}")
    print(f"new vs old: signals max |Δ| {res['signals_max_abs_diff_new_old']:.1e}, preview "
          f"{res['srgb_pixels_differing']} pixels differ (max {res['srgb_max_level_diff']} level); round "
          f"trip ΔE00 max new {res['round_trip_dE00_max_new']:.1e}, old {res['round_trip_dE00_max_old']:.1e}")


def write_relight(res: dict) -> None:
    out = ROOT / "bench" / "results" / "display_relight.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1, default=float) + "\n")
    print(f"written {out}")


def report(res: dict) -> None:
    print(
        f"profile {res['profile']}, {res['pixels'] / 1e6:.2f} MP ({res['source']}), "
        f"{100 * res['in_gamut_share']:.1f} % in gamut"
    )
    print(
        f"XYZ -> sRGB8 baseline: {1e3 * res['xyz_to_srgb8_s']:.0f} ms; LUT build "
        f"{1e3 * res['lut_build_s']:.0f} ms (once per profile/size/base)"
    )
    print(f"{'method':18s} {'time ms':>9s} {'ms/MP':>8s} {'ΔE00 mean':>10s} {'ΔE00 max':>10s}")
    for m, r in res["methods"].items():
        print(
            f"{m:18s} {1e3 * r['time_s']:9.0f} {r['ms_per_MP']:8.0f} "
            f"{r['round_trip_dE00_mean']:10.2e} {r['round_trip_dE00_max']:10.2e}"
        )
    print(
        f"LUT / XYZ->sRGB8 time ratio: {res['lut_over_srgb']:.2f} "
        f"(target ≤ {TARGETS['lut_over_srgb']:g})"
    )
    print(
        f"gamut volume vs sRGB: {res['gamut_volume_vs_sRGB']:.3f}; Pointer coverage "
        f"{100 * res['pointer_coverage']:.1f} %"
    )
    obs = list(next(iter(res["metamerism_dE00_mean"].values())))
    print(
        f"metamerism (ColorChecker/D65, {res['metamerism_in_gamut']} in gamut), mean ΔE00: "
        + "; ".join(
            f"{m}: " + ", ".join(f"{o} {v[o]:.3f}" for o in obs[1:])
            for m, v in res["metamerism_dE00_mean"].items()
        )
    )


if __name__ == "__main__":
    sys.exit(main())
