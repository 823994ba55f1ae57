"""Run hostile inputs through the command line and count the outcomes (docs/reliability.md).

Every case runs ``spectracad`` in a fresh process with a time limit and is classed as:

* ``ok``: exit 0 and, where an image was written, every value finite;
* ``clean``: exit 2 with exactly one ``error:`` line and no traceback (the promise);
* ``traceback``, ``crash`` (killed by a signal), ``hang`` (over the time limit), ``nan``
  (exit 0 but a non-finite value in the output): the failures, all expected to be 0.

Usage::

    python -m tools.fuzz.campaign tests/data/fuzz            # the kept corpus
    python -m tools.fuzz.campaign tests/data/fuzz --minutes 10 --seed 1   # + random mutations
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "resources" / "demo" / "demo_part.step"
SIZE = ["--width", "40", "--height", "30"]
TIMEOUT_S = 180.0
FAILURES = ("traceback", "crash", "hang", "nan")


def commands(case: Path, out: Path) -> list[list[str]]:
    """The CLI invocations that read ``case`` (by its category prefix)."""
    kind = case.name.split("_", 1)[0]
    render = ["render", "--out", str(out.with_suffix(".png")), "--spectral-out", str(out)]
    if kind == "material":
        return [["info", str(case)], [*render, *SIZE, str(DEMO), "--material", str(case)]]
    if kind == "illuminant":
        return [[*render, *SIZE, str(DEMO), "--illuminant", str(case)]]
    if kind == "settings":  # the file's own image size
        return [[*render, "--settings", str(case)]]
    if kind in ("step", "iges"):
        return [[*render, *SIZE, str(case)]]
    if kind == "environment":
        return [[*render, *SIZE, str(DEMO), "--environment", str(case)]]
    if kind == "display":
        return [[*render, *SIZE, str(DEMO), "--display", str(case)]]
    raise ValueError(f"{case.name}: unknown category {kind!r}")


def classify(proc: subprocess.CompletedProcess | None, out: Path) -> str:
    if proc is None:
        return "hang"
    if proc.returncode < 0:
        return "crash"
    err = proc.stderr
    if "Traceback" in err or proc.returncode not in (0, 2):
        return "traceback"
    if proc.returncode == 2:
        lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
        return "clean" if len(lines) == 1 else "traceback"
    if out.exists() and not _finite(out):
        return "nan"
    return "ok"


def _finite(path: Path) -> bool:
    from spectral.io.images import read_spectral_exr

    v, _ = read_spectral_exr(path)
    return bool(np.all(np.isfinite(v)))


def run_case(case: Path, work: Path) -> list[tuple[str, str, str]]:
    """(case, command, outcome) for each command reading ``case``."""
    results = []
    for argv in commands(case, work / "out.exr"):
        out = work / "out.exr"
        out.unlink(missing_ok=True)
        try:
            proc = subprocess.run([sys.executable, "-m", "app.cli", *argv], capture_output=True,
                                  text=True, timeout=TIMEOUT_S, cwd=ROOT,
                                  env={**os.environ, "PYTHONPATH": str(ROOT)})
        except subprocess.TimeoutExpired:
            proc = None
        outcome = classify(proc, out)
        detail = "" if proc is None else (proc.stderr.strip().splitlines() or [""])[-1][:160]
        results.append((case.name, argv[0], outcome, detail))
    return results


def mutate(case: Path, rng: random.Random, work: Path) -> Path:
    """A random byte-level mutation of ``case`` (flips, cuts, insertions), same category."""
    raw = bytearray(case.read_bytes())
    for _ in range(rng.randint(1, 6)):
        op = rng.choice(("flip", "cut", "insert", "delete"))
        at = rng.randrange(max(len(raw), 1))
        if op == "flip" and raw:
            raw[at] = rng.randrange(256)
        elif op == "cut":
            raw = raw[:at]
        elif op == "insert":
            raw[at:at] = rng.choice([b"\x00" * 8, b"9" * 30, b"E+999", b"[" * 64, b"nan", b"'"])
        elif raw:
            del raw[at:at + rng.randint(1, 64)]
    path = work / f"{case.name.split('_', 1)[0]}_mutant{case.suffix}"
    path.write_bytes(bytes(raw))
    return path


def campaign(corpus: Path, minutes: float, seed: int) -> list[tuple]:
    cases = sorted(p for p in corpus.iterdir() if p.is_file() and "_" in p.name)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for case in cases:
            rows += run_case(case, work)
            _progress(rows)
        rng, end = random.Random(seed), time.monotonic() + minutes * 60
        while time.monotonic() < end:
            mutant = mutate(rng.choice(cases), rng, work)
            rows += [(f"mutant of {r[0]}", *r[1:]) for r in run_case(mutant, work)]
            _progress(rows)
    return rows


def _progress(rows) -> None:
    print(f"\r{len(rows)} runs: {dict(collections.Counter(r[2] for r in rows))}", end="",
          file=sys.stderr, flush=True)


def table(rows) -> str:
    """Markdown table: per category, runs and outcomes."""
    by = collections.defaultdict(collections.Counter)
    for name, _, outcome, _ in rows:
        kind = name.removeprefix("mutant of ").split("_", 1)[0]
        by[kind + (" (mutants)" if name.startswith("mutant") else "")][outcome] += 1
    cols = ("ok", "clean", *FAILURES)
    lines = ["| input | runs | " + " | ".join(cols) + " |", "|---" * (len(cols) + 2) + "|"]
    for kind, counts in sorted(by.items()):
        lines.append(f"| {kind} | {sum(counts.values())} | "
                     + " | ".join(str(counts[c]) for c in cols) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("corpus", type=Path)
    p.add_argument("--minutes", type=float, default=0.0, help="random mutations for this long")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", type=Path, help="write every run here")
    args = p.parse_args(argv)
    rows = campaign(args.corpus, args.minutes, args.seed)
    print(file=sys.stderr)
    print(table(rows))
    for row in rows:
        if row[2] in FAILURES:
            print(f"FAILED {row[2]}: {row[0]} ({row[1]}): {row[3]}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 1 if any(r[2] in FAILURES for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
