"""``spectracad measure``: measure a material on the rig (or the simulated rig).

Examples::

    spectracad measure --simulate --sample red-satin --step 20 --bands all --out satin.h5
    spectracad measure --simulate --sample lambert:0.5 --step 45 --bands 1,8,16 --dry-run
    spectracad measure --config rig.toml --step 20 --out satin.h5
    spectracad measure --resume satin.h5.run
    spectracad measure --resume satin.h5.run --out elsewhere/satin.h5
    spectracad measure --discard satin.h5.run      # a run that measured nothing
    spectracad measure --simulate --instrument spectroradiometer --step 45 --out satin.h5

The run directory (``<out>.run`` by default) holds the journal and the image store; a run
interrupted for any reason continues with ``--resume`` and loses at most one step. A run
directory holds one run (plan, instrument, sample, configuration): another is refused.
"""

from __future__ import annotations

import contextlib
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
    src.add_argument("--discard", metavar="RUN_DIR",
                     help="remove a run directory that holds nothing measured")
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

    if args.discard:
        from rig.rundir import discard_run

        print(discard_run(args.discard))
        return 0
    if args.resume:
        return _resume(args)
    config = load_config(args.config) if args.config else RigConfig()
    if args.simulate:
        args.sample = args.sample or DEFAULT_SAMPLE
    plan, full = build_cli_plan(args, config)
    print(_describe(plan, full, config, args.instrument))
    if args.dry_run:
        return 0
    if not args.out:
        raise ValueError("--out is required (unless --dry-run)")
    if args.instrument == "spectroradiometer" and not args.simulate and not config.spectro_port:
        raise ValueError("--instrument spectroradiometer on hardware needs [spectroradiometer] "
                         "port = ... in the rig config (--config rig.toml)")
    from rig.rundir import RunLock

    run_dir = Path(args.run_dir or f"{args.out}.run")
    with RunLock(run_dir):
        _check_start(run_dir, plan, config, args)
        from rig.preflight import preflight

        print(preflight(plan, config, out=args.out, run_dir=run_dir,
                        store_images=args.store_images))
        meta = {"out": str(args.out), "instrument": args.instrument}
        if args.simulate:
            from rig.simulate import run_simulated

            runner = run_simulated(plan, run_dir, sample=args.sample, seed=args.seed,
                                   acceleration=args.accel, store_images=args.store_images,
                                   config=config, on_progress=_progress, stop_on_fault=True,
                                   meta=meta)
        else:
            runner = _run_hardware(plan, run_dir, config, args, meta)
        return _finish(runner, run_dir, args.out)


def _check_start(run_dir: Path, plan, config, args) -> None:
    """Before any device is opened: a run directory holding another run is refused (a
    simulated start always; a hardware start continues only the same run)."""
    from rig.journal import Journal
    from rig.journal_check import check_journal
    from rig.rundir import check_binding, clear_unstarted, run_state

    state, n = run_state(run_dir)
    if state != "none" and n == 0:
        print(f"{run_dir}: a run that stopped before its first step (nothing measured) is "
              "started afresh", file=sys.stderr)
        clear_unstarted(run_dir)
        return
    if state == "none":
        return
    if args.simulate:
        raise ValueError(f"{run_dir} already holds a run ({n} steps measured): use --resume "
                         f"{run_dir}, or another --run-dir")
    check_journal(run_dir)
    with Journal(run_dir) as j, _how_to_proceed(run_dir):
        check_binding(j, plan=plan, instrument=args.instrument, sample=args.sample,
                      config=config.to_dict())


@contextlib.contextmanager
def _how_to_proceed(run_dir: Path):
    """A refused start or resume says, in command-line terms, how to go on."""
    from rig.errors import ResumeMismatch

    try:
        yield
    except ResumeMismatch as exc:
        raise ResumeMismatch(
            f"{run_dir}: {exc} New run directory: --run-dir OTHER; or resume unchanged: "
            f"spectracad measure --resume {run_dir}", field=exc.field, recorded=exc.recorded,
            current=exc.current) from None


def _run_hardware(plan, run_dir, config, args, meta: dict):
    from rig.config import open_devices
    from rig.runner import Runner

    instrument = meta.get("instrument", args.instrument)
    devices = open_devices(config, instrument)

    def select_target(name: str) -> None:
        input(f"\nput the {'white reference' if name == 'white' else 'sample'} on the table, "
              "then press Enter ")

    try:
        from rig.preflight import check_answering

        check_answering(devices)
        # bound (one journal transaction) before the first move: homing comes after it
        runner = Runner(plan, devices, run_dir, config=config, store_images=args.store_images,
                        select_target=select_target, on_progress=_progress, stop_on_fault=True,
                        meta={"sample": args.sample, "config_file": str(args.config), **meta})
        # the controllers' logical origin is the mechanical home (also after a crash)
        devices.light_stage.home()
        devices.sample_stage.home()
        runner.run()
        return runner
    finally:
        devices.close()


def _resume(args) -> int:
    from rig.config import config_from_dict
    from rig.journal import Journal, find_journal
    from rig.journal_check import check_journal
    from rig.plan import Plan
    from rig.preflight import preflight
    from rig.rundir import RunLock, run_state, unstarted_message

    run_dir = find_journal(args.resume)
    with RunLock(run_dir):
        if run_state(run_dir)[0] == "unbound":
            raise ValueError(unstarted_message(run_dir))
        check_journal(run_dir)
        with Journal(run_dir) as j:
            rec = _recorded(j)
        out = args.out or rec["out"] or str(run_dir).removesuffix(".run")
        plan, config = Plan.from_dict(rec["plan"]), config_from_dict(rec["config"])
        print(preflight(plan, config, out=out, run_dir=run_dir,
                        store_images=rec["store_images"], resume=True))
        if rec["done"] >= len(plan.steps):                # measured: only the saving is left
            return _save(run_dir, out, rec["instrument"])
        with _how_to_proceed(run_dir):
            runner = _continue(args, run_dir, rec, plan, config, out)
        return _finish(runner, run_dir, out)


def _continue(args, run_dir: Path, rec: dict, plan, config, out: str):
    if rec["simulation"] is None:
        args.store_images, args.config = rec["store_images"], rec["config_file"]
        return _run_hardware(plan, run_dir, config, args,
                             {"instrument": rec["instrument"], "out": out})
    from rig.simulate import resume_simulated

    return resume_simulated(run_dir, sample=args.sample, on_progress=_progress,
                            stop_on_fault=True)


def _recorded(j) -> dict:
    """What a resume needs from the journal (checked by rig.journal_check before)."""
    rec = {k: j.meta(k) for k in ("plan", "config", "simulation", "config_file")}
    out = j.meta("out")
    rec["out"] = out if isinstance(out, str) else None
    rec["instrument"] = j.meta("instrument", "camera")
    rec["store_images"] = bool(j.meta("store_images", False))
    rec["done"] = len(j.done_steps())
    return rec


def _finish(runner, run_dir: Path, out: str) -> int:
    from rig.runner import RunState

    print(file=sys.stderr)
    _raise_storage_fault(runner, run_dir)
    if runner.state != RunState.DONE:
        reason = runner.fault or (repr(runner.error) if runner.error else runner.state)
        print(f"acquisition {runner.state}: {reason}\ncontinue with: spectracad measure "
              f"--resume {run_dir}", file=sys.stderr)
        return 1
    runner.journal.close()
    return _save(run_dir, out, runner.instrument.name)


def _raise_storage_fault(runner, run_dir: Path) -> None:
    """A run stopped by a full or read-only disk: one line (exit 2) saying what is kept."""
    from rig.errors import OperatorError, StorageError
    from rig.storage import stop_message

    exc = getattr(runner, "fault_error", None)
    if isinstance(exc, StorageError):
        runner.journal.close()
        line = stop_message(exc, run_dir, runner.progress().steps_done, len(runner.plan.steps))
        raise OperatorError(f"{line}: spectracad measure --resume {run_dir}")


def _save(run_dir: Path, out: str, instrument: str) -> int:
    """Reduce the complete run and write ``out``; a storage fault is one line saying how
    to recover the data (they stay in the run directory)."""
    from rig.errors import OperatorError
    from rig.journal import Journal
    from rig.reduce import reduce_run
    from spectral.core.errors import SpectralWriteError

    with Journal(run_dir) as j:
        j.set_meta(out=str(out))
    try:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        if instrument == "spectroradiometer":
            from rig.spectro_reduce import save_spectro_material

            material = save_spectro_material(run_dir, out)
        else:
            material = reduce_run(run_dir)
            material.save(out)
    except (OSError, SpectralWriteError) as exc:
        reason = str(exc) if isinstance(exc, SpectralWriteError) else \
            f"cannot write {out} ({(exc.strerror or str(exc)).lower()})"
        raise OperatorError(f"{reason}; the measurement is kept in {run_dir}: spectracad "
                            f"measure --resume {run_dir} --out ELSEWHERE.h5 writes it "
                            "elsewhere") from None
    if instrument != "spectroradiometer":
        _print_symmetry_check(material.provenance.get("symmetry_check") or {})
    print(f"wrote {out} ({material.grid.kind} {material.grid.shape}, {material.n_bands} bands)")
    return 0


def _print_symmetry_check(check: dict) -> None:
    if check.get("n_checks"):
        verdict = "ABOVE THE NOISE: mirrored cells unreliable" if check["above_noise"] else "ok"
        print(f"symmetry check ({check['symmetry']}, {check['n_checks']} poses): difference "
              f"{check['z_rms']:.2f}x the noise (rms; limit {check['z_limit']}), median "
              f"{check['relative']['median']:.3%}, max {check['relative']['max']:.2%}: {verdict}")
