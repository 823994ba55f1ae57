"""``spectracad display-calibrate``: calibrate a display with the PR-655 spectroradiometer.

Examples::

    spectracad display-calibrate --simulate --out six.json
    spectracad display-calibrate --simulate --patches 60 --seed 3 --drift-hours 2000 --refit

The simulated bench is a six-primary display (spectral primaries, crosstalk,
non-additivity, tone curves, drift: none of it told to the fit) watched by a simulated
PR-655 behind a serial pty, driven by the real PR-655 driver. The fit patches are
measured, the profile fitted, 30 colours not used in the fit shown and measured (ΔE00 of
displayed versus intended), then the display is aged by ``--drift-hours`` and the same
colours re-checked; when the re-check advises it, ``--refit`` calibrates the aged display
again (the refitted profile replaces the first one in ``--out``). Writes the profile
(display profile JSON, docs/formats.md) and a JSON report (``--report``, default
``<out>.report.json``). On a real display the patches must
be shown full-screen: use the GUI (Display ▸ Calibrate…).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from app.cli import values as V


def register(sub) -> None:
    import argparse

    p = sub.add_parser("display-calibrate", help="calibrate a display with the spectroradiometer",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--simulate", action="store_true",
                     help="the simulated six-primary display and PR-655")
    src.add_argument("--port", help="serial port of a real PR-655 (needs the GUI to show patches)")
    p.add_argument("--patches", type=V.int_in(1, 10_000), default=120,
                   help="fit patches (default %(default)s)")
    p.add_argument("--out", default="display-calibrated.json",
                   help="profile JSON to write (default %(default)s)")
    p.add_argument("--report", help="report JSON (default <out>.report.json)")
    p.add_argument("--seed", type=V.seed, default=0, help="simulation and patch seed")
    p.add_argument("--method", default="spectral",
                   help="XYZ -> signals method of the verification (spectral, matrix-switching, lut)")
    p.add_argument("--drift-hours", type=V.float_in(0, 1e6), default=1000.0,
                   help="simulated hours of use before the re-check (default %(default)s)")
    p.add_argument("--name", default="calibrated", help="profile name")
    p.add_argument("--refit", action="store_true",
                   help="calibrate again after the re-check when it advises so")
    p.set_defaults(func=run)


def _progress(done: int, total: int, phase: str) -> None:
    end = "\n" if done == total else ""
    print(f"\r{phase}: patch {done}/{total}", end=end, file=sys.stderr, flush=True)


def _line(label: str, f: dict) -> str:
    return (f"{label}: ΔE00 mean {f['dE00_mean']:.2f}, p95 {f['dE00_p95']:.2f}, max "
            f"{f['dE00_max']:.2f} (ΔE*ab mean {f['dEab_mean']:.2f}, max {f['dEab_max']:.2f}) "
            f"over {f['n']} test colours")


def run(args) -> int:
    from rig.display_calibration import MIN_PATCHES, DisplayCalibrationError

    if args.port:
        raise DisplayCalibrationError(
            "a real display needs its patches shown full-screen: calibrate it from the GUI "
            "(Display ▸ Calibrate…); the command line calibrates --simulate")
    if args.patches < MIN_PATCHES:
        raise ValueError(f"--patches: need at least {MIN_PATCHES}, got {args.patches}")
    out = Path(args.out)
    report_path = Path(args.report or f"{out}.report.json")
    for path in (out, report_path):
        if not path.parent.is_dir():
            raise FileNotFoundError(f"{path}: folder {path.parent} does not exist")
    report = _simulate(args, out)
    report_path.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {out} and {report_path}")
    return 0


def _simulate(args, out: Path) -> dict:
    from rig.display_calibration import calibrate
    from rig.simulate_display import CHANNELS, WIRING, SimDisplayBench

    with SimDisplayBench(seed=args.seed) as bench:
        meter = bench.connect()
        cal = calibrate(bench.screen, meter, n_patches=args.patches, seed=args.seed,
                        method=args.method, name=args.name, wiring=WIRING,
                        channel_names=CHANNELS, on_progress=_progress)
        cal.profile.save(out)
        print(_line("verification", cal.report["verification"]))
        bench.age(args.drift_hours)
        drift = cal.recheck(bench.screen, meter, on_progress=_progress)
        print(_line(f"after {args.drift_hours:g} h", drift))
        print(f"white moved ΔE00 {drift['white_dE00']:.2f}, luminance "
              f"{drift['white_luminance_change_pct']:+.1f} %: " + _advice(drift, args.refit))
        if args.refit and drift["recalibrate"]:
            again = cal.refit(bench.screen, meter, on_progress=_progress)
            again.profile.save(out)
            print(_line("refit", again.report["verification"]))
            cal.report["refit"] = again.report
    cal.report.update(profile=str(out), simulated=True, drift_hours=args.drift_hours)
    return cal.report


def _advice(drift: dict, refit: bool) -> str:
    if not drift["recalibrate"]:
        return "no re-calibration needed"
    return "re-calibration advised" + ("; refitting" if refit else " (run again, or pass --refit)")
