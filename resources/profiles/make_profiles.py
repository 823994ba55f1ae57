"""Regenerate the bundled display profiles, spectral/display/profiles/*.json
(run: ``python resources/profiles/make_profiles.py``).

* ``six-primary``: a DESIGN MODEL of a Natural-Vision-style six-primary projector (two
  RGB projectors with split filters), since no measured six-primary SPDs are public:
  six Gaussian primaries (two blues, two greens, two reds; centres and FWHM below),
  scaled so that the white (all ones) is D65 with the smallest change from equal peak
  heights; black = white / 2000 (a 2000:1 projector); gamma 2.2; wired as two RGB
  projectors A = (R1, G1, B1), B = (R2, G2, B2).
* ``sRGB`` and ``P3``: reference monitors with the exact IEC 61966-2-1 / Display P3
  primaries and D65 white. Standards define chromaticities, not SPDs, so each primary
  is a base SPD times a smooth positive factor exp(b t + c t²) fitted so that its
  chromaticity is exact; the base is the measured CRT phosphor SPD of Brainard (1997)
  (from colour-science) for sRGB; P3's red is beyond the CRT phosphor, so P3 uses Gaussian
  primaries (LED/quantum-dot-like) with centre and FWHM fitted to the chromaticity, then
  the same exact fit; black 0; sRGB curve.
* ``apple-studio-display`` and ``crt-brainard-1997``: the measured primary SPDs that
  colour-science ships (``colour.MSDS_DISPLAY_PRIMARIES``), black 0 and gamma 2.2
  (assumed: the data has no tone or black measurement).
"""

from __future__ import annotations

import sys
from pathlib import Path

import colour
import numpy as np
from scipy.optimize import least_squares

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from spectral.core.colorimetry import spectra_to_XYZ  # noqa: E402
from spectral.core.wavelengths import WAVELENGTHS  # noqa: E402
from spectral.display.profile import PROFILES_DIR, DisplayProfile  # noqa: E402
from spectral.display.tone import ToneResponse  # noqa: E402

SIX_PRIMARIES = (  # name, centre nm, FWHM nm
    ("B1", 440.0, 30.0),
    ("B2", 475.0, 30.0),
    ("G1", 510.0, 30.0),
    ("G2", 545.0, 30.0),
    ("R1", 590.0, 30.0),
    ("R2", 635.0, 35.0),
)
CONTRAST = 2000.0
D65_xy = np.array([0.3127, 0.3290])
SRGB_xy = {"R": (0.64, 0.33), "G": (0.30, 0.60), "B": (0.15, 0.06)}
P3_xy = {"R": (0.680, 0.320), "G": (0.265, 0.690), "B": (0.150, 0.060)}


def _xy(spd: np.ndarray) -> np.ndarray:
    XYZ = spectra_to_XYZ(spd, WAVELENGTHS)
    return XYZ[:2] / XYZ.sum()


def _white_scales(spds: np.ndarray) -> np.ndarray:
    """Scales s (P,) with Σ s_k XYZ_k at D65 chromaticity, closest to equal (least norm change)."""
    C = spectra_to_XYZ(spds, WAVELENGTHS).T  # (3, P)
    target = colour.xy_to_XYZ(D65_xy) * C[1].sum()
    s0 = np.ones(len(spds))
    ds = np.linalg.lstsq(C, target - C @ s0, rcond=None)[0]
    s = s0 + ds
    if np.any(s <= 0):
        raise ValueError(f"no positive D65 scaling for these primaries: {s}")
    return s


def six_primary() -> DisplayProfile:
    spds = np.stack(
        [np.exp(-0.5 * ((WAVELENGTHS - c) / (w / 2.3548)) ** 2) for _, c, w in SIX_PRIMARIES]
    )
    spds *= _white_scales(spds)[:, None]
    return DisplayProfile(
        name="six-primary",
        wavelengths=WAVELENGTHS,
        primaries=spds,
        black=spds.sum(axis=0) / CONTRAST,
        tone=ToneResponse.gamma_all(2.2, 6),
        wiring={"kind": "dual-rgb", "map": [[4, 2, 0], [5, 3, 1]]},
        channel_names=tuple(n for n, _, _ in SIX_PRIMARIES),
        description="Design model of a six-primary projector (two RGB projectors with split "
        "filters): Gaussian primaries "
        + ", ".join(f"{n} {c:g}/{w:g} nm" for n, c, w in SIX_PRIMARIES)
        + f"; D65 white; {CONTRAST:g}:1; gamma 2.2. Not a measured device.",
    )


def _fit_xy(base: np.ndarray, xy: tuple[float, float], tol: float = 1e-7) -> np.ndarray:
    t = (WAVELENGTHS - 580.0) / 200.0

    def spd(p):
        return base * np.exp(p[0] * t + p[1] * t * t)

    res = least_squares(lambda p: (_xy(spd(p)) - xy) * 1e3, x0=[0.0, 0.0])
    if np.max(np.abs(_xy(spd(res.x)) - xy)) > tol:
        raise ValueError(f"cannot reach chromaticity {xy} from the base SPD")
    return spd(res.x)


def _measured(name: str) -> np.ndarray:
    msds = colour.MSDS_DISPLAY_PRIMARIES[name].copy().align(colour.SpectralShape(380, 780, 5))
    return np.clip(np.asarray(msds.values, float).T, 0.0, None)  # (3, M) R G B; noise < 0 clipped


def _gaussians(peaks) -> np.ndarray:
    return np.stack([np.exp(-0.5 * ((WAVELENGTHS - c) / (w / 2.3548)) ** 2) for c, w in peaks])


#: P3 needs purer primaries than the CRT phosphors reach: Gaussian primaries whose centre and
#: FWHM (nm; starting guesses here) are fitted to the exact chromaticity
#: P3 red (0.680, 0.320) has z = 0, a hair outside the real spectral locus (z(615 nm) =
#: 1.8e-4): the closest physical spectrum is accepted within this xy distance
XY_TOL_P3 = 5e-4
P3_GUESS = ((618.0, 6.0), (535.0, 40.0), (455.0, 25.0))


def _fit_gaussian(xy, guess) -> np.ndarray:
    """Gaussian (centre, FWHM) plus a small flat pedestal (for colours on the locus' edge)."""

    def spd(p):
        return _gaussians([p[:2]])[0] + p[2]

    def resid(p):
        return (_xy(spd(p)) - xy) * 1e3

    res = least_squares(resid, x0=[*guess, 1e-3], bounds=([400.0, 2.0, 0.0], [700.0, 150.0, 0.2]))
    if np.max(np.abs(resid(res.x))) > XY_TOL_P3 * 1e3:
        raise ValueError(f"no Gaussian reaches chromaticity {xy}")
    return spd(res.x)


def _p3_bases() -> np.ndarray:
    return np.stack([_fit_gaussian(P3_xy[k], g) for k, g in zip("RGB", P3_GUESS, strict=True)])


def reference_monitor(
    name: str, xy: dict, base: np.ndarray, description: str, tol: float = 1e-7
) -> DisplayProfile:
    spds = np.stack([_fit_xy(b, xy[k], tol) for b, k in zip(base, "RGB", strict=True)])
    C = spectra_to_XYZ(spds, WAVELENGTHS).T
    spds *= np.linalg.solve(C, colour.xy_to_XYZ(D65_xy))[:, None]
    return DisplayProfile(
        name=name,
        wavelengths=WAVELENGTHS,
        primaries=spds,
        black=np.zeros_like(WAVELENGTHS),
        tone=ToneResponse("sRGB"),
        wiring={"kind": "rgb"},
        channel_names=("R", "G", "B"),
        description=description,
    )


def measured_rgb(name: str, file_name: str) -> DisplayProfile:
    spds = _measured(name)
    return DisplayProfile(
        name=file_name,
        wavelengths=WAVELENGTHS,
        primaries=spds,
        black=np.zeros_like(WAVELENGTHS),
        tone=ToneResponse.gamma_all(2.2, 3),
        wiring={"kind": "rgb"},
        channel_names=("R", "G", "B"),
        units="W sr-1 m-2 nm-1",
        description=f"Measured primary SPDs '{name}' from colour-science "
        "(colour.MSDS_DISPLAY_PRIMARIES); black 0 and gamma 2.2 assumed.",
    )


def main() -> None:
    profiles = {
        "six-primary": six_primary(),
        "sRGB": reference_monitor(
            "sRGB",
            SRGB_xy,
            _measured("Typical CRT Brainard 1997"),
            "sRGB reference monitor (IEC 61966-2-1 "
            "primaries, D65 white, sRGB curve); SPDs: CRT phosphors "
            "(Brainard 1997) reshaped to the exact chromaticities.",
        ),
        "P3": reference_monitor(
            "P3",
            P3_xy,
            _p3_bases(),
            "Display P3 monitor (P3 primaries, "
            "D65 white, sRGB curve); SPDs: Gaussians with centre and width "
            "fitted to the chromaticities (red within 5e-4 in xy: the "
            "standard's red is a hair outside the spectral locus).",
            tol=XY_TOL_P3,
        ),
        "apple-studio-display": measured_rgb("Apple Studio Display", "apple-studio-display"),
        "crt-brainard-1997": measured_rgb("Typical CRT Brainard 1997", "crt-brainard-1997"),
    }
    for name, p in profiles.items():
        p.save(PROFILES_DIR / f"{name}.json")
        print(f"{name}: white xy {np.round(_xy(p.black + p.primaries.sum(0)), 4)}")


if __name__ == "__main__":
    main()
