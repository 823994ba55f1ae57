"""Estimators under spiky illuminants (issue 15 point 1): ΔE00 under D65, A, FL2, FL11, FL12
and a white LED (LED-B1) on reflectances the estimators were not trained on.

Split: training reflectances ``ohta+tcs`` (colour-science's ColorChecker N Ohta and CIE
TCS01-14), test sets ``pmc`` (30, the issue's set) and ``vs`` (NIST CQS VS1-15), none of
them in training. Default 16-band rig (xenon × 16 band-pass × KAF-8300), camera noise of
the model (shot + read + dark + quantisation, seeded), CIE 1931 2°, CIEDE2000, normal
incidence (signal c = H f).

Estimators: ``wiener`` (the default, prior = training second moment), the published
signal-dependent alternatives of :mod:`spectral.estimation.alternatives` (adaptive Wiener,
kernel regression, non-negative sparse coding), the illuminant-aware ``colour_fit``
(trained over the training set for FL11 + D65, and for the evaluation illuminant), and the
sample prior: every test sample read by a spectroradiometer at the poses of
:data:`rig.spectro_prior.PRIOR_POSES_DEG` (two diffuse, a near-specular and a specular pose of a
glossy dielectric: β = f + s, s = 0, 0, 0.04, 0.5; PR-655 simulator noise 0.3 %), those
spectra as its prior (Wiener), or as the training set of its colour fit; and the union of
the priors of three materials (a scene's materials share one G in the renderer).

Usage: python -m bench.estimators [--trials 4] [--seed 0]   (about 2 min on a shared 2-core machine)
Writes bench/results/estimators.json and estimators.txt (+ estimators.png if matplotlib).
Target (FL11, pmc, sample prior): mean ΔE00 ≤ 0.3, max ≤ 1.0.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import warnings
from pathlib import Path

import numpy as np

import spectral
from spectral.core.errors import SpectralWarning
from spectral.core.illuminants import illuminant
from spectral.estimation import alternatives
from spectral.estimation.colour_fit import colour_fit_matrix
from spectral.estimation.priors import reflectance_set, second_moment
from spectral.estimation.sample_prior import from_spectra, sample_prior_matrix, union
from spectral.estimation.wiener import simulate_signals, wiener_matrix

TRAIN, TESTS = "ohta+tcs", ("pmc", "vs")
ILLUMINANTS = ("D65", "A", "FL2", "FL11", "FL12", "LED-B1")
#: specular level s of each prior pose (β = f + s): diffuse, diffuse, near-specular, specular
POSE_SPECULAR = (0.0, 0.0, 0.04, 0.5)
SPECTRO_NOISE = 0.003                     # relative, the PR-655 simulator's default
TARGET = {"illuminant": "FL11", "test": "pmc", "mean": 0.3, "max": 1.0}
RESULTS = Path(__file__).resolve().parent / "results"


@dataclasses.dataclass
class Setup:
    H: np.ndarray
    F_train: np.ndarray
    Rn: np.ndarray
    spd: dict


def sample_prior_of(f, rng):
    """Simulated spectroradiometer readings of a test sample (4 poses) -> SamplePrior."""
    poses = np.stack([f + s for s in POSE_SPECULAR])
    read = np.clip(poses * (1.0 + SPECTRO_NOISE * rng.standard_normal(poses.shape)), 0, None)
    return from_spectra(read, variance=(SPECTRO_NOISE * read.mean(axis=0)) ** 2)


def _quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SpectralWarning)   # rank-deficient priors: expected
        return fn(*args, **kwargs)


def global_estimators(s: Setup) -> dict:
    """name -> callable(C (K, N), test F, ill, priors) -> spectra (K, M)."""
    G_w = wiener_matrix(s.H, prior=second_moment(s.F_train), noise=s.Rn)
    G_fd = colour_fit_matrix(s.H, s.F_train, [s.spd["FL11"], s.spd["D65"]], s.Rn)
    G_ill = {i: colour_fit_matrix(s.H, s.F_train, [s.spd[i]], s.Rn) for i in ILLUMINANTS}
    out = {"wiener": lambda C, ill, pri: C @ G_w.T,
           "colour_fit FL11+D65": lambda C, ill, pri: C @ G_fd.T,
           "colour_fit (eval illuminant)": lambda C, ill, pri: C @ G_ill[ill].T}
    for name in alternatives.SIGNAL_ESTIMATORS:
        out[name] = (lambda m: lambda C, ill, pri: alternatives.estimate(m, s.H, C, s.F_train,
                                                                         s.Rn))(name)
    out["sample prior (wiener)"] = lambda C, ill, pri: C @ _quiet(
        wiener_matrix, s.H, prior=sample_prior_matrix(pri["own"]), noise=s.Rn).T
    out["sample prior + colour_fit"] = lambda C, ill, pri: C @ colour_fit_matrix(
        s.H, pri["own"].spectra, [s.spd[ill]], s.Rn).T
    out["3 materials' union (wiener)"] = lambda C, ill, pri: C @ _quiet(
        wiener_matrix, s.H, prior=sample_prior_matrix(pri["union3"]), noise=s.Rn).T
    return out


def evaluate(s: Setup, estimators: dict, test: str, noise, rng, trials: int) -> dict:
    """estimator -> illuminant -> {mean, p95, max} ΔE00 over samples × trials."""
    F = reflectance_set(test)
    own = [sample_prior_of(f, rng) for f in F]
    # a scene of three materials shares one G: the union of their priors (app.core.sample_priors)
    priors = [{"own": own[i], "union3": union([own[i], own[(i + 1) % len(F)],
                                                 own[(i + 2) % len(F)]])} for i in range(len(F))]
    signals = [simulate_signals(s.H, np.tile(f, (trials, 1)), noise, rng) for f in F]
    table = {}
    for name, est in estimators.items():
        table[name] = {}
        for ill in ILLUMINANTS:
            dE = np.concatenate([_dE(F[i], est(signals[i], ill, priors[i]), s.spd[ill])
                                 for i in range(len(F))])
            table[name][ill] = {"mean": float(dE.mean()), "p95": float(np.percentile(dE, 95)),
                                "max": float(dE.max())}
    return table


def _dE(f, estimates, spd) -> np.ndarray:
    from spectral.core import colorimetry as co

    white = co.illuminant_white_XYZ(spd)
    return co.delta_E00_XYZ(co.reflectance_to_XYZ(f, spd), co.reflectance_to_XYZ(estimates, spd),
                            white)


def render_table(title: str, table: dict) -> str:
    lines = [title, f"{'estimator':<30}" + "".join(f"{i:>16}" for i in ILLUMINANTS)]
    for name, row in table.items():
        lines.append(f"{name:<30}" + "".join(f"{row[i]['mean']:7.3f} /{row[i]['max']:6.3f}"
                                             for i in ILLUMINANTS))
    return "\n".join(lines + ["mean / max ΔE00", ""])


def chart(results: dict, path: Path) -> None:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    table = results["scenarios"][results["headline"]]["pmc"]
    names = list(table)
    fig, ax = plt.subplots(figsize=(11, 4.5))
    width = 0.8 / len(names)
    for k, name in enumerate(names):
        ax.bar(np.arange(len(ILLUMINANTS)) + k * width,
               [table[name][i]["mean"] for i in ILLUMINANTS], width, label=name)
    ax.set_xticks(np.arange(len(ILLUMINANTS)) + 0.4 - width / 2, ILLUMINANTS)
    ax.set_ylabel("mean ΔE00 (test set pmc)")
    ax.set_title(f"{results['headline']}; trained on {TRAIN}")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=4, help="noise realisations per sample")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    bands = spectral.BandModel.default()
    F_train = reflectance_set(TRAIN)
    spd = {i: illuminant(i) for i in ILLUMINANTS}
    scenarios = {"camera noise, 4 frames averaged": dataclasses.replace(bands.noise, frames=4),
                 "camera noise, 1 frame": bands.noise}
    results = {"band_model": bands.description, "train": TRAIN, "tests": TESTS,
               "trials": args.trials, "seed": args.seed, "target": TARGET,
               "pose_specular": POSE_SPECULAR, "spectro_noise": SPECTRO_NOISE,
               "headline": next(iter(scenarios)), "scenarios": {}}
    text = []
    for label, noise in scenarios.items():
        Rn = np.diag(noise.variance(bands.H @ F_train.mean(axis=0)))
        setup = Setup(bands.H, F_train, Rn, spd)
        estimators = global_estimators(setup)
        results["scenarios"][label] = {}
        for test in TESTS:
            rng = np.random.default_rng(args.seed)
            table = evaluate(setup, estimators, test, noise, rng, args.trials)
            results["scenarios"][label][test] = table
            text.append(render_table(f"{label}; test {test} (trained on {TRAIN})", table))
            print(text[-1], flush=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "estimators.json").write_text(json.dumps(results, indent=1))
    (RESULTS / "estimators.txt").write_text("\n".join(text))
    chart(results, RESULTS / "estimators.png")
    print(f"wrote {RESULTS / 'estimators.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
