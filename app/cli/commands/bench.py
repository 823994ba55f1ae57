"""``spectracad bench [--quick]``: speed versus accuracy of every knob (issue 7).

Renders the demo scene with each setting of each knob, measures the time on this machine
and the ΔE00 against an independent ground truth (1 nm, fine mesh, supersampled, the
virtual samples' spectral BRDFs), and writes one chart per knob (Pareto front and default
marked) to ``docs/bench/*.png`` plus every figure, machine info and versions to
``docs/bench/results.json``. ``--mitsuba`` adds the Mitsuba 3 comparison when Mitsuba is
installed. Needs a source checkout (the ``bench`` directory next to ``app``).
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("bench", help="speed/accuracy charts against a ground truth",
                       description=__doc__)
    p.add_argument("--quick", action="store_true", help="320×240, fewer settings (< 10 min)")
    p.add_argument("--out", default="docs/bench", help="output directory (default: %(default)s)")
    p.add_argument("--only", nargs="*", metavar="KNOB", help="run only these knobs")
    p.add_argument("--mitsuba", action="store_true", help="also compare with Mitsuba 3")
    p.set_defaults(func=run)


def _checkout_root() -> Path:
    """The source checkout this module runs from: the directory holding ``bench/accuracy``."""
    root = Path(__file__).resolve().parents[3]
    if not (root / "bench" / "accuracy" / "run.py").is_file():
        raise FileNotFoundError(f"spectracad bench needs a source checkout: no {root / 'bench'}")
    return root


def run(args) -> int:
    argv = ["--out", str(Path(args.out).resolve())] + (["--quick"] if args.quick else [])
    argv += ["--only", *args.only] if args.only else []
    argv += ["--mitsuba"] if args.mitsuba else []
    if importlib.util.find_spec("bench") is not None:
        from bench.accuracy import run as bench_run

        return bench_run.main(argv)
    # an installed checkout: bench is not on the path; from the root it is (errors stay one line)
    cmd = [sys.executable, "-m", "app.cli", *(["--debug"] if args.debug else []), "bench", *argv]
    return subprocess.run(cmd, cwd=_checkout_root(), check=False).returncode
