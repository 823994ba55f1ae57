"""Verify ``--quality auto`` on scenes it was not tuned on (issue 7, §3).

:data:`app.core.quality.SHARE` and the candidate lists were set looking at the demo scene only.
Here each held-back scene (another part, material and illuminant) gets :func:`app.core.quality.choose`
at the target, is rendered with the chosen settings and with the defaults, and both are
measured against the ground truth (pixel-centre and box-filtered references, 1 nm).

The wavelength step is covered by smooth (A, D65) and spiky (FL11, FL2) illuminants on
held-back parts: the choice must coarsen the grid only where the ground truth allows it.
The samples per pixel are covered by those scenes (directional light: the passes anti-alias,
box truth) and by a held-back booth scene (:data:`BOOTH_SCENES`: area light, floor). The
ground truth casts point lights only, so a booth scene is scored against the product itself
converged at the view (every knob at its finest, :data:`BOOTH_REF_PASSES` passes): that
checks the target where the choice claims it (the error auto adds over the converged
render) at the view's resolution rather than the probe's.
The choice is timed cold (a new probe mesh cache) and again with its meshes kept (what the
GUI's next choice on the same scene costs); both must choose the same.
Times (median of :data:`REPEAT`, default and auto alternating): a cold render in a fresh
pipeline (tessellation, ray cast, shading, relight, display) and a relight after a change
(relight + display, building H and G on the chosen grid: those caches cleared).

Run: ``.venv/bin/python -m bench.accuracy.auto_check [--json FILE] [--scene NAME ...]``
(also part of ``spectracad bench``).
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
#: name -> (CAD file, material of every part, booth preset): held back (converged spp set on
#: the demo in the P1 booth); scored against the converged product (see the module docstring)
BOOTH_SCENES = {
    "soap box, P1 booth": ("tests/data/cad/ec_soapbox-A.stp", "glossy-plastic", "iso3664-p1"),
}
#: passes of a booth scene's reference: the probe's converged count (its residual against
#: 1024 passes is ~0.07 mean ΔE00 on the demo; 1024 here would take 4× longer)
BOOTH_REF_PASSES = 256


def _pipeline(name: str, size):
    from app.core import booths
    from app.core.pipeline import Pipeline
    from bench.accuracy.scenes import demo_pipeline

    if name in BOOTH_SCENES:
        path, material, booth = BOOTH_SCENES[name]
        pipe = Pipeline.from_file(ROOT / path, size=size, material=material)
        pipe.update(booths.apply_booth(pipe.settings, booth, pipe.scene.bounds))
        return pipe
    path, material, illuminant = SCENES[name]
    if path is None:
        return demo_pipeline(size, material, illuminant)
    return Pipeline.from_file(ROOT / path, size=size, material=material, illuminant=illuminant)


def converged_reference(pipe, passes: int = BOOTH_REF_PASSES) -> gt.Reference:
    """The product at ``pipe``'s view with every knob at its finest and ``passes`` passes;
    coverage: 1 where any pass hit (``pipe`` not changed)."""
    from app.core import quality
    from app.core.pipeline import Pipeline

    t0 = time.perf_counter()
    p = Pipeline(pipe.scene, pipe.settings.with_(**{**quality.converged(pipe.settings), "spp": passes}))
    frame = p.render()
    return gt.Reference(frame.XYZ.astype(float), frame.hit.astype(float), p.gbuffer().part_id,
                        time.perf_counter() - t0)


def references(name: str, pipe) -> dict:
    """kind -> reference: the ground truth at pixel centres and box-filtered, or for a booth
    scene the converged product."""
    if name in BOOTH_SCENES:
        return {"converged": converged_reference(pipe)}
    return {"centre": gt.reference(pipe, supersample=1),
            "box": gt.reference(pipe, supersample=gt.GT_SUPERSAMPLE)}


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
        # G and H rebuilt, as the old lru_cache clears did; the floor mesh kept (a new one
        # would be a new ray cast and every pass again, not a relight)
        pipe.memo.clear(keep=("floor_mesh",))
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

    pipe = _pipeline(name, size)
    material = pipe.settings.material
    illuminant = " + ".join(sorted({pipe.illuminant_of(g) for spec in quality.lit_sources(pipe.settings)
                                    for g in spec.groups}))
    refs = references(name, pipe)
    meshes = quality.probe_mesh_cache()  # cold: the scene was never probed
    choice = quality.choose(pipe, target, mesh_cache=meshes)
    again = quality.choose(pipe, target, mesh_cache=meshes)  # as the GUI's next choice: meshes kept
    if (again.changes, again.combined_de) != (choice.changes, choice.combined_de):
        raise AssertionError(f"{name}: a second choice differs: {again.changes} vs {choice.changes}")
    out = {"material": material, "illuminant": illuminant, "lights": _lights_label(pipe),
           "references": {k: round(r.seconds, 2) for k, r in refs.items()}, "chosen": choice.changes,
           "reasons": choice.reasons, "choose_s": choice.seconds, "rechoose_s": again.seconds,
           "probe_tessellations": meshes.stats["tessellations"]}
    variants = {"default": pipe.settings, "auto": choice.apply(pipe.settings)}
    step = choice.changes.get("wavelength_step", pipe.settings.wavelength_step)
    if step != pipe.settings.wavelength_step:  # the step's own share of the error and time
        variants["step only"] = pipe.settings.with_(wavelength_step=step)
    for label, (p, frame, ms) in _cold_renders(pipe.scene, variants).items():
        out[label] = {"render_ms": ms, "relight_ms": relight_ms(p), "triangles": frame.stats["triangles"],
                      "wavelength_step": p.settings.wavelength_step, "spp": p.settings.spp,
                      "dE_mean": _score(p, frame, refs)}
    return out


def _lights_label(pipe) -> str:
    from app.core import quality

    return ", ".join(sorted({spec.kind for spec in quality.lit_sources(pipe.settings)}))


def scene_names() -> list[str]:
    return [*SCENES, *BOOTH_SCENES]


def run(size=(320, 240), target: float = 1.0, names=None) -> dict:
    results = {}
    for name in names or scene_names():
        results[name] = check_scene(name, size, target)
        r = results[name]
        print(f"auto {name} ({r['illuminant']}, {r['lights']}): {r['chosen']}, choice "
              f"{r['choose_s']:.2f} s (again, meshes kept: {r['rechoose_s']:.2f} s)", flush=True)
        for label in ("default", "auto", "step only"):
            if label in r:
                v = r[label]
                scores = " ".join(f"{kind} {de:.2f}" for kind, de in v["dE_mean"].items())
                print(f"  {label:9s} {v['wavelength_step']:4g} nm {v['spp']:3d} spp: ΔE {scores}; "
                      f"render {v['render_ms']:.0f} ms, relight {v['relight_ms']:.1f} ms", flush=True)
    return {"target_de": target, "size": list(size), "scenes": results}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--target-de", type=float, default=1.0)
    ap.add_argument("--size", default="320x240", help="view size WxH (default %(default)s)")
    ap.add_argument("--scene", action="append", choices=scene_names(), metavar="NAME",
                    help="only this scene (repeatable): " + "; ".join(scene_names()))
    args = ap.parse_args(argv)
    size = tuple(int(v) for v in args.size.lower().split("x"))
    results = run(size, args.target_de, args.scene)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=1, default=float) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
