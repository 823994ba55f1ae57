"""Wiener estimation accuracy of the default 16-band rig (issue 3 §4).

Default band model (xenon × 16 band-pass × KAF-8300), per-band exposure such that a
white gives mid-scale signal, single 12-bit frame with the camera noise model (shot +
read + dark + quantisation, seeded RNG), illuminant D65, CIE 1931 2°, CIEDE2000.

For every prior × test set the test reflectances are never part of the prior: when
the test set is one of the prior's sets, it is leave-one-out (prior from the others).
ColorChecker sets (ohta, babelcolor, iso17321) measure the same chart and both TCS
sets hold TCS01-14, so they are flagged "same samples" (*) when crossed. The Wiener
noise term is the camera noise at the training set's mean signal (H mean f).

Usage: python -m bench.wiener_accuracy [--trials 10] [--seed 0]
Writes bench/results/wiener.json. Targets: mean ΔE00 ≤ 0.6, max ≤ 2.0.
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
from spectral.estimation.priors import markov, reflectance_set, second_moment
from spectral.estimation.wiener import estimate_error, estimation_matrix, simulate_signals

PRIORS = ["ohta", "babelcolor", "iso17321", "tcs", "vs", "ohta+tcs", "ohta+tcs+vs", "markov:0.99"]
TESTS = ["ohta", "babelcolor", "iso17321", "pmc", "tcs", "tcs2024", "vs"]
#: sets measuring the same physical samples (ColorChecker charts; CIE TCS01-14 in both TCS sets)
RELATED = ({"ohta", "babelcolor", "iso17321"}, {"tcs", "tcs2024"})
TARGET_MEAN, TARGET_MAX = 0.6, 2.0
HEADLINE = ("ohta", "tcs+vs+pmc")
RESULTS = Path(__file__).resolve().parent / "results" / "wiener.json"


class LSBNoise:
    """Signal-independent noise of a fixed number of 12-bit LSB (the NOTES.md check);
    duck-types :meth:`CameraNoise.variance`."""

    def __init__(self, lsb: float):
        self.sigma = lsb / 4096.0

    def variance(self, signal_fraction):
        return np.full(np.shape(signal_fraction), self.sigma**2)


def prior_matrix(prior: str, leave_out: tuple[str, int] | None):
    """(R (M, M), training reflectances or None) with one test sample left out."""
    if prior.startswith("markov:"):
        return markov(float(prior.split(":")[1])), None
    parts = []
    for name in prior.split("+"):
        F = reflectance_set(name)
        if leave_out is not None and leave_out[0] == name:
            F = np.delete(F, leave_out[1], axis=0)
        parts.append(F)
    F = np.vstack(parts)
    return second_moment(F), F


def evaluate(bands, prior: str, test: str, noise, rng, trials: int) -> dict:
    """Mean over noise trials of the mean ΔE00, max over all trials and samples."""
    F_test = reflectance_set(test)
    loo = test in prior.split("+")
    per_sample, ill_conditioned = [], False
    for i in range(F_test.shape[0]) if loo else [None]:
        R, F_train = prior_matrix(prior, (test, i) if loo else None)
        level = bands.H @ (
            F_train.mean(axis=0) if F_train is not None else np.full(bands.H.shape[1], 0.4)
        )
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", SpectralWarning)
            G = estimation_matrix("wiener", bands.H, prior=R, noise=noise.variance(level))
        ill_conditioned |= bool(caught)
        F = F_test if i is None else F_test[i : i + 1]
        for _ in range(trials):
            c = simulate_signals(bands.H, F, noise, rng)
            err = estimate_error(F, c @ G.T, "D65")
            per_sample.append((err["mean_dE00"] * F.shape[0], err["max_dE00"], F.shape[0]))
    total = sum(p[2] for p in per_sample)
    return {
        "mean_dE00": sum(p[0] for p in per_sample) / total,
        "max_dE00": max(p[1] for p in per_sample),
        "protocol": "leave-one-out" if loo else "train/test",
        "ill_conditioned": ill_conditioned,
        "same_chart": not loo and any(test in g and g & set(prior.split("+")) for g in RELATED),
    }


def estimator_rows(bands, rng, trials: int) -> dict:
    """Other estimators on the headline split, same noise."""
    F = reflectance_set(HEADLINE[1])
    out = {}
    for method, params in (
        (
            "wiener",
            {
                "prior": "ohta",
                "noise": (bands.noise, bands.H @ reflectance_set("ohta").mean(axis=0)),
            },
        ),
        ("pinv", {}),
        ("tikhonov", {"lam": 1e-3}),
        ("pca", {"prior": "ohta", "k": 8}),
    ):
        G = estimation_matrix(method, bands.H, **params)
        errs = [
            estimate_error(F, simulate_signals(bands.H, F, bands.noise, rng) @ G.T, "D65")
            for _ in range(trials)
        ]
        out[method] = {
            "mean_dE00": float(np.mean([e["mean_dE00"] for e in errs])),
            "max_dE00": float(np.max([e["max_dE00"] for e in errs])),
        }
    return out


def print_table(title: str, table: dict) -> None:
    print(f"\n{title}\n{'prior':<14}" + "".join(f"{t:>17}" for t in TESTS))
    for prior, row in table.items():
        cells = []
        for t in TESTS:
            r = row[t]
            mark = "L" if r["protocol"] == "leave-one-out" else ("*" if r["same_chart"] else " ")
            mark += "!" if r["ill_conditioned"] else " "
            cells.append(f"{r['mean_dE00']:7.3f} /{r['max_dE00']:6.3f}{mark}")
        print(f"{prior:<14}" + "".join(f"{c:>17}" for c in cells))
    print(
        "mean / max ΔE00;  L = leave-one-out,  * = same samples, other measurement,"
        "  ! = ill-conditioned (prior rank < N without noise: minimum-norm solution)"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=10, help="noise realisations per sample")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    bands = spectral.BandModel.default()
    results = {
        "band_model": bands.description,
        "noise": bands.noise.to_dict(),
        "illuminant": "D65",
        "trials": args.trials,
        "seed": args.seed,
        "targets": {"mean": TARGET_MEAN, "max": TARGET_MAX},
    }
    scenarios = (
        ("camera noise (KAF-8300, 12-bit, 1 frame)", bands.noise),
        ("camera noise, 4 frames averaged", dataclasses.replace(bands.noise, frames=4)),
        ("2 LSB noise (NOTES.md)", LSBNoise(2)),
        ("noise-free (model error only)", LSBNoise(0)),
    )
    for label, noise in scenarios:
        rng = np.random.default_rng(args.seed)
        table = {
            p: {t: evaluate(bands, p, t, noise, rng, args.trials) for t in TESTS} for p in PRIORS
        }
        print_table(label, table)
        head = evaluate(bands, HEADLINE[0], HEADLINE[1], noise, rng, args.trials)
        print(
            f"headline: prior {HEADLINE[0]}, test {HEADLINE[1]}: mean {head['mean_dE00']:.3f}, "
            f"max {head['max_dE00']:.3f} (targets {TARGET_MEAN} / {TARGET_MAX})"
        )
        results[label] = {"table": table, "headline": head}
    rng = np.random.default_rng(args.seed)
    results["estimators"] = estimator_rows(bands, rng, args.trials)
    print("\nestimators on the headline split (camera noise):")
    for m, r in results["estimators"].items():
        print(f"  {m:<9} mean {r['mean_dE00']:.3f}  max {r['max_dE00']:.3f}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=1))
    print(f"\nwrote {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
