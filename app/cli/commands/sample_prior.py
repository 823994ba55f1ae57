"""``spectracad sample-prior``: a material's own spectra as the prior of its estimation.

Examples::

    spectracad sample-prior satin.h5 --poses                       # what the run reads
    spectracad sample-prior satin.h5 --simulate --sample plastic   # simulated PR-655 run
    spectracad sample-prior satin.h5 --from-run satin.prior.run    # a finished prior run
    spectracad sample-prior satin.h5 --errors --estimator wiener,colour_fit

The spectroradiometer reads the sample at two diffuse and two specular poses
(``rig.spectro_prior``); the spectra go into the material file as ``/sample_prior``.
Render with it: ``spectracad render part.step --material satin.h5 --prior sample``
(``--estimator colour_fit`` to minimise ΔE00 under D65, A and FL11 over those spectra).
``--errors`` prints the training and validation ΔE00 of each estimator and prior under
each booth illuminant (D65, A, FL2, FL11, FL12, LED-B1).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from app.cli import values as V


def register(sub) -> None:
    p = sub.add_parser("sample-prior", help="measure or show a material's sample prior",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("material", help="material file (.h5)")
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--poses", action="store_true", help="list the poses of the prior run")
    what.add_argument("--simulate", action="store_true", help="measure on the simulated rig")
    what.add_argument("--from-run", metavar="RUN_DIR", help="reduce a finished prior run")
    what.add_argument("--errors", action="store_true",
                      help="training / validation ΔE00 under each booth illuminant")
    p.add_argument("--sample", default="red-satin", help="virtual sample (--simulate)")
    p.add_argument("--seed", type=V.seed, default=0, help="noise seed (--simulate)")
    p.add_argument("--run-dir", help="run directory of --simulate (default <material>.prior.run)")
    p.add_argument("--estimator", default="wiener,colour_fit",
                   help="comma-separated estimators for --errors (spectral.ESTIMATORS)")
    p.add_argument("--prior", default="ohta,sample", help="comma-separated priors for --errors")
    p.set_defaults(func=run)


def run(args) -> int:
    from rig.spectro_prior import PRIOR_POSES_DEG, attach_sample_prior, prior_plan

    if args.poses:
        for label, ti, to, dphi in PRIOR_POSES_DEG:
            print(f"{label:<15} θi {ti:4.0f}°  θo {to:4.0f}°  Δφ {dphi:4.0f}°")
        return 0
    if args.errors:
        return _errors(args)
    run_dir = Path(args.from_run) if args.from_run else Path(args.run_dir or
                                                             f"{args.material}.prior.run")
    if args.simulate:
        from rig.simulate import run_simulated_spectro

        runner = run_simulated_spectro(prior_plan(white_every=4), run_dir, sample=args.sample,
                                       seed=args.seed)
        if runner.state != "done":
            print(f"prior run stopped: {runner.state} ({runner.error})")
            return 1
    prior = attach_sample_prior(run_dir, args.material)
    print(f"{args.material}: /sample_prior with {prior.spectra.shape[0]} poses "
          f"({prior.wavelengths[0]:.0f}–{prior.wavelengths[-1]:.0f} nm) from {run_dir}")
    return 0


def _errors(args) -> int:
    import spectral
    from app.core.sample_priors import error_table, format_error_table
    from app.core.stages import band_matrix

    material = spectral.MeasuredBRDF.load(args.material)
    estimators = [e.strip() for e in args.estimator.split(",") if e.strip()]
    unknown = [e for e in estimators if e not in spectral.ESTIMATORS]
    if unknown:
        raise SystemExit(f"--estimator: unknown {unknown}; known: {', '.join(spectral.ESTIMATORS)}")
    priors = [p.strip() for p in args.prior.split(",") if p.strip()]
    if material.sample_prior is None and "sample" in priors:
        print(f"{args.material}: no /sample_prior (measure one with --simulate or --from-run)")
    H = band_matrix(material, spectral.WAVELENGTHS)
    print(format_error_table(error_table(material, H, estimators, priors)))
    return 0
