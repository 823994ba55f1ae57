"""Cost of reading CAD files in the guarded child (issue 14): in process versus forked child.

For every part of ``tests/data/cad``, the same reader (``cad.load``'s STEP/IGES/BREP
translation, before ``_parts_from``) is timed in this process and through
:func:`cad.guard.run_guarded` (fork, time and memory limit, BREP hand-back), interleaved,
best of ``--repeat`` each (the machine is shared: best-of filters out other people's load).

Usage: python -m bench.cad_guard [--repeat 5]
Writes bench/results/cad_guard.json.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from functools import partial
from pathlib import Path

from cad import step_xcaf
from cad.guard import run_guarded
from cad.load import _read_brep_file, _read_damaged_ok

ROOT = Path(__file__).resolve().parents[1]
READERS = {".step": step_xcaf.read_step, ".stp": step_xcaf.read_step,
           ".igs": step_xcaf.read_iges, ".iges": step_xcaf.read_iges}


def _in_process(path: Path):
    read = READERS.get(path.suffix.lower())
    return _read_brep_file(path) if read is None else _read_damaged_ok(read, path)


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def measure(path: Path, repeat: int) -> dict:
    _in_process(path)  # warm caches, libraries
    inproc, guarded = [], []
    for _ in range(repeat):  # interleaved: load drifts hit both alike
        inproc.append(_best(lambda: _in_process(path), 1))
        guarded.append(_best(partial(run_guarded, _in_process, path), 1))
    a, b = min(inproc), min(guarded)
    return {"in_process_ms": round(a, 1), "guarded_ms": round(b, 1),
            "extra_ms": round(b - a, 1), "extra_percent": round(100 * (b - a) / a, 1),
            "bytes": path.stat().st_size}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args(argv)
    warnings.simplefilter("ignore")
    out = {}
    for path in sorted((ROOT / "tests" / "data" / "cad").iterdir()):
        out[path.name] = r = measure(path, args.repeat)
        print(f"{path.name:36s} {r['bytes']:>9d} B  in process {r['in_process_ms']:7.1f} ms  "
              f"guarded {r['guarded_ms']:7.1f} ms  (+{r['extra_ms']:.1f} ms, "
              f"{r['extra_percent']:+.0f} %)", flush=True)
    (ROOT / "bench" / "results").mkdir(exist_ok=True)
    (ROOT / "bench" / "results" / "cad_guard.json").write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
