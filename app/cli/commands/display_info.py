"""``spectracad display-info PROFILE``: gamut, Pointer coverage and metamerism of a display.

PROFILE is a bundled name (``six-primary``, ``sRGB``, ``P3``, ``apple-studio-display``,
``crt-brainard-1997``) or a display profile JSON file. Metamerism: the 24 ColorChecker
patches under D65, matched under the CIE 1931 2° observer, ΔE00 under the others.
"""

from __future__ import annotations

import json

import numpy as np

from app.cli import values as V


def register(sub) -> None:
    p = sub.add_parser(
        "display-info", help="print a display profile's gamut and metamerism", description=__doc__
    )
    p.add_argument("profile", help="bundled profile name or FILE.json")
    p.add_argument(
        "--reference", default="sRGB", help="gamut volume reference (default: %(default)s)"
    )
    p.add_argument(
        "--samples", type=V.int_in(1, 1_000_000), default=2000,
        help="round-trip colours (default: %(default)s)"
    )
    p.add_argument("--json", help="also write the figures to this JSON file")
    p.set_defaults(func=run)


def display_figures(profile, reference: str = "sRGB", samples: int = 2000) -> dict:
    """All figures of ``display-info`` as a plain dict (numbers rounded for printing)."""
    from spectral.display.methods import DISPLAY_METHODS
    from spectral.display.metrics import (
        gamut_volume_ratio,
        observer_metamerism,
        pointer_coverage,
        round_trip_delta_E,
    )

    white = profile.white
    meta = observer_metamerism(profile)
    out = {
        "name": profile.name,
        "primaries": profile.n_primaries,
        "channels": list(profile.channel_names),
        "wiring": profile.wiring,
        "additive": profile.additive,
        "tone": profile.tone.kind,
        "white_xy": (white[:2] / white.sum()).round(4).tolist(),
        "peak_luminance_cd_m2": profile.peak_luminance(),
        "contrast": None if profile.black_XYZ()[1] <= 0 else round(100.0 / profile.black_XYZ()[1]),
        f"gamut_volume_vs_{reference}": round(gamut_volume_ratio(profile, reference), 3),
        "pointer_coverage": round(pointer_coverage(profile), 4),
        "metamerism_in_gamut": f"{int(meta['in_gamut'].sum())}/{meta['in_gamut'].size}",
        "methods": {},
    }
    for m in DISPLAY_METHODS:
        dE = round_trip_delta_E(profile, m, n=samples)
        out["methods"][m] = {
            "round_trip_dE00_mean": float(dE.mean()),
            "round_trip_dE00_max": float(dE.max()),
            "metamerism_dE00_mean": {o: float(v.mean()) for o, v in meta[m].items()},
            "metamerism_dE00_max": {o: float(v.max()) for o, v in meta[m].items()},
        }
    return out


def _print(fig: dict, reference: str) -> None:
    print(
        f"display {fig['name']}: {fig['primaries']} primaries {', '.join(fig['channels'])}; "
        f"wiring {fig['wiring']['kind']}; tone {fig['tone']}; additive {fig['additive']}"
    )
    lum = fig["peak_luminance_cd_m2"]
    print(
        f"white xy {fig['white_xy']}"
        + (f", {lum:.0f} cd/m²" if lum else "")
        + (f", contrast {fig['contrast']}:1" if fig["contrast"] else ", black 0")
    )
    print(f"gamut volume (CIELAB) vs {reference}: {fig[f'gamut_volume_vs_{reference}']:.3f}")
    print(f"Pointer's real-surface gamut covered: {100 * fig['pointer_coverage']:.1f} %")
    obs = list(next(iter(fig["methods"].values()))["metamerism_dE00_mean"])
    print(
        f"\nround trip (random in-gamut colours) and observer metamerism (ColorChecker/D65, "
        f"{fig['metamerism_in_gamut']} in gamut; matched under {obs[0]}), ΔE00 mean/max:"
    )
    print(f"{'method':18s} {'round trip':>16s} " + " ".join(f"{o:>16s}" for o in obs[1:]))
    for m, f in fig["methods"].items():
        rt = f"{f['round_trip_dE00_mean']:.4f}/{f['round_trip_dE00_max']:.4f}"
        mm = " ".join(
            f"{f['metamerism_dE00_mean'][o]:>8.3f}/{f['metamerism_dE00_max'][o]:<7.3f}"
            for o in obs[1:]
        )
        print(f"{m:18s} {rt:>16s} {mm}")


def run(args) -> int:
    from spectral.display.profile import DisplayProfile

    profile = DisplayProfile.load(args.profile)
    fig = display_figures(profile, args.reference, args.samples)
    _print(fig, args.reference)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(fig, f, indent=1, default=lambda o: np.asarray(o).tolist())
    return 0
