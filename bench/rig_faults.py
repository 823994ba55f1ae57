"""Serial faults on the hardware code path (issue 18, fault 6): clean, 5 % corrupt, 3 % storm.

    python -m bench.rig_faults                 # the issue's plan (closest our CLI makes)
    python -m bench.rig_faults --step 20       # a reduced plan
    python -m bench.rig_faults --seeds 1 2 3   # more fault seeds

The plan is the one ``spectracad measure --config rig.toml --instrument spectroradiometer
--symmetry isotropic --white-every 3 --step 11`` builds (the issue's run had 608 samples;
no step of the CLI gives exactly that: step 11 gives 623, the closest with the default
θ range and reciprocity). It runs on the hardware code path (:mod:`rig.sim.hardware_run`:
the real drivers on pty simulators through pyserial, the runner with the hardware hooks,
the stages homed first, a fault pause ending the run) three times per seed: clean, 5 %
corrupted replies on every device, and a 3 % storm (drop, garble, corrupt, ng,
disconnect, limit, evenly). It reports samples done, retries and reconnects per device,
faults injected, whether the samples are bit-identical to the clean run, and wall time.
Figures go to bench/results/rig_faults.json.
"""

from __future__ import annotations

import argparse
import json
import logging
import platform
import re
import tempfile
from pathlib import Path

import numpy as np

from rig.config import RigConfig
from rig.sim.faults import FaultPlan
from rig.sim.hardware_run import on_every_device, run_on_ptys, storm

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "rig_faults.json"
CLI = ["measure", "--config", "rig.toml", "--instrument", "spectroradiometer",
       "--symmetry", "isotropic", "--white-every", "3"]

CASES = {"clean": None,
         "corrupt 5 %": lambda seed: FaultPlan(seed=seed, rates={"corrupt": 0.05}),
         "storm 3 %": lambda seed: storm(0.03, seed)}


def cli_plan(step: float):
    """The ordered plan of the CLI options above (with ``--step``), default rig config."""
    from app.cli import build_parser
    from app.cli.commands.measure import build_cli_plan

    args = build_parser().parse_args([*CLI, "--step", f"{step:g}", "--dry-run"])
    return build_cli_plan(args, RigConfig())[0], " ".join([*CLI, "--step", f"{step:g}"])


def retry_kind(reason: str) -> str:
    """A retry reason without its particulars: "Q: readings disagree", "retried after
    DeviceTimeout", "limit switch on axis 1"..."""
    if reason.startswith("attempt "):
        return "exchange retried after " + reason.split(" after ", 1)[1].split(":")[0]
    if reason.startswith("move to"):
        return "move not confirmed" if "not confirmed" in reason else "move: no ready reply"
    return re.split(r" \(| \[| at | after |: D5 again|: M5 again|: read again|: home",
                    reason)[0]


def run_case(plan, make, seed: int, timeout: float) -> dict:
    faults = None if make is None else on_every_device(make, seed,
                                                        devices=("light", "sample", "spectro"))
    with tempfile.TemporaryDirectory(prefix="rig-faults-") as d:
        r = run_on_ptys(plan, d, seed=seed, faults=faults, timeout=timeout)
    injected: dict[str, dict[str, int]] = {}
    for dev, events in r.injected.items():
        for _, _, fault in events:
            injected.setdefault(dev, {}).setdefault(fault, 0)
            injected[dev][fault] += 1
    reasons = [retry_kind(why) for log in r.retry_log.values() for why in log]
    return {"state": r.state, "fault": r.fault, "samples_done": int(len(r.samples)),
            "retries": r.retries, "reconnects": r.reconnects, "injected": injected,
            "retry_kinds": {k: reasons.count(k) for k in sorted(set(reasons))},
            "wall_s": round(r.wall_s, 2), "_run": r}


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--step", type=float, default=11.0)
    p.add_argument("--seeds", type=int, nargs="+", default=[1])
    p.add_argument("--timeout", type=float, default=0.2,
                   help="wall-clock timeout of one exchange (s); M5 gets 0.5 s")
    p.add_argument("--out", type=Path, default=RESULTS)
    args = p.parse_args(argv)
    logging.disable(logging.WARNING)          # one warning per retry: thousands of lines
    plan, command = cli_plan(args.step)
    print(f"plan: {command}: {len(plan.steps)} steps, {plan.n_measurements} samples")
    out = {"command": command, "steps": len(plan.steps), "samples_total": plan.n_measurements,
           "timeout_s": args.timeout, "machine": platform.processor() or platform.machine(),
           "runs": []}
    for seed in args.seeds:
        clean = None
        for name, make in CASES.items():
            res = run_case(plan, make, seed, args.timeout)
            r = res.pop("_run")
            clean = clean or r
            res["bit_identical"] = bool(np.array_equal(r.samples, clean.samples)
                                        and r.spectra.shape == clean.spectra.shape
                                        and np.array_equal(r.spectra, clean.spectra))
            res.update(case=name, seed=seed)
            out["runs"].append(res)
            print(f"seed {seed} {name:12s} {res['state']:7s} {res['samples_done']}/"
                  f"{plan.n_measurements} samples, retries {sum(res['retries'].values())}, "
                  f"reconnects {sum(res['reconnects'].values())}, bit-identical "
                  f"{res['bit_identical']}, {res['wall_s']:.1f} s {res['fault'][:120]}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
