"""Illuminant spectral power distributions by name, formula or file.

``illuminant(spec)`` understands, in this order:

* a colour-science CIE illuminant (``"A"``, ``"D65"``, ``"FL11"``, ``"LED-B1"`` ...,
  :data:`colour.SDS_ILLUMINANTS`) or light source (``"Kinoton 75P"`` xenon arc ...,
  :data:`colour.SDS_LIGHT_SOURCES`);
* ``"blackbody:<K>"``: Planck's law at K kelvin (100–100 000 K);
* ``"D:<CCT>"``: CIE daylight (D series) at any correlated colour temperature,
  4000–25 000 K. Like the CIE, the nominal CCT is corrected by 1.4388/1.4380, so
  ``"D:6500"`` is D65 (whose true CCT is 6504 K) and ``"D:6504"`` is 4 K warmer;
* ``"mallett2019:R"``, ``":G"``, ``":B"``: the emission spectra of an RGB environment's
  components (:func:`rgb_basis`): Mallett & Yuksel's (2019) sRGB basis times D65;
* a :class:`SampledIlluminant`: an SPD given as samples, not by name (a spectral
  environment's component, :mod:`spectral.io.spectral_environment`); resampled linearly;
* a file: ``.csv`` / ``.txt`` (wavelength, value; header and ``#`` comments optional;
  comma, semicolon, tab or space separated), ``.json`` (``{"wavelengths": [...],
  "values": [...]}``, or a list of ``[wavelength, value]`` pairs, bare or under
  ``"data"``), or IES TM-27 ``.spdx`` XML (``SpectralData wavelength="..."`` elements).

Normalisation: every SPD is scaled to 1 at 560 nm (linearly interpolated on the
grid), so that magnitudes of different sources compare. An SPD with (almost) no
power at 560 nm (below 1e-3 of its peak: narrow LEDs, lasers) is scaled to a
peak of 1 instead. The result is relative: absolute irradiance is the light's
intensity ``s_l`` (DESIGN.md).

Results are cached by (spec, grid) (and file modification time); a
:class:`SampledIlluminant` is not (it is data: its owner keeps what it derives).
"""

from __future__ import annotations

import hashlib
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from spectral.core.errors import SpectralError
from spectral.core.text_io import read_small_json, read_small_text
from spectral.core.wavelengths import WAVELENGTHS, resample, validate_spectrum

NORMALISATION_NM = 560.0
#: below this fraction of the peak at 560 nm the SPD is normalised to its peak
PEAK_FALLBACK = 1e-3
BLACKBODY_RANGE_K = (100.0, 100_000.0)
DAYLIGHT_RANGE_K = (4000.0, 25_000.0)
#: CIE correction of the nominal CCT of the D series (c2 revised 1.4380 -> 1.4388 e-2 m K)
DAYLIGHT_CCT_FACTOR = 1.4388 / 1.4380
FILE_SUFFIXES = (".csv", ".txt", ".json", ".spdx")
#: prefix of the RGB basis illuminants and their components (``"mallett2019:R"``)
RGB_BASIS_PREFIX = "mallett2019"
RGB_BASIS_COMPONENTS = ("R", "G", "B")



@dataclass(frozen=True)
class SampledIlluminant:
    """An illuminant given as samples: a spec that carries its SPD.

    Parameters
    ----------
    name : label, e.g. ``"envspec:sky.exr#S0"``.
    wavelengths : (K,) nm, strictly increasing, K ≥ 2.
    values : (K,) ≥ 0, finite.

    Stored as read-only float64 copies. Equality and hashing use :attr:`digest` (SHA-256
    of the samples) and the name; ``str()`` is ``"<name>@<digest[:16]>"``, so keys built
    from it (the pipeline's memo) differ whenever the samples do.
    """

    name: str
    wavelengths: np.ndarray = field(compare=False, repr=False)
    values: np.ndarray = field(compare=False, repr=False)
    digest: str = field(init=False, default="")

    def __post_init__(self):
        wl, v = validate_spectrum(self.wavelengths, self.values, what=f"illuminant {self.name!r}")
        if v.ndim != 1:
            raise SpectralError(f"illuminant {self.name!r}: values must be (K,), got shape {v.shape}")
        for attr, arr in (("wavelengths", wl.copy()), ("values", v.copy())):
            arr.setflags(write=False)
            object.__setattr__(self, attr, arr)
        object.__setattr__(self, "digest", hashlib.sha256(wl.tobytes() + v.tobytes()).hexdigest())

    def __str__(self) -> str:
        return f"{self.name}@{self.digest[:16]}"


Spec = str | os.PathLike | SampledIlluminant


def illuminant(spec: Spec, wavelengths: np.ndarray = WAVELENGTHS) -> np.ndarray:
    """Relative SPD of an illuminant on a wavelength grid.

    Parameters
    ----------
    spec : name, ``"blackbody:<K>"``, ``"D:<CCT>"``, path of a CSV/JSON/.spdx file
        (see the module docstring) or a :class:`SampledIlluminant`.
    wavelengths : (M,) nm.

    Returns
    -------
    (M,) float64, 1 at 560 nm (or peak 1, see module docstring). A fresh copy.

    Raises
    ------
    SpectralError
        Unknown name, bad formula, unreadable or invalid file (non-increasing
        wavelengths, NaN, negative values, too little overlap with the grid).
    """
    wl = np.asarray(wavelengths, dtype=float)
    if isinstance(spec, SampledIlluminant):
        return normalise(resample(spec.wavelengths, spec.values, wl, what=f"illuminant {spec.name}"), wl)
    key = os.fspath(spec) if isinstance(spec, os.PathLike) else spec
    if not isinstance(key, str):
        raise SpectralError(f"illuminant spec must be a name or a path, got {type(spec).__name__}")
    stamp = _file_stamp(key)
    return _cached(key, tuple(wl.tolist()), stamp).copy()


def illuminant_names() -> list[str]:
    """Names for the GUI: CIE illuminants, then light sources, then formula examples.

    Built-ins that do not cover 380–780 nm (the truncated ISO 7589 weightings) are
    left out of the list (they still load by name, with an extrapolation warning).
    """
    import colour

    names = [n for n in colour.SDS_ILLUMINANTS if _covers_default(colour.SDS_ILLUMINANTS[n])]
    names += [n for n in colour.SDS_LIGHT_SOURCES if _covers_default(colour.SDS_LIGHT_SOURCES[n])]
    return names + ["blackbody:3200", "blackbody:5000", "D:5000", "D:6500", "D:9300"]


def _covers_default(sd) -> bool:
    return sd.shape.start <= WAVELENGTHS[0] and sd.shape.end >= WAVELENGTHS[-1]


def _file_stamp(key: str) -> float | None:
    """Modification time for file specs, so an edited file is re-read."""
    try:
        return os.stat(key).st_mtime if os.path.isfile(key) else None
    except (OSError, ValueError):
        return None


@lru_cache(maxsize=128)
def _cached(key: str, grid: tuple[float, ...], stamp: float | None) -> np.ndarray:
    wl = np.asarray(grid, dtype=float)
    spd = normalise(_load(key, wl), wl)
    spd.setflags(write=False)
    return spd


def _load(key: str, wl: np.ndarray) -> np.ndarray:
    import colour

    for registry in (colour.SDS_ILLUMINANTS, colour.SDS_LIGHT_SOURCES):
        if key in registry:
            sd = registry[key]
            return resample(sd.wavelengths, sd.values, wl, what=f"illuminant {key!r}")
    prefix, _, arg = key.partition(":")
    if prefix.lower() == RGB_BASIS_PREFIX:
        return rgb_basis(wl)[_basis_index(arg, key)]
    if prefix.lower() in _FORMULAS and arg:
        return _FORMULAS[prefix.lower()](_kelvin(arg, key), wl)
    if Path(key).suffix.lower() in FILE_SUFFIXES or Path(key).exists():
        src_wl, values = read_spd_file(key)
        return resample(src_wl, values, wl, what=f"illuminant file {key}")
    raise SpectralError(
        f"unknown illuminant {key!r}: not a colour-science illuminant or light source, "
        "not 'blackbody:<K>' or 'D:<CCT>', and not a .csv/.json/.spdx file"
    )


def rgb_basis(wavelengths: np.ndarray = WAVELENGTHS) -> np.ndarray:
    """(3, M) emission spectra of the R, G, B components of an RGB radiance: b_k(λ) · D65(λ).

    The stated upsampling of an RGB environment map: a pixel of linear sRGB (r, g, b)
    emits ``L(λ) = D65(λ) · (r b_R(λ) + g b_G(λ) + b b_B(λ))``, with b_k the three
    basis spectra of Mallett & Yuksel (2019), which sum to 1 at every wavelength. A
    reflectance ρ = Σ c_k b_k shows the sRGB colour c under D65, so this light seen on
    a white (or directly) shows c, and a grey map (r = g = b) is D65, the sRGB white.
    Unnormalised (D65 at its colour-science scale, 100 at 560 nm).

    References
    ----------
    Mallett, I., Yuksel, C. (2019). Spectral primary decomposition for rendering with
    sRGB reflectance. Eurographics Symposium on Rendering. doi:10.2312/sr.20191216
    """
    import colour
    from colour.recovery import MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019 as basis

    wl = np.asarray(wavelengths, dtype=float)
    d65 = colour.SDS_ILLUMINANTS["D65"]
    S = resample(d65.wavelengths, d65.values, wl, what="D65")
    return np.stack([resample(basis.wavelengths, basis.values[:, k], wl, what="Mallett 2019 basis") * S
                     for k in range(3)])


def rgb_basis_shares(wavelengths: np.ndarray = WAVELENGTHS, observer: str | None = None) -> np.ndarray:
    """(3,) luminance share Y(s_k) / Y(Σ_j s_j) of each :func:`rgb_basis` spectrum.

    The relight normalises every light group's illuminant to its own luminance (a white
    under it at unit irradiance gives Y = 100 · exposure), so a component group's factor
    must carry this share for the three to recombine to the map's colour: a grey map of
    irradiance E then gives Σ_k share_k · E = E, exactly D65 at E.
    """
    from spectral.core.colorimetry import DEFAULT_OBSERVER, cmfs

    wl = np.asarray(wavelengths, dtype=float)
    Y = rgb_basis(wl) @ cmfs(wl, observer or DEFAULT_OBSERVER)[:, 1]
    return Y / Y.sum()


def _basis_index(arg: str, key: str) -> int:
    if arg.upper() not in RGB_BASIS_COMPONENTS:
        raise SpectralError(f"illuminant {key!r}: component must be one of "
                            f"{', '.join(RGB_BASIS_COMPONENTS)}, got {arg!r}")
    return RGB_BASIS_COMPONENTS.index(arg.upper())


def normalise(spd: np.ndarray, wavelengths: np.ndarray) -> np.ndarray:
    """Scale an SPD (M,) to 1 at 560 nm, or to peak 1 if it is ~0 there."""
    spd = np.asarray(spd, dtype=float)
    peak = float(spd.max()) if spd.size else 0.0
    if not np.isfinite(peak) or peak <= 0:
        raise SpectralError("illuminant has no power on the wavelength grid (all zero)")
    at_ref = float(np.interp(NORMALISATION_NM, wavelengths, spd))
    return spd / (at_ref if at_ref >= PEAK_FALLBACK * peak else peak)


def _kelvin(text: str, key: str) -> float:
    try:
        value = float(text)
    except ValueError as exc:
        raise SpectralError(f"illuminant {key!r}: temperature {text!r} is not a number") from exc
    if not np.isfinite(value):
        raise SpectralError(f"illuminant {key!r}: temperature must be finite")
    return value


def _blackbody(kelvin: float, wl: np.ndarray) -> np.ndarray:
    import colour

    lo, hi = BLACKBODY_RANGE_K
    if not lo <= kelvin <= hi:
        raise SpectralError(f"blackbody temperature must be in [{lo:g}, {hi:g}] K, got {kelvin:g}")
    return np.asarray(colour.colorimetry.planck_law(wl * 1e-9, kelvin), dtype=float)


def _daylight(cct: float, wl: np.ndarray) -> np.ndarray:
    import colour

    lo, hi = DAYLIGHT_RANGE_K
    if not lo <= cct <= hi:
        raise SpectralError(f"CIE daylight CCT must be in [{lo:g}, {hi:g}] K, got {cct:g}")
    xy = colour.temperature.CCT_to_xy_CIE_D(cct * DAYLIGHT_CCT_FACTOR)
    sd = colour.sd_CIE_illuminant_D_series(xy)
    return resample(sd.wavelengths, sd.values, wl, what=f"D:{cct:g}")


_FORMULAS = {"blackbody": _blackbody, "d": _daylight}


# --- user files ---------------------------------------------------------------


def read_spd_file(path: Spec) -> tuple[np.ndarray, np.ndarray]:
    """Read and validate a tabulated SPD file (CSV, JSON or TM-27 .spdx).

    Returns
    -------
    (wavelengths (K,) nm, values (K,)), validated: strictly increasing wavelengths,
    finite non-negative values.
    """
    p = Path(path)
    readers = {".json": _read_json, ".spdx": _read_spdx}
    try:
        wl, values = readers.get(p.suffix.lower(), _read_csv)(p)
    except OSError as exc:
        raise SpectralError(f"cannot read illuminant file {p}: {exc}") from exc
    return validate_spectrum(wl, values, what=f"illuminant file {p.name}")


def _read_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    from spectral.core.spectra_io import read_multicolumn_csv

    _, wl, values = read_multicolumn_csv(path)
    return wl, values[0]


def _read_json(path: Path) -> tuple[np.ndarray, np.ndarray]:
    doc = read_small_json(path, "illuminant file")
    if isinstance(doc, dict) and "wavelengths" in doc and "values" in doc:
        return np.asarray(doc["wavelengths"], float), np.asarray(doc["values"], float)
    pairs = doc.get("data") if isinstance(doc, dict) else doc
    try:
        arr = np.asarray(pairs, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SpectralError(
            f"{path.name}: 'data' must be a list of [wavelength, value] pairs"
        ) from exc
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise SpectralError(
            f"{path.name}: expected {{'wavelengths': [...], 'values': [...]}} or a list of "
            f"[wavelength, value] pairs, got an array of shape {arr.shape}"
        )
    return arr[:, 0], arr[:, 1]


def _read_spdx(path: Path) -> tuple[np.ndarray, np.ndarray]:
    try:
        root = ET.fromstring(read_small_text(path, "illuminant file"))
    except ET.ParseError as exc:
        raise SpectralError(f"{path.name}: not valid TM-27 XML: {exc}") from exc
    # Namespace-agnostic: TM-27-14 files use a namespace, older ones do not.
    points = [e for e in root.iter() if e.tag.rsplit("}", 1)[-1] == "SpectralData"]
    if not points:
        raise SpectralError(f"{path.name}: no <SpectralData wavelength=...> elements")
    try:
        wl = [float(e.attrib["wavelength"]) for e in points]
        values = [float(e.text) for e in points]
    except (KeyError, TypeError, ValueError) as exc:
        raise SpectralError(
            f"{path.name}: SpectralData needs a numeric wavelength and value"
        ) from exc
    return np.asarray(wl), np.asarray(values)
