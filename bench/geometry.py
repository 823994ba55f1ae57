"""Geometry benchmark (issue 2 §7): load, tessellate, BVH, ray casting to the G-buffer.

For the soap box and the handset (cornetta) at 1024×768, iso view, one shadowed
directional light: load and tessellation time (at ``cad.deflection_for``), BVH build,
primary and shadow rays per second, total G-buffer time, and THE ratio

    full G-buffer time (primary + one shadowed light + frames + angles)
    / bare embreex ``run()`` of the same primary rays on one thread,

both measured in the same run, interleaved, best of ``--repeat`` each (the machine is
shared: best-of filters out other people's load). Target: ratio <= 1.5. Also the CPU
time of both (all threads): their ratio is the work the G-buffer adds, independent of
load; the wall ratio approaches cpu_ratio / cores when the cores are free.

Usage: python -m bench.geometry [--repeat 7] [--threads N] [--width 1024 --height 768]
Writes bench/results/geometry.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import cad

ROOT = Path(__file__).resolve().parents[1]

PARTS = {"soapbox": "ec_soapbox-A.stp", "handset": "bug27693_cornetta-step.stp"}
SEARCH = [ROOT.parent / "shared" / "data" / "cad" / "occt", ROOT / "tests" / "data" / "cad"]
RESULTS = ROOT / "bench" / "results" / "geometry.json"
LIGHT = cad.DirectionalLight(direction=(0.3, 0.5, -1.0))
TARGET_RATIO = 1.5


def find(name: str) -> Path:
    for folder in SEARCH:
        if (folder / name).is_file():
            return folder / name
    raise FileNotFoundError(f"{name} not found in {', '.join(map(str, SEARCH))}")


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, (time.perf_counter() - t0) * 1e3


def cpu_timed(fn):
    """Wall ms and CPU ms of all threads of this process (immune to other people's load)."""
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, (time.perf_counter() - t0) * 1e3, (time.process_time() - c0) * 1e3


def bench_part(path: Path, width: int, height: int, repeat: int, threads: int | None) -> dict:
    scene, load_ms = timed(lambda: cad.load(path))
    camera = cad.standard_view(scene.bounds, "iso", width, height)
    deflection = cad.deflection_for(scene, camera)
    mesh, tess_ms = timed(lambda: cad.tessellate(scene, deflection))
    tracer, bvh_ms = timed(lambda: cad.Tracer(mesh))
    cad.raycast(tracer, camera, [LIGHT], threads=threads)  # warm-up: numba cache, page faults
    origins, dirs = camera.ray_rows(0, height, tracer.origin, tracer.scale)
    bare_ms, full_ms, bare_cpu, full_cpu, best = [], [], [], [], None
    for _ in range(repeat):  # interleaved, so both see the same background load
        _, ms, cpu = cpu_timed(lambda: tracer.scene.run(origins, dirs, output=1))
        bare_ms.append(ms)
        bare_cpu.append(cpu)
        gb, ms, cpu = cpu_timed(lambda: cad.raycast(tracer, camera, [LIGHT], threads=threads))
        full_ms.append(ms)
        full_cpu.append(cpu)
        if best is None or ms < best[1]:
            best = (gb.stats, ms)
        del gb  # as a viewer does: the previous G-buffer's memory is reused
    stats, full = best
    n_rays = width * height
    return dict(
        file=str(path.relative_to(path.parents[1])), triangles=mesh.n_triangles,
        deflection_mm=deflection, load_ms=load_ms, tessellate_ms=tess_ms, bvh_build_ms=bvh_ms,
        hit_fraction=stats["n_hits"] / n_rays, n_primary_rays=n_rays,
        n_primary_cast=stats["n_primary_cast"],  # the others cannot hit (cad.coverage)
        n_shadow_rays=stats["n_shadow_rays"], threads=stats["threads"],
        primary_rays_ms=stats["primary_rays_ms"], frames_angles_ms=stats["frames_angles_ms"],
        shadow_rays_ms=stats["shadow_rays_ms"],
        # stage times are summed over worker threads: these are rates per thread
        primary_mrays_s_thread=n_rays / stats["primary_rays_ms"] / 1e3,
        shadow_mrays_s_thread=stats["n_shadow_rays"] / max(stats["shadow_rays_ms"], 1e-9) / 1e3,
        bare_mrays_s=n_rays / min(bare_ms) / 1e3,
        bare_run_1thread_ms=min(bare_ms), gbuffer_ms=full, ratio=full / min(bare_ms),
        bare_cpu_ms=min(bare_cpu), gbuffer_cpu_ms=min(full_cpu),
        cpu_ratio=min(full_cpu) / min(bare_cpu),
        bare_run_all_ms=bare_ms, gbuffer_all_ms=full_ms,
    )


ROWS = [("triangles", "{:,}"), ("deflection_mm", "{:.4f}"), ("load_ms", "{:.0f}"),
        ("tessellate_ms", "{:.0f}"), ("bvh_build_ms", "{:.1f}"), ("hit_fraction", "{:.2f}"),
        ("n_primary_cast", "{:,}"),
        ("primary_rays_ms", "{:.1f}"), ("primary_mrays_s_thread", "{:.1f}"),
        ("bare_mrays_s", "{:.1f}"), ("n_shadow_rays", "{:,}"), ("shadow_rays_ms", "{:.1f}"),
        ("shadow_mrays_s_thread", "{:.1f}"), ("frames_angles_ms", "{:.1f}"),
        ("gbuffer_ms", "{:.1f}"), ("bare_run_1thread_ms", "{:.1f}"), ("ratio", "{:.2f}"),
        ("gbuffer_cpu_ms", "{:.1f}"), ("bare_cpu_ms", "{:.1f}"), ("cpu_ratio", "{:.2f}")]


def table(results: dict) -> str:
    names = list(results)
    lines = [f"{'':24}" + "".join(f"{n:>12}" for n in names)]
    for key, fmt in ROWS:
        lines.append(f"{key:24}" + "".join(f"{fmt.format(results[n][key]):>12}" for n in names))
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--threads", type=int, default=None, help="default: os.cpu_count()")
    ap.add_argument("--width", type=int, default=1024)
    ap.add_argument("--height", type=int, default=768)
    args = ap.parse_args(argv)
    results = {name: bench_part(find(f), args.width, args.height, args.repeat, args.threads)
               for name, f in PARTS.items()}
    print(f"{args.width}×{args.height}, iso view, 1 shadowed directional light, "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    print(table(results))
    worst = max(r["ratio"] for r in results.values())
    verdict = "meets" if worst <= TARGET_RATIO else "MISSES"
    print(f"ratio G-buffer / bare 1-thread run(): worst {worst:.2f} ({verdict} target <= 1.5)")
    print("cpu_ratio: CPU time of all threads over the bare run's; wall ratio >= cpu_ratio / cores,"
          " reached only when the cores are free")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(dict(
        width=args.width, height=args.height, repeat=args.repeat, cpus=os.cpu_count(),
        load_average=os.getloadavg(), python=platform.python_version(),
        light=dict(direction=LIGHT.direction), target_ratio=TARGET_RATIO, parts=results),
        indent=2))
    print(f"wrote {RESULTS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
