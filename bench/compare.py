"""Benchmark of compare mode (issue 13): the time of one comparison after the view's render.

    python -m bench.compare [--size 640 480] [--repeat 3]

A real ``Pipeline`` on the demo part (red satin, D65) renders the view once; then, for side B
with another illuminant, another material and another display profile,
:func:`app.core.compare.render_sides` runs ``--repeat`` times (side A equals the view: its
stages come from the view's cache). Prints and writes bench/results/compare.json: the
median time per override (ms) and the comparison's statistics (ΔE00 mean, p95, max, pixels).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

OVERRIDES = {"illuminant": {"illuminant": "A"}, "material": {"material": "metal"},
             "display": {"display": "P3"}}
RESULTS = Path(__file__).resolve().parent / "results" / "compare.json"


def run(size=(640, 480), repeat: int = 3) -> dict:
    from app.core import compare
    from app.core.pipeline import Pipeline
    from app.core.settings import RenderSettings
    from app.demo import demo_part

    base = RenderSettings(part=str(demo_part()), width=size[0], height=size[1], material="red-satin",
                          illuminant="D65")
    pipe = Pipeline.from_settings(base)
    pipe.render()
    out = {"size": list(size), "repeat": repeat, "cases": {}}
    for name, b in OVERRIDES.items():
        sides = compare.Sides(b=b).settings(base)
        times = []
        for _ in range(repeat):
            t = time.perf_counter()
            cmp = compare.render_sides(pipe, *sides)
            times.append((time.perf_counter() - t) * 1e3)
        out["cases"][name] = {"override": b, "median_ms": round(statistics.median(times), 1),
                              "stats": cmp.stats, "basis": cmp.basis}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, nargs=2, default=(640, 480))
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    result = run(tuple(args.size), args.repeat)
    for name, case in result["cases"].items():
        st = case["stats"]
        print(f"{name:10s} {case['median_ms']:7.1f} ms  ΔE00 mean {st['mean']:.2f} p95 {st['p95']:.2f} "
              f"max {st['max']:.2f} over {st['pixels']} px ({case['basis']})")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
