"""Booth benchmark (issue 12): switching a tube of the textile booth, and the memory of K groups.

    python -m bench.booth [--size 1024 768] [--spp 4] [--repeat 15]

* switch: one group on/off or its factor changed, then the frame (update + render), at
  ``--size`` with the four textile groups (K = 4); the ray casts counted over all switches
  must be zero.
* memory: peak RSS of a ``spectracad render --booth textile`` run through the CLI at that
  size (its ``--json`` report).
Writes bench/results/booth.json.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from app.core import booths
from app.core.pipeline import Pipeline

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "resources" / "demo" / "demo_part.step"
RESULTS = ROOT / "bench" / "results" / "booth.json"


def switch_figures(size, spp: int, repeat: int) -> dict:
    pipe = Pipeline.from_file(DEMO, size=tuple(size), spp=spp)
    pipe.update(booths.apply_booth(pipe.settings, "textile", pipe.scene.bounds))
    t0 = time.perf_counter()
    pipe.render()
    first_ms = (time.perf_counter() - t0) * 1e3
    groups = list(booths.BOOTHS["textile"].groups)
    before, times = dict(pipe.counters), []
    for k in range(repeat):
        on = groups[k % len(groups)]
        t0 = time.perf_counter()
        pipe.update(booths.switch_groups(pipe.settings, {g: "on" if g == on else "off" for g in groups}))
        pipe.render()
        times.append((time.perf_counter() - t0) * 1e3)
    return {"groups": len(groups), "first_render_ms": round(first_ms, 1),
            "switch_ms_median": round(float(np.median(times)), 2), "switch_ms_max": round(max(times), 2),
            "raycasts_during_switches": pipe.counters["raycast"] - before["raycast"],
            "relights_during_switches": pipe.counters["relight"] - before["relight"]}


def cli_memory(size, spp: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "run.json"
        cmd = [sys.executable, "-m", "app.cli", "render", str(DEMO), "--booth", "textile", "--spp", str(spp),
               "--width", str(size[0]), "--height", str(size[1]), "--out", str(Path(tmp) / "x.png"),
               "--json", str(report)]
        subprocess.run(cmd, check=True, cwd=ROOT, capture_output=True)
        data = json.loads(report.read_text())
    return {"cli_peak_rss_mb": data["peak_rss_mb"], "cli_total_ms": data["timings_ms"].get("total")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, nargs=2, default=(1024, 768))
    ap.add_argument("--spp", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args(argv)
    results = {"size": list(args.size), "spp": args.spp, **switch_figures(args.size, args.spp, args.repeat),
               **cli_memory(args.size, args.spp)}
    for k, v in results.items():
        print(f"{k:26s} {v}")
    RESULTS.write_text(json.dumps(results, indent=1) + "\n")
    print(f"wrote {RESULTS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
