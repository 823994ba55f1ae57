"""Bounce benchmark (issue 12): the cost of one bounce off the booth's floor and walls, and
the variance and bias of the bounce lights' falloff clamp.

    python -m bench.bounce [--size 1280 800] [--passes 4] [--rounds 4] [--study-size 160 100]
                           [--study-passes 64] [--seeds 4]

* cost: the demo in the textile booth (K = 4 groups), warm (mesh, BVH, first pass done),
  wall and CPU time per pass (medians over ``--rounds`` rounds of ``--passes`` passes, the
  configurations taking turns): the floor alone (the preset), with walls, with the bounce,
  with walls and the bounce.
* clamp study: the bounce alone (the bounce lights of each pass, no direct light) of the
  demo in the booth with its D65 tube only, floor + walls, at ``--study-size``: for each
  clamp r_min (a fraction of the floor's edge) the per-pixel noise of a ``--study-passes``
  render (standard deviation over ``--seeds`` seeds of the bounce points), and the bias
  against no clamp (the mean over the seeds, r_min = 0 the reference) on the part's pixels.
Writes bench/results/bounce.json.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import cad
from app.core import booths, stages
from app.core.pipeline import Pipeline

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "resources" / "demo" / "demo_part.step"
RESULTS = ROOT / "bench" / "results" / "bounce.json"
CLAMPS = (0.0, 0.01, 0.02, 0.04)


def booth_pipeline(size, spp: int, **changes) -> Pipeline:
    pipe = Pipeline.from_file(DEMO, size=tuple(size), spp=spp)
    pipe.update(booths.apply_booth(pipe.settings, "textile", pipe.scene.bounds).with_(**changes))
    return pipe


CONFIGS = {"floor": {"bounce": False, "walls": False}, "floor+walls": {"bounce": False, "walls": True},
           "floor+bounce": {"bounce": True, "walls": False},
           "floor+walls+bounce": {"bounce": True, "walls": True}}


def pass_cost(size, passes: int, rounds: int) -> dict:
    """Warm ms per pass (wall clock and process CPU, all threads) of each configuration.

    The configurations take turns, ``passes`` passes each per round (progressive passes of
    one accumulation), so a load that comes and goes shares out between them; medians over
    the ``rounds`` rounds.
    """
    pipes = {name: booth_pipeline(size, 1 + passes * rounds, **changes) for name, changes in CONFIGS.items()}
    wall, cpu = {n: [] for n in pipes}, {n: [] for n in pipes}
    for pipe in pipes.values():
        pipe.render(passes=1)  # tessellation, BVH, pass 0
    for r in range(rounds):
        for name, pipe in pipes.items():
            t0, c0 = time.perf_counter(), time.process_time()
            pipe.render(passes=1 + (r + 1) * passes)
            wall[name].append((time.perf_counter() - t0) * 1e3 / passes)
            cpu[name].append((time.process_time() - c0) * 1e3 / passes)
    out = {}
    for name, pipe in pipes.items():
        gb = pipe.gbuffer()
        frame = pipe.render()
        out[name] = {"wall_ms_per_pass": round(float(np.median(wall[name])), 1),
                     "cpu_ms_per_pass": round(float(np.median(cpu[name])), 1),
                     "lights_per_pass": len(gb.light_groups),
                     "mean_Y": round(float(frame.XYZ[frame.hit][:, 1].mean()), 3)}
    for name, base in (("floor+walls", "floor"), ("floor+bounce", "floor"),
                       ("floor+walls+bounce", "floor+walls")):
        for kind in ("wall", "cpu"):
            a, b = out[name][f"{kind}_ms_per_pass"], out[base][f"{kind}_ms_per_pass"]
            out[name][f"{kind}_vs_{base}"] = f"{a / b - 1:+.0%}"
    return out


def booth_materials(pipe: Pipeline) -> dict:
    """Part name -> material, the floor and walls the pipeline's grey."""
    grey = stages.floor_material(pipe.band_model(), pipe.settings.floor_albedo)
    return {**pipe.materials(), stages.FLOOR: grey, stages.WALL: grey}


def bounce_only(pipe: Pipeline, tracer, refl, r_min: float, passes: int, seed: int) -> np.ndarray:
    """(H, W) Y of the bounce alone: mean over passes of the bounce lights' shading."""
    camera, mats = pipe.camera(), booth_materials(pipe)
    lights, M = pipe.lights(), pipe.relight_matrices()
    total = None
    for p in range(passes):
        direct = stages.pass_lights(lights, p)
        vpls = cad.bounce_lights(tracer, refl, direct, 1, start=p, min_distance_mm=r_min, seed=seed)
        gb = cad.raycast(tracer, camera.jittered(*cad.pixel_jitter(p)), vpls)
        bands = stages.shade(gb, mats, pipe.settings.interpolation)
        Y = sum(np.einsum("hwn,n->hw", b, M[g][1]) for g, b in bands.items())
        total = Y if total is None else total + Y
    return total / passes


def clamp_study(size, passes: int, seeds: int) -> dict:
    pipe = booth_pipeline(size, 1, walls=True, bounce=False)
    d65 = tuple(spec for spec in pipe.settings.lights if spec.group == "D65")
    pipe.update(lights=d65, group_scale={"D65": 1.0})
    gb = pipe.gbuffer()
    part = gb.hit & ~np.isin(gb.part_id, [gb.part_names.index(n) for n in (stages.FLOOR, stages.WALL)])
    tracer = cad.Tracer(pipe.mesh())
    refl = stages.bounce_reflectors(tracer.mesh, pipe.settings.floor_albedo)
    edge = stages.bounce_min_distance(refl) / stages.BOUNCE_MIN_DISTANCE
    images = {c: np.stack([bounce_only(pipe, tracer, refl, c * edge, passes, cad.bounce.BOUNCE_SEED + s)
                           for s in range(seeds)]) for c in CLAMPS}
    ref = images[0.0].mean(axis=0)
    regions = {"part": part, "booth": gb.hit & ~part}  # floor and walls
    rows = []
    for c, stack in images.items():
        mean, sd = stack.mean(axis=0), stack.std(axis=0, ddof=1)
        row = {"r_min_fraction": c, "r_min_mm": round(c * edge, 2)}
        for name, m in regions.items():
            row[name] = {"bounce_Y_mean": round(float(mean[m].mean()), 4),
                         "noise_sd_mean": round(float(sd[m].mean()), 4),
                         "noise_sd_p99": round(float(np.percentile(sd[m], 99)), 4),
                         "noise_sd_max": round(float(sd[m].max()), 4),
                         "bias_vs_unclamped": round(float(mean[m].sum() / ref[m].sum() - 1), 4),
                         "pixels_changed_1pct": int(np.sum(np.abs(mean[m] - ref[m])
                                                           > 0.01 * np.maximum(ref[m], 1e-6)))}
        rows.append(row)
    return {"size": list(size), "passes": passes, "seeds": seeds, "floor_edge_mm": round(edge, 1),
            "pixels": {k: int(m.sum()) for k, m in regions.items()}, "rows": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, nargs=2, default=(1280, 800))
    ap.add_argument("--passes", type=int, default=4)
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--study-size", type=int, nargs=2, default=(160, 100))
    ap.add_argument("--study-passes", type=int, default=64)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--skip-cost", action="store_true")
    ap.add_argument("--skip-study", action="store_true")
    args = ap.parse_args(argv)
    out = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    if not args.skip_cost:
        out["cost"] = {"size": list(args.size), "passes_per_round": args.passes, "rounds": args.rounds,
                       **pass_cost(args.size, args.passes, args.rounds)}
        print(json.dumps(out["cost"], indent=2))
    if not args.skip_study:
        out["clamp_study"] = clamp_study(args.study_size, args.study_passes, args.seeds)
        print(json.dumps(out["clamp_study"], indent=2))
    RESULTS.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
