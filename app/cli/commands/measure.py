"""``spectracad measure``: measure a material on the rig (or the simulated rig).

Examples::

    spectracad measure --simulate --sample red-satin --step 20 --bands all --out satin.h5
    spectracad measure --simulate --sample lambert:0.5 --step 45 --bands 1,8,16 --dry-run
    spectracad measure --config rig.toml --step 20 --out satin.h5
    spectracad measure --resume satin.h5.run
    spectracad measure --simulate --instrument spectroradiometer --step 45 --out satin.h5

The run directory (``<out>.run`` by default) holds the journal and the image store; a run
interrupted for any reason continues with ``--resume`` and loses at most one step.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from app.cli import values as V

#: samples whose BRDF does not depend on azimuth (measured on the isotropic 3-D grid)
ISOTROPIC_SAMPLES = ("lambert", "plastic", "gold", "copper", "spectralon")
#: virtual sample of a simulated run unless --sample names another
DEFAULT_SAMPLE = "red-satin"
#: --symmetry values that keep the 4-D grid and measure one mirror image (rig.symmetry)
MIRRORS = ("mirror_u", "mirror_v", "orthotropic")
#: largest angle grid a plan is built on (cells): 20° has 20 736, 10° 104 976 (a 32 s dry
#: run, 150 h of measuring); 5° (1.5 M cells) took over 2.6 GB and 5 min only to plan
MAX_GRID_CELLS = 250_000


def register(sub) -> None:
    p = sub.add_parser("measure", help="measure a material (rig or simulated rig)",
                       description=__doc__, formatter_class=_raw())
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--simulate", action="store_true", help="use the simulated rig")
    src.add_argument("--config", help="rig.toml of the real rig")
    src.add_argument("--resume", metavar="JOURNAL", help="continue the run in this directory")
    p.add_argument("--sample", default=None,
                   help="virtual sample: red-satin (default), plastic, gold, copper, "
                        "lambert:<r> (simulate); with --resume, checked against the journal")
    p.add_argument("--step", type=V.float_in(0, 90, lo_open=True, unit="degrees"), default=20.0,
                   help=f"angular step (degrees; the grid at most {MAX_GRID_CELLS} cells)")
    p.add_argument("--theta-max", type=V.float_in(0, 90, hi_open=True, unit="degrees"),
                   default=80.0, help="largest θ node (degrees)")
    p.add_argument("--symmetry", choices=("auto", "isotropic", "anisotropic", *MIRRORS),
                   default="auto",
                   help="auto: isotropic grid for samples known to be isotropic; mirror_u "
                        "(φ -> -φ), mirror_v (φ -> 180°-φ), orthotropic (both: satin, woven, "
                        "brushed): measure one mirror image, check it with --verify poses")
    p.add_argument("--verify", type=V.int_in(0, 100_000), default=None, metavar="N",
                   help="verification poses from the mirrored domain (default 24)")
    p.add_argument("--no-reciprocity", action="store_true", help="measure (i,o) and (o,i) both")
    p.add_argument("--bands", default="all", help="'all', or filter numbers '1,5,9' / '1-8'")
    p.add_argument("--instrument", choices=("camera", "spectroradiometer"), default="camera",
                   help="camera behind the filters, or the PR-655 (one spectrum per pose; "
                        "--bands ignored, the material gets every band through VMSC)")
    p.add_argument("--scene", help="G-buffer angles (.npz with theta_i, phi_i, theta_o, phi_o, "
                                   "hit): measure only the cells the scene uses")
    p.add_argument("--margin", type=V.int_in(0, 90), default=1, help="scene plan: extra nodes around cells")
    p.add_argument("--white-every", type=V.int_in(1, 1_000_000), default=40,
                   help="poses between white references")
    p.add_argument("--out", help="material file to write (.h5)")
    p.add_argument("--run-dir", help="journal + images directory (default <out>.run)")
    p.add_argument("--dry-run", action="store_true", help="print plan size and duration only")
    p.add_argument("--seed", type=V.seed, default=0, help="noise seed of the simulation")
    p.add_argument("--accel", type=V.float_in(0, math.inf, lo_open=True), default=math.inf,
                   help="simulated seconds per wall second (default: virtual clock)")
    p.add_argument("--store-images", action="store_true", help="keep the full frames (BTF)")
    p.set_defaults(func=run)


def _raw():
    import argparse

    return argparse.RawDescriptionHelpFormatter


def _isotropic(args) -> bool:
    if args.symmetry != "auto":
        return args.symmetry == "isotropic"
    return bool(args.simulate) and args.sample.split(":")[0] in ISOTROPIC_SAMPLES


def _mirror_options(args) -> dict:
    """build_plan keywords of a mirror --symmetry (none for the others)."""
    if args.symmetry not in MIRRORS:
        return {}
    from rig.plan import N_VERIFY

    verify = N_VERIFY if args.verify is None else args.verify
    return {"symmetry": args.symmetry, "n_verify": verify}


def build_cli_plan(args, config):
    """The ordered plan the options describe (and the full plan, for a scene's saving)."""
    import spectral
    from rig.ordering import order_plan
    from rig.plan import build_plan, make_grid, parse_bands, scene_cell_mask
    from rig.spectroradiometer import SPECTRUM_CHANNEL

    n = spectral.BandModel.default().n_bands
    grid = make_grid(args.step, theta_max_deg=args.theta_max, isotropic=_isotropic(args))
    _check_grid_size(grid, args.step)
    common = dict(geometry=config.geometry, reciprocal=not args.no_reciprocity, hdr=config.hdr,
                  white_every=args.white_every, **_mirror_options(args))
    spectro = getattr(args, "instrument", "camera") == "spectroradiometer"
    bands = (SPECTRUM_CHANNEL,) if spectro else parse_bands(args.bands, n)
    mask = None
    if args.scene:
        from app.cli.scene_angles import read_scene_angles

        mask = scene_cell_mask(grid, *read_scene_angles(args.scene), margin=args.margin)
        if not mask.any():
            raise ValueError(f"--scene {args.scene}: no pixel reads a grid cell (no hit, or "
                             "no finite angle below 90°): nothing to measure")
    plan = order_plan(build_plan(grid, bands, cell_mask=mask, **common), config.timing)
    full = order_plan(build_plan(grid, bands, **common), config.timing) if args.scene else None
    return plan, full


def _check_grid_size(grid, step: float) -> None:
    """Refuse a grid too fine to plan (the plan's arrays grow with the cell count)."""
    cells = math.prod(grid.shape)
    if cells > MAX_GRID_CELLS:
        raise ValueError(f"--step {step:g}: the {grid.kind} grid {grid.shape} has {cells:.3g} "
                         f"cells, more than the {MAX_GRID_CELLS} a plan takes; use a coarser "
                         f"--step (or a smaller --theta-max)")


def _describe(plan, full, config, instrument: str = "camera") -> str:
    from rig.ordering import estimate_duration, naive_steps

    if instrument == "spectroradiometer":
        from rig.spectroradiometer import describe_spectro_plan

        return describe_spectro_plan(plan, config.timing, full)
    est = estimate_duration(plan, config.timing)
    naive = estimate_duration(plan, config.timing, naive_steps(plan))
    lines = [f"plan: {plan.grid.kind} grid {plan.grid.shape}, {plan.n_poses} poses x "
             f"{len(plan.bands)} bands + {plan.n_white_samples} white reference = "
             f"{plan.n_measurements} samples, {len(plan.steps)} steps "
             f"({plan.order})",
             f"estimated duration: {est}",
             f"the same poses in grid order, filters 1..N each: {naive.total_s / 3600:.2f} h"]
    if plan.symmetry != "none":
        lines.append(f"symmetry {plan.symmetry}: {plan.n_poses - len(plan.checks)} poses of the "
                     f"fundamental domain + {len(plan.checks)} verification poses from the "
                     f"mirrored domain; mirrored cells copied: {_mirrored(plan)}")
    if full is not None:
        t_full = estimate_duration(full, config.timing).total_s
        lines.append(f"scene-driven: {plan.n_poses} of {full.n_poses} poses; saves "
                     f"{(t_full - est.total_s) / 3600:.2f} h of {t_full / 3600:.2f} h")
    return "\n".join(lines)


def _mirrored(plan) -> str:
    from rig.symmetry import symmetry_provenance

    counts = symmetry_provenance(plan)["cells_mirrored"]
    return ", ".join(f"{n} ({k})" for k, n in counts.items() if n) or "none"


def _progress(p) -> None:
    from rig.runner import RunState

    if p.steps_done % max(1, p.steps_total // 20) == 0 or p.state != RunState.RUNNING:
        print(f"\r{p.state}: step {p.steps_done}/{p.steps_total}, "
              f"{p.samples_done}/{p.samples_total} samples, ETA {p.eta_s / 60:.1f} min"
              + (f" - {p.message}" if p.message else ""), end="", file=sys.stderr, flush=True)


def run(args) -> int:
    from rig.config import RigConfig, load_config

    if args.resume:
        return _resume(args)
    args.sample = args.sample or DEFAULT_SAMPLE
    config = load_config(args.config) if args.config else RigConfig()
    plan, full = build_cli_plan(args, config)
    print(_describe(plan, full, config, args.instrument))
    if args.dry_run:
        return 0
    if not args.out:
        raise ValueError("--out is required (unless --dry-run)")
    if args.instrument == "spectroradiometer" and not args.simulate and not config.spectro_port:
        raise ValueError("--instrument spectroradiometer on hardware needs [spectroradiometer] "
                         "port = ... in the rig config (--config rig.toml)")
    run_dir = Path(args.run_dir or f"{args.out}.run")
    if (run_dir / "journal.sqlite").exists() and args.simulate:
        raise ValueError(f"{run_dir} already holds a run: use --resume {run_dir}, or another "
                         "--run-dir")
    from rig.journal import Journal

    with Journal(run_dir) as j:             # a hardware run in an existing directory resumes
        j.set_meta(out=str(args.out))
    if args.instrument != "camera":         # before the first step: a resume keeps it
        from rig.spectroradiometer import mark_journal

        mark_journal(run_dir, args.instrument)
    if args.simulate:
        from rig.simulate import run_simulated

        runner = run_simulated(plan, run_dir, sample=args.sample, seed=args.seed,
                               acceleration=args.accel, store_images=args.store_images,
                               config=config, on_progress=_progress, stop_on_fault=True)
    else:
        runner = _run_hardware(plan, run_dir, config, args)
    return _finish(runner, run_dir, args.out)


def _run_hardware(plan, run_dir, config, args):
    from rig.config import open_devices
    from rig.runner import Runner

    devices = open_devices(config, args.instrument)

    def select_target(name: str) -> None:
        input(f"\nput the {'white reference' if name == 'white' else 'sample'} on the table, "
              "then press Enter ")

    try:
        # the controllers' logical origin is the mechanical home (also after a crash)
        devices.light_stage.home()
        devices.sample_stage.home()
        runner = Runner(plan, devices, run_dir, config=config, store_images=args.store_images,
                        select_target=select_target, on_progress=_progress, stop_on_fault=True,
                        meta={"sample": args.out, "config_file": str(args.config)})
        runner.run()
        return runner
    finally:
        devices.close()


def _resume(args) -> int:
    from rig.journal import Journal, find_journal
    from rig.simulate import resume_simulated

    run_dir = find_journal(args.resume)
    with Journal(run_dir) as j:
        simulated = j.meta("simulation") is not None
        out = args.out or j.meta("out")
    if not simulated:
        raise ValueError("resuming a hardware run: run the same --config command with "
                         f"--run-dir {run_dir}")
    runner = resume_simulated(run_dir, sample=args.sample, on_progress=_progress,
                              stop_on_fault=True)
    return _finish(runner, run_dir, out or str(run_dir).removesuffix(".run"))


def _finish(runner, run_dir: Path, out: str) -> int:
    from rig.reduce import reduce_run
    from rig.runner import RunState

    print(file=sys.stderr)
    if runner.state != RunState.DONE:
        reason = runner.fault or (repr(runner.error) if runner.error else runner.state)
        print(f"acquisition {runner.state}: {reason}\ncontinue with: spectracad measure "
              f"--resume {run_dir}", file=sys.stderr)
        return 1
    with runner.journal.__class__(run_dir) as j:
        j.set_meta(out=str(out))
    if runner.instrument.name == "spectroradiometer":
        from rig.spectro_reduce import save_spectro_material

        material = save_spectro_material(run_dir, out)
    else:
        material = reduce_run(run_dir)
        material.save(out)
        _print_symmetry_check(material.provenance.get("symmetry_check") or {})
    print(f"wrote {out} ({material.grid.kind} {material.grid.shape}, {material.n_bands} bands)")
    return 0


def _print_symmetry_check(check: dict) -> None:
    if check.get("n_checks"):
        verdict = "ABOVE THE NOISE: mirrored cells unreliable" if check["above_noise"] else "ok"
        print(f"symmetry check ({check['symmetry']}, {check['n_checks']} poses): difference "
              f"{check['z_rms']:.2f}x the noise (rms; limit {check['z_limit']}), median "
              f"{check['relative']['median']:.3%}, max {check['relative']['max']:.2%}: {verdict}")
