"""Verify ``--quality auto`` on scenes it was not tuned on (issue 7, §3).

:data:`app.core.quality.SHARE` and the candidate lists were set looking at the demo scene only.
Here each held-back scene (another part, material and illuminant) gets :func:`app.core.quality.choose`
at the target, is rendered with the chosen settings and with the defaults, and both are
measured against the ground truth (pixel-centre and box-filtered references, 1 nm).

The wavelength step is covered by smooth (A, D65) and spiky (FL11, FL2) illuminants on
held-back parts: the choice must coarsen the grid only where the ground truth allows it.
The choice is timed cold (a new probe mesh cache) and again with its meshes kept (what the
GUI's next choice on the same scene costs); both must choose the same.
Times (median of :data:`REPEAT`, default and auto alternating): a cold render in a fresh
pipeline (tessellation, ray cast, shading, relight, display) and a relight after a change
(relight + display, building H and G on the chosen grid: those caches cleared).

Run: ``.venv/bin/python -m bench.accuracy.auto_check [--json FILE]`` (also part of
``spectracad bench``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from bench.accuracy import ground_truth as gt

ROOT = Path(__file__).resolve().parents[2]

#: name -> (CAD file, material of every part, illuminant); the demo scene comes first (tuned on)
SCENES = {
    "demo (tuned on)": (None, "red-satin", "D65"),
    "soap box": ("tests/data/cad/ec_soapbox-A.stp", "glossy-plastic", "FL11"),
    "bottle": ("tests/data/cad/bottle.brep", "metal", "A"),
    "screw": ("tests/data/cad/screw.step", "red-satin", "FL11"),
    "soap box, D65": ("tests/data/cad/ec_soapbox-A.stp", "glossy-plastic", "D65"),
    "bottle, FL2": ("tests/data/cad/bottle.brep", "metal", "FL2"),
}


def _pipeline(path, material, illuminant, size):
    from app.core.pipeline import Pipeline
    from bench.accuracy.scenes import demo_pipeline

    if path is None:
        return demo_pipeline(size, material, illuminant)
    return Pipeline.from_file(ROOT / path, size=size, material=material, illuminant=illuminant)


def _score(pipe, frame, refs) -> dict:
    white = gt.white_XYZ(pipe)
    return {kind: gt.delta_E(frame.XYZ, ref, white, hit=frame.hit)["mean"]
            for kind, ref in refs.items()}


REPEAT = 3  # timings: median of this many, default and auto alternating


def relight_ms(pipe) -> float:
    """One relight + display after a change, G rebuilt on the pipeline's grid (ms, median)."""
    pipe.render()
    s, times = pipe.settings, []
    for k in range(REPEAT):
        pipe.memo.clear()  # G and H rebuilt, as the old lru_cache clears did
        pipe.update(s.with_(exposure=s.exposure * (0.5 + 0.1 * k)))  # new relight key, same bands
        t0 = time.perf_counter()
        pipe.render()
        times.append((time.perf_counter() - t0) * 1e3)
    pipe.update(s)
    return float(np.median(times))


def _cold_renders(scene, variants: dict) -> dict:
    """label -> (last frame, median ms of a render in a fresh pipeline), labels alternating."""
    from app.core.pipeline import Pipeline

    times = {label: [] for label in variants}
    frames = {}
    for k in range(REPEAT):
        for label in (list(variants) if k % 2 == 0 else list(variants)[::-1]):
            p = Pipeline(scene, variants[label])
            t0 = time.perf_counter()
            frames[label] = (p, p.render())
            times[label].append((time.perf_counter() - t0) * 1e3)
    return {label: (*frames[label], float(np.median(times[label]))) for label in variants}


def check_scene(name: str, size, target: float) -> dict:
    from app.core import quality

    path, material, illuminant = SCENES[name]
    pipe = _pipeline(path, material, illuminant, size)
    refs = {"centre": gt.reference(pipe, supersample=1),
            "box": gt.reference(pipe, supersample=gt.GT_SUPERSAMPLE)}
    meshes = quality.probe_mesh_cache()  # cold: the scene was never probed
    choice = quality.choose(pipe, target, mesh_cache=meshes)
    again = quality.choose(pipe, target, mesh_cache=meshes)  # as the GUI's next choice: meshes kept
    if (again.changes, again.combined_de) != (choice.changes, choice.combined_de):
        raise AssertionError(f"{name}: a second choice differs: {again.changes} vs {choice.changes}")
    out = {"material": material, "illuminant": illuminant, "chosen": choice.changes,
           "reasons": choice.reasons, "choose_s": choice.seconds, "rechoose_s": again.seconds,
           "probe_tessellations": meshes.stats["tessellations"]}
    variants = {"default": pipe.settings, "auto": choice.apply(pipe.settings)}
    step = choice.changes.get("wavelength_step", pipe.settings.wavelength_step)
    if step != pipe.settings.wavelength_step:  # the step's own share of the error and time
        variants["step only"] = pipe.settings.with_(wavelength_step=step)
    for label, (p, frame, ms) in _cold_renders(pipe.scene, variants).items():
        out[label] = {"render_ms": ms, "relight_ms": relight_ms(p), "triangles": frame.stats["triangles"],
                      "wavelength_step": p.settings.wavelength_step, "dE_mean": _score(p, frame, refs)}
    return out


def run(size=(320, 240), target: float = 1.0) -> dict:
    results = {}
    for name in SCENES:
        results[name] = check_scene(name, size, target)
        r = results[name]
        print(f"auto {name} ({r['illuminant']}): {r['chosen']}, choice {r['choose_s']:.2f} s "
              f"(again, meshes kept: {r['rechoose_s']:.2f} s)", flush=True)
        for label in ("default", "auto", "step only"):
            if label in r:
                v = r[label]
                print(f"  {label:9s} {v['wavelength_step']:4g} nm: ΔE box {v['dE_mean']['box']:.2f} "
                      f"centre {v['dE_mean']['centre']:.2f}; render {v['render_ms']:.0f} ms, "
                      f"relight {v['relight_ms']:.1f} ms", flush=True)
    return {"target_de": target, "size": list(size), "scenes": results}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--target-de", type=float, default=1.0)
    ap.add_argument("--size", default="320x240", help="view size WxH (default %(default)s)")
    args = ap.parse_args(argv)
    size = tuple(int(v) for v in args.size.lower().split("x"))
    results = run(size, args.target_de)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=1, default=float) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
