"""``spectracad illuminants [--show SPEC [--csv]]``: list illuminant names, or summarise one SPD."""

from __future__ import annotations

SUMMARY_NM = (400, 450, 500, 550, 600, 650, 700)


def register(sub) -> None:
    p = sub.add_parser("illuminants", help="list illuminants or show one SPD", description=__doc__)
    p.add_argument(
        "--show", metavar="SPEC", help="a name, blackbody:<K>, D:<CCT> or a .csv/.json/.spdx file"
    )
    p.add_argument("--csv", action="store_true", help="with --show: print 'wavelength,value' rows")
    p.set_defaults(func=run)


def run(args) -> int:
    import spectral

    if args.show is None:
        print("\n".join(spectral.illuminant_names()))
        return 0
    wl = spectral.WAVELENGTHS
    spd = spectral.illuminant(args.show, wl)
    if args.csv:
        print("wavelength_nm,relative_power")
        print("\n".join(f"{w:g},{v:.6g}" for w, v in zip(wl, spd, strict=True)))
        return 0
    print("\n".join(summary_lines(args.show, wl, spd)))
    return 0


def summary_lines(spec: str, wl, spd) -> list[str]:
    """Human-readable summary: grid, normalisation, peak, chromaticity and CCT, samples."""
    import colour
    import numpy as np

    from spectral import colorimetry

    XYZ = colorimetry.illuminant_white_XYZ(spd, wl)
    xy = XYZ[:2] / XYZ.sum()
    uv = colour.xy_to_UCS_uv(xy)  # CIE 1960 UCS, the space of Ohno's CCT method
    cct, duv = (float(x) for x in colour.temperature.uv_to_CCT(uv, method="Ohno 2013"))
    samples = ", ".join(f"{n}: {np.interp(n, wl, spd):.4g}" for n in SUMMARY_NM)
    return [
        f"illuminant {spec}",
        f"grid        {wl[0]:g}-{wl[-1]:g} nm, {wl.size} samples (1 at 560 nm, or peak 1)",
        f"peak        {spd.max():.4g} at {wl[int(np.argmax(spd))]:g} nm",
        f"CIE 1931 xy {xy[0]:.4f}, {xy[1]:.4f}   CCT {cct:.0f} K (Duv {duv:+.4f})",
        f"samples     {samples}",
    ]
