"""``spectracad info FILE.h5`` and ``spectracad import-brdf FILE.bsdf|FILE.mbsdf --out FILE.h5``.

``info`` prints a material file's schema summary: format version, grid, bands,
calibration, flags, provenance and the albedo at normal incidence. ``import-brdf``
converts an RGL EPFL tensor file or an NVIDIA MBSDF file to our band model (VMSC) and
writes a material file.
"""

from __future__ import annotations

import json

import numpy as np

from app.cli import values as V


def register(sub) -> None:
    p = sub.add_parser("info", help="summarise a measured material file (.h5)",
                       description="Print the schema summary of a material file.")
    p.add_argument("file", help="material file (.h5)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run_info)

    p = sub.add_parser("import-brdf", help="import an RGL .bsdf or NVIDIA .mbsdf BRDF",
                       description="Convert a foreign BRDF file to a material file (.h5).")
    p.add_argument("file", help="RGL EPFL tensor file (.bsdf) or NVIDIA MBSDF file (.mbsdf)")
    p.add_argument("--out", required=True, help="material file to write (.h5)")
    p.add_argument("--bands", default="default",
                   help="target band model: 'default' or a band-model JSON file")
    p.add_argument("--grid-step", type=V.float_in(1, 45, unit="degrees"), default=None,
                   help="regular grid step in degrees for .bsdf files (default: the adaptive "
                        "half/difference grid of the file's specular lobe)")
    p.set_defaults(func=run_import)


def summary(brdf) -> dict:
    """Plain-data summary of a MeasuredBRDF (what ``info`` prints)."""
    g = brdf.grid
    return {
        "name": brdf.name,
        "format_version": brdf.format_version,
        "grid": {"kind": g.kind, "shape": list(g.shape), "rule": g.rule,
                 "axes_deg": {n: [round(float(np.degrees(a[0])), 3),
                                  round(float(np.degrees(a[-1])), 3), int(a.size)]
                              for n, a in g.axes.items()}},
        "bands": {"n": brdf.n_bands,
                  "centers_nm": [round(float(c), 2) for c in brdf.band_centers_nm],
                  "wavelengths_nm": [float(brdf.band_wavelengths[0]),
                                     float(brdf.band_wavelengths[-1]),
                                     int(np.size(brdf.band_wavelengths))]},
        "signals": {"dtype": str(np.asarray(brdf.signals).dtype),
                    "min": float(np.min(brdf.signals)), "max": float(np.max(brdf.signals))},
        "calibration_scale": brdf.calibration_scale,
        "isotropic": brdf.isotropic,
        "reciprocal": brdf.reciprocal,
        "provenance": brdf.provenance,
        "albedo_normal_incidence": [round(float(a), 4) for a in brdf.albedo_estimate()],
    }


def _print_summary(s: dict) -> None:
    print(f"material   {s['name']}  (format {s['format_version']})")
    g = s["grid"]
    axes = ", ".join(f"{n} {lo:g}..{hi:g}° ({k})" for n, (lo, hi, k) in g["axes_deg"].items())
    print(f"grid       {g['kind']} {tuple(g['shape'])}: {axes}")
    if g.get("rule"):
        print(f"           {g['rule']}")
    b = s["bands"]
    print(f"bands      {b['n']}: " + " ".join(f"{c:g}" for c in b["centers_nm"]) + " nm"
          f"  (H on {b['wavelengths_nm'][0]:g}–{b['wavelengths_nm'][1]:g} nm, "
          f"{b['wavelengths_nm'][2]} samples)")
    sig = s["signals"]
    print(f"signals    {sig['dtype']}, {sig['min']:.4g} .. {sig['max']:.4g}; "
          f"calibration scale {s['calibration_scale']:g}")
    print(f"flags      isotropic={s['isotropic']} reciprocal={s['reciprocal']}")
    print("albedo     " + " ".join(f"{a:.3f}" for a in s["albedo_normal_incidence"])
          + "  (directional-hemispherical, θi = 0)")
    print("provenance")
    for key, value in sorted(s["provenance"].items()):
        text = str(value)
        if len(text) > PROVENANCE_WIDTH:  # exposure logs run to megabytes: --json has them whole
            text = text[:PROVENANCE_WIDTH] + f"… ({len(text)} characters; --json for all)"
        print(f"  {key}: {text}")


PROVENANCE_WIDTH = 160


def run_info(args) -> int:
    from spectral import MeasuredBRDF

    s = summary(MeasuredBRDF.load(args.file))
    if args.json:
        print(json.dumps(s, indent=1, default=str))
    else:
        _print_summary(s)
    return 0


def run_import(args) -> int:
    from spectral.brdf.importers import import_brdf
    from spectral.brdf.importers.rgb_source import target_bands

    bands = target_bands(args.bands)
    path = str(args.file)
    if path.lower().endswith(".bsdf"):
        from spectral.brdf.importers import load_rgl_bsdf

        brdf = load_rgl_bsdf(path, bands=bands, grid_step_deg=args.grid_step)
    else:
        brdf = import_brdf(path, bands=bands)
    brdf.save(args.out)
    albedo = brdf.albedo_estimate()
    print(f"wrote {args.out}: {brdf.grid.describe()}, {brdf.n_bands} bands, "
          f"albedo {albedo.min():.3f}..{albedo.max():.3f}")
    return 0
