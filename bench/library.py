"""Benchmark of the material library (issue 13): cards and the CAD colour first assignment.

    python -m bench.library [--size 48]

Prints and writes bench/results/library.json: per library material the time of its card
(entry with the lobe estimate, plus the swatch: sphere and patch through our stages) the
first time (the material read from its file) and again under another illuminant (the
material already loaded), and the time of :func:`app.core.cad_materials.first_choices` on
the AS1 assembly (tests/data) with a fresh library (every patch rendered) and again (cached).
These run in the library's own thread and in the render worker, never on the GUI thread.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cad
from app.core.cad_materials import first_choices
from app.core.material_library import MaterialLibrary
from app.core.swatches import SwatchSpec

REPO = Path(__file__).resolve().parents[1]
AS1 = REPO / "tests" / "data" / "cad" / "as1-oc-214-mat.stp"
OUT = REPO / "bench" / "results" / "library.json"


def _timed(fn) -> tuple[object, float]:
    t0 = time.perf_counter()
    result = fn()
    return result, (time.perf_counter() - t0) * 1e3


def cards(size: int) -> dict:
    """Card times (ms) per material: first (read + lobe + swatch), then a relit swatch only."""
    lib = MaterialLibrary()
    lib.swatch("matte-paint", SwatchSpec(size=4))  # compiled kernels warm: not a material's cost
    out = {}
    for name in lib.names():
        (entry, _), first = _timed(lambda n=name: lib.card(n, SwatchSpec(size=size)))
        _, relit = _timed(lambda n=name: lib.card(n, SwatchSpec(illuminant="A", size=size)))
        out[name] = {"first_ms": round(first, 1), "relit_ms": round(relit, 1), "info": entry.info()}
    return out


def assignment() -> dict:
    scene = cad.load(AS1)
    lib = MaterialLibrary()
    choices, cold = _timed(lambda: first_choices(scene.parts, lib))
    _, warm = _timed(lambda: first_choices(scene.parts, lib))
    return {"parts": len(scene.parts), "cold_ms": round(cold, 1), "cached_ms": round(warm, 1),
            "lines": [c.line() for c in choices[:4]]}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=48, help="swatch size in pixels (the dock's icons: 48)")
    args = p.parse_args(argv)
    result = {"size": args.size, "cards": cards(args.size), "as1_first_choices": assignment()}
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=1, ensure_ascii=False) + "\n")
    print(json.dumps(result, indent=1, ensure_ascii=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
