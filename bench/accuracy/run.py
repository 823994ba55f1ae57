"""Run the speed/accuracy bench: references, every knob, charts and results.json.

``spectracad bench [--quick]`` calls :func:`main`; it also runs as
``.venv/bin/python -m bench.accuracy.run --quick`` from the repository root.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from bench.accuracy import ground_truth as gt
from bench.accuracy import knobs_geometry  # noqa: F401  (registers its knobs)
from bench.accuracy.charts import pareto_front, plot_knob
from bench.accuracy.knobs import KNOBS, Context, timed
from bench.accuracy.scenes import demo_pipeline

QUICK_SIZE = (320, 240)
FULL_SIZE = (640, 480)


def machine_info() -> dict:
    import numpy
    import scipy

    info = {"platform": platform.platform(), "python": platform.python_version(),
            "cpu_count": os.cpu_count(), "load_average": os.getloadavg(),
            "numpy": numpy.__version__, "scipy": scipy.__version__}
    try:
        import colour
        info["colour"] = colour.__version__
    except ImportError:
        pass
    return info


def default_vs_truth(ctx: Context) -> dict:
    """Our default render (cold) versus the ground truth, interior pixels and all pixels."""
    from bench.accuracy.knobs_geometry import _fresh

    frame, ms = timed(_fresh(ctx).render, repeat=1)
    inner = ctx.score(frame.XYZ, hit=frame.hit, kind="box")
    return {"mean": inner["mean"], "p95": inner["p95"], "max": inner["max"],
            "pixels": inner["pixels"], "what": "interior pixels vs the box-filtered truth",
            "all_pixels": ctx.score(frame.XYZ, hit=frame.hit, interior=False, kind="box"),
            "vs_pixel_centre_truth": ctx.score(frame.XYZ, hit=frame.hit),
            "render_ms": ms, "timings_ms": frame.timings,
            "reference_s": ctx.reference(kind="box").seconds}


def build_context(size, quick: bool, supersample: int) -> Context:
    pipe = demo_pipeline(size)
    pipe.render()
    gbs = {"box": gt.reference_gbuffer(pipe, supersample=supersample),
           "centre": gt.reference_gbuffer(pipe, supersample=1)}
    return Context(pipe, gbs, supersample, quick)


def stability(out_dir: Path) -> list[dict]:
    """The stability table of tests/app/test_stability.py, run here and written as markdown."""
    import importlib.util

    path = Path(__file__).resolve().parents[2] / "tests" / "app" / "test_stability.py"
    spec = importlib.util.spec_from_file_location("_stability_table", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    rows = module.table()
    (out_dir / "stability.md").write_text("# Stability table\n\n" + module.table_markdown(rows))
    return [{**r.__dict__, "passed": r.passed} for r in rows]


def run(out_dir: Path, quick: bool = True, only: list[str] | None = None,
        with_mitsuba: bool = False) -> dict:
    unknown = set(only or ()) - set(KNOBS) - {"auto", "stability"}
    if unknown:
        raise ValueError(f"unknown bench parts {sorted(unknown)}; known: "
                         f"{', '.join([*KNOBS, 'auto', 'stability'])}")
    t0 = time.perf_counter()
    size = QUICK_SIZE if quick else FULL_SIZE
    ctx = build_context(size, quick, gt.GT_SUPERSAMPLE)
    results = {"machine": machine_info(), "quick": quick, "size": list(size),
               "reference": {"supersample": ctx.supersample, "step_nm": gt.GT_STEP_NM,
                             "pixel_fraction": gt.GT_PIXEL_FRACTION,
                             "shared_code": gt.__doc__.split("Code shared")[1].strip()},
               "default_vs_truth": default_vs_truth(ctx), "knobs": {}}
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, (fn, title, xlabel) in KNOBS.items():
        if only and name not in only:
            continue
        k0 = time.perf_counter()
        points = fn(ctx)
        front = pareto_front(points)
        plot_knob(points, front, title, xlabel, out_dir / f"{name}.png")
        results["knobs"][name] = {"title": title, "x": xlabel,
                                  "points": [p.to_dict() for p in points],
                                  "pareto": [points[i].label for i in front],
                                  "seconds": time.perf_counter() - k0}
        print(f"{name}: {len(points)} settings, {time.perf_counter() - k0:.1f} s", flush=True)
    if not only or "auto" in only:
        from bench.accuracy import auto_check

        results["auto"] = auto_check.run(size)
    if with_mitsuba:
        from bench.accuracy import mitsuba_compare

        results["mitsuba"] = mitsuba_compare.compare((1024, 768))
        m = results["mitsuba"]
        print(f"mitsuba ({m['variant']}): ΔE00 mean {m['dE00_mean']:.2f} at {m['spp_quality']} spp "
              f"(systematic {m['dE00_systematic']:.2f}), frame ratio {m['frame_ratio']:.2f}, "
              f"relight ratio {m['relight_ratio']:.3f}", flush=True)
    if not only or "stability" in only:
        results["stability"] = stability(out_dir)
    results["seconds"] = time.perf_counter() - t0
    path = out_dir / "results.json"
    if only and path.is_file():  # a partial run updates its parts of the last full run
        previous = json.loads(path.read_text())
        knobs = {**previous.get("knobs", {}), **results.pop("knobs")}
        results = {**previous, **results, "knobs": knobs, "partial_update": sorted(only)}
    path.write_text(json.dumps(results, indent=1, default=_json) + "\n")
    return results


def _json(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="docs/bench")
    ap.add_argument("--only", nargs="*", help=f"knobs: {', '.join(KNOBS)}")
    ap.add_argument("--mitsuba", action="store_true", help="also compare with Mitsuba 3")
    args = ap.parse_args(argv)
    res = run(Path(args.out), args.quick, args.only, args.mitsuba)
    d = res["default_vs_truth"]
    print(f"default vs ground truth: ΔE00 mean {d['mean']:.3f}, p95 {d['p95']:.3f} "
          f"({res['size'][0]}×{res['size'][1]}); total {res['seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
