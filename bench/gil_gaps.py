"""Longest GIL stall seen by a 5 ms Python ticker while tessellation / BVH build run in a thread.

A Qt GUI thread needs the GIL to run any Python slot; a C++ call that keeps it (BRepMesh
through OCP, embreex's scene build) freezes the event loop for its whole duration. The ticker
thread sleeps 5 ms in a loop; its longest wake-up delay beyond the 5 ms is the stall a GUI
would have seen. Each case runs in a worker thread, like the render service.

    python -m bench.gil_gaps [--repeat 3] [--parts demo soapbox] [--modes thread process]
                                       [--bvh-chunk 1000000000]  (one embree geometry: as before)

Figures are medians of ``--repeat`` runs in one process; ``/proc/loadavg`` is printed.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import threading
import time
from pathlib import Path

import cad
from cad import mesh_worker
from cad.lod import MIN_RELATIVE_DEFLECTION, MeshCache

ROOT = Path(__file__).resolve().parents[1]

PARTS = {
    "demo": ROOT / "resources" / "demo" / "demo_part.step",
    "soapbox": ROOT / "tests" / "data" / "cad" / "ec_soapbox-A.stp",
    "cornetta": ROOT / "tests" / "data" / "cad" / "bug27693_cornetta-step.stp",
}
TICK_S = 0.005


class Ticker:
    """A thread that sleeps TICK_S in a loop and records its longest over-sleep (ms)."""

    def __init__(self):
        self.worst_ms, self._stop = 0.0, threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self._stop.is_set():
            t = time.perf_counter()
            time.sleep(TICK_S)
            self.worst_ms = max(self.worst_ms, (time.perf_counter() - t - TICK_S) * 1e3)

    def __enter__(self):
        self._thread.start()
        time.sleep(0.05)
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def in_thread(fn):
    """Run fn in a worker thread while the ticker runs; (result, wall ms, worst gap ms)."""
    box = {}
    with Ticker() as tick:
        t0 = time.perf_counter()
        worker = threading.Thread(target=lambda: box.setdefault("v", fn()))
        worker.start()
        worker.join()
        wall = (time.perf_counter() - t0) * 1e3
    return box["v"], wall, tick.worst_ms


def case(scene, deflection: float, use_worker: bool) -> dict:
    """Tessellate the whole scene (fresh cache) then build the Tracer, each under the ticker."""
    cache = MeshCache(worker=use_worker)
    mesh, mesh_ms, mesh_gap = in_thread(lambda: cache.get(scene, deflection))
    _, bvh_ms, bvh_gap = in_thread(lambda: cad.Tracer(mesh))
    return dict(triangles=mesh.n_triangles, mesh_ms=mesh_ms, mesh_gap=mesh_gap,
                bvh_ms=bvh_ms, bvh_gap=bvh_gap)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--parts", nargs="+", default=["demo", "soapbox"], choices=sorted(PARTS))
    ap.add_argument("--modes", nargs="+", default=["thread", "process"], choices=["thread", "process"])
    ap.add_argument("--bvh-chunk", type=int, default=None,
                    help="triangles per embree geometry (default cad.raycast.BVH_CHUNK_TRIANGLES)")
    args = ap.parse_args(argv)
    if args.bvh_chunk:
        sys.modules["cad.raycast"].BVH_CHUNK_TRIANGLES = args.bvh_chunk
    print("loadavg", Path("/proc/loadavg").read_text().strip(), " BVH chunk",
          sys.modules["cad.raycast"].BVH_CHUNK_TRIANGLES)
    if "process" in args.modes:
        mesh_worker.shared_worker()  # start-up (imports) is not part of a tessellation
    for name in args.parts:
        for level, rel in (("default", None), ("fine", 8 * MIN_RELATIVE_DEFLECTION)):
            for mode in args.modes:
                rows = []
                for _ in range(args.repeat):
                    scene = cad.load(PARTS[name])  # fresh shapes: no triangulation left over
                    cam = cad.standard_view(scene.bounds, "iso", width=640, height=480)
                    d = cad.deflection_for(scene, cam) if rel is None else rel * scene.size
                    rows.append(case(scene, d, mode == "process"))
                med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
                print(f"{name:8s} {level:7s} {mode:7s} tris {med['triangles']:8.0f}  "
                      f"tessellate {med['mesh_ms']:7.0f} ms (longest gap {med['mesh_gap']:6.1f} ms)  "
                      f"BVH {med['bvh_ms']:6.0f} ms (longest gap {med['bvh_gap']:6.1f} ms)")
    mesh_worker.shutdown()


if __name__ == "__main__":
    main()
