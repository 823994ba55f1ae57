"""Verify ``--quality auto`` on scenes it was not tuned on (issue 7, §3).

:data:`app.quality.SHARE` and the candidate lists were set looking at the demo scene only.
Here each held-back scene (another part, material and illuminant) gets :func:`app.quality.choose`
at the target, is rendered with the chosen settings and with the defaults, and both are
measured against the ground truth (pixel-centre and box-filtered references).
"""

from __future__ import annotations

from pathlib import Path

from bench.accuracy import ground_truth as gt
from bench.accuracy.knobs import timed

ROOT = Path(__file__).resolve().parents[2]

#: name -> (CAD file, material of every part, illuminant); the demo scene comes first (tuned on)
SCENES = {
    "demo (tuned on)": (None, "red-satin", "D65"),
    "soap box": ("tests/data/cad/ec_soapbox-A.stp", "glossy-plastic", "FL11"),
    "bottle": ("tests/data/cad/bottle.brep", "metal", "A"),
    "screw": ("tests/data/cad/screw.step", "red-satin", "FL11"),
}


def _pipeline(path, material, illuminant, size):
    from app.pipeline import Pipeline
    from bench.accuracy.run import demo_pipeline

    if path is None:
        return demo_pipeline(size, material, illuminant)
    return Pipeline.from_file(ROOT / path, size=size, material=material, illuminant=illuminant)


def _score(pipe, frame, refs) -> dict:
    white = gt.white_XYZ(pipe)
    return {kind: gt.delta_E(frame.XYZ, ref, white, hit=frame.hit)["mean"]
            for kind, ref in refs.items()}


def check_scene(name: str, size, target: float) -> dict:
    from app import quality
    from app.pipeline import Pipeline

    path, material, illuminant = SCENES[name]
    pipe = _pipeline(path, material, illuminant, size)
    refs = {"centre": gt.reference(pipe, supersample=1),
            "box": gt.reference(pipe, supersample=gt.GT_SUPERSAMPLE)}
    choice = quality.choose(pipe, target)
    out = {"material": material, "illuminant": illuminant, "chosen": choice.changes,
           "reasons": choice.reasons, "choose_s": choice.seconds}
    for label, settings in (("default", pipe.settings), ("auto", choice.apply(pipe.settings))):
        p = Pipeline(pipe.scene, settings)
        frame, ms = timed(p.render, repeat=1)
        out[label] = {"render_ms": ms, "triangles": frame.stats["triangles"],
                      "dE_mean": _score(p, frame, refs)}
    return out


def run(size=(320, 240), target: float = 1.0) -> dict:
    results = {}
    for name in SCENES:
        results[name] = check_scene(name, size, target)
        r = results[name]
        a, d = r["auto"]["dE_mean"], r["default"]["dE_mean"]
        print(f"auto {name}: {r['chosen']}, ΔE centre {a['centre']:.2f} "
              f"box {a['box']:.2f} (default {d['box']:.2f}), "
              f"{r['auto']['render_ms']:.0f} ms vs default {r['default']['render_ms']:.0f} ms",
              flush=True)
    return {"target_de": target, "size": list(size), "scenes": results}
