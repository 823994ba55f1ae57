"""Typed, validated parameters of the spectral registries: illuminants, priors, noise.

A settings file, a command-line flag or a GUI widget names an illuminant as text
(``"D65"``, ``"blackbody:3200"``, ``"spd.csv"``), a prior as ``"ohta"`` or
``"markov:0.99"``, and the noise of the estimation as ``"camera"``, a variance or
``"snr:<dB>"``. These classes parse such text once, check it against the registry
(names, formula ranges) and describe the ranges and defaults, so that no caller parses
the small syntax again or keeps its own copy of a range: the GUI's CCT slider and ρ spin
box take their limits from :data:`ILLUMINANT_FORMULAS` and :data:`MARKOV_RHO`.

``IlluminantSpec`` and ``PriorSpec`` are ``str`` subclasses: they compare, hash and
serialise as their canonical text, so they pass unchanged wherever a name is accepted.
Parsing checks syntax and ranges only; loading a file's content happens at use.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from spectral.core.errors import SpectralError


@dataclass(frozen=True)
class Formula:
    """A parametric illuminant ``<prefix>:<kelvin>``: its valid range and the GUI's slider range (K)."""

    prefix: str
    label: str
    valid_k: tuple[float, float]
    slider_k: tuple[float, float]
    default_k: float

    def check(self, kelvin: float, text: str) -> float:
        lo, hi = self.valid_k
        if not math.isfinite(kelvin) or not lo <= kelvin <= hi:
            raise SpectralError(f"illuminant {text!r}: {self.label} must be in [{lo:g}, {hi:g}] K, "
                                f"got {kelvin:g}")
        return kelvin


def _formulas() -> dict[str, Formula]:
    from spectral.core.illuminants import BLACKBODY_RANGE_K, DAYLIGHT_RANGE_K

    return {
        "blackbody": Formula("blackbody:", "blackbody temperature", BLACKBODY_RANGE_K, (1000.0, 20000.0),
                             3200.0),
        "d": Formula("D:", "CIE daylight CCT", DAYLIGHT_RANGE_K, (4000.0, 25000.0), 6500.0),
    }


#: formula key (lower-case prefix) -> :class:`Formula`
ILLUMINANT_FORMULAS: dict[str, Formula] = _formulas()


@lru_cache(maxsize=1)
def _registry_names() -> frozenset:
    """Exact names of colour-science's illuminants and light sources (reference data)."""
    import colour

    return frozenset(colour.SDS_ILLUMINANTS) | frozenset(colour.SDS_LIGHT_SOURCES)


def _named_illuminant(text: str) -> bool:
    """A registry name: exact (fast), else as colour's canonical mappings match (spelling variants)."""
    if text in _registry_names():
        return True
    import colour

    return text in colour.SDS_ILLUMINANTS or text in colour.SDS_LIGHT_SOURCES


class IlluminantSpec(str):
    """An illuminant: a colour-science name, ``blackbody:<K>``, ``D:<CCT>`` or an SPD file path.

    Attributes
    ----------
    kind : "named", "formula", "basis" (``mallett2019:R|G|B``) or "file"
    formula : the :class:`Formula` of a formula spec, else None
    kelvin : its temperature (K), else None
    """

    kind: str
    formula: Formula | None
    kelvin: float | None

    def __new__(cls, text) -> IlluminantSpec:
        if isinstance(text, IlluminantSpec):
            return text
        if isinstance(text, os.PathLike):
            text = os.fspath(text)
        if not isinstance(text, str) or not text:
            raise SpectralError(f"illuminant must be a name or a file path, got {text!r}")
        self = super().__new__(cls, text)
        self.kind, self.formula, self.kelvin = _classify_illuminant(text)
        return self

    @classmethod
    def from_formula(cls, key: str, kelvin: float) -> IlluminantSpec:
        """``blackbody:3200`` from ("blackbody", 3200)."""
        return cls(f"{ILLUMINANT_FORMULAS[key].prefix}{kelvin:g}")


def _classify_illuminant(text: str) -> tuple[str, Formula | None, float | None]:
    from spectral.core.illuminants import FILE_SUFFIXES, RGB_BASIS_COMPONENTS, RGB_BASIS_PREFIX

    if text in _registry_names():
        return "named", None, None
    prefix, _, arg = text.partition(":")
    if prefix.lower() == RGB_BASIS_PREFIX:
        if arg.upper() not in RGB_BASIS_COMPONENTS:
            raise SpectralError(f"illuminant {text!r}: component must be one of "
                                f"{', '.join(RGB_BASIS_COMPONENTS)}, got {arg!r}")
        return "basis", None, None
    formula = ILLUMINANT_FORMULAS.get(prefix.lower())
    if formula is not None and arg:
        try:
            kelvin = float(arg)
        except ValueError as exc:
            raise SpectralError(f"illuminant {text!r}: temperature {arg!r} is not a number") from exc
        return "formula", formula, formula.check(kelvin, text)
    if _named_illuminant(text):  # a spelling colour's canonical mapping accepts ("d65")
        return "named", None, None
    if Path(text).suffix.lower() in FILE_SUFFIXES or Path(text).exists():
        return "file", None, None
    raise SpectralError(
        f"unknown illuminant {text!r}: not a colour-science illuminant or light source, "
        "not 'blackbody:<K>', 'D:<CCT>' or 'mallett2019:R|G|B', and not a .csv/.json/.spdx file"
    )


@dataclass(frozen=True)
class Parameter:
    """A numeric parameter of a registry entry: range (inclusive low, exclusive high), default, step."""

    label: str
    low: float
    high: float
    default: float
    step: float


#: ρ of the ``markov:<rho>`` prior (per grid sample)
MARKOV_RHO = Parameter("Markov ρ", 0.0, 1.0, 0.99, 0.005)


class PriorSpec(str):
    """A prior of the estimation: a registry name, ``markov:<rho>``, ``a+b`` sets, or a CSV path.

    Attributes
    ----------
    kind : "named", "markov", "union", "file" or "sample" (the material's own spectra)
    rho : ρ of a Markov prior, else None
    """

    kind: str
    rho: float | None

    def __new__(cls, text) -> PriorSpec:
        if isinstance(text, PriorSpec):
            return text
        if isinstance(text, os.PathLike):
            text = os.fspath(text)
        if not isinstance(text, str) or not text:
            raise SpectralError(f"prior must be a name or a file path, got {text!r}")
        self = super().__new__(cls, text)
        self.kind, self.rho = _classify_prior(text)
        return self

    @classmethod
    def markov(cls, rho: float) -> PriorSpec:
        return cls(f"markov:{rho:g}")


def _classify_prior(text: str) -> tuple[str, float | None]:
    from spectral.estimation.priors import PRIORS, REFLECTANCE_SETS, SAMPLE_PRIOR

    if text.startswith("markov:"):
        try:
            rho = float(text.partition(":")[2])
        except ValueError as exc:
            raise SpectralError(f"markov prior: {text!r} is not 'markov:<rho>'") from exc
        if not MARKOV_RHO.low <= rho < MARKOV_RHO.high:
            raise SpectralError(f"markov prior: rho must be in [0, 1), got {rho:g}")
        return "markov", rho
    if text in PRIORS:
        return "named", None
    if text == SAMPLE_PRIOR:
        return "sample", None
    if os.path.isfile(text):
        return "file", None
    parts = [p.strip() for p in text.split("+")]
    if len(parts) > 1 and all(p in REFLECTANCE_SETS or os.path.isfile(p) for p in parts):
        return "union", None
    raise SpectralError(
        f"unknown prior {text!r}; known: {', '.join(PRIORS)}, 'markov:<rho>', "
        "combinations 'a+b' of reflectance sets, or a CSV file path"
    )


@dataclass(frozen=True)
class NoiseSpec:
    """Noise of the estimation: the camera's model, a variance (squared signal units) or an SNR.

    ``kind`` "camera" (the band model's noise at mid-scale signal), "variance" (``value`` ≥ 0)
    or "snr" (``value`` dB). JSON: ``"camera"``, a number, or ``"snr:<dB>"``.
    """

    kind: str = "camera"
    value: float | None = None

    @classmethod
    def parse(cls, raw) -> NoiseSpec:
        if isinstance(raw, NoiseSpec):
            return raw
        if isinstance(raw, bool):
            raise SpectralError(f"noise must be 'camera', a variance >= 0 or 'snr:<dB>', got {raw!r}")
        if isinstance(raw, str) and raw.strip() == "camera":
            return cls()
        if isinstance(raw, str) and raw.startswith("snr:"):
            return cls("snr", _finite(raw[4:], raw))
        value = _finite(raw, raw)
        if value < 0:
            raise SpectralError(f"noise variance must be >= 0, got {value:g}")
        return cls("variance", value)

    def to_json(self):
        """The settings-file form: "camera", a number or "snr:<dB>"."""
        if self.kind == "camera":
            return "camera"
        return self.value if self.kind == "variance" else f"snr:{self.value:g}"

    def __str__(self) -> str:
        return str(self.to_json())


def _finite(raw, text) -> float:
    try:
        value = float(raw)
    except (TypeError, ValueError) as exc:
        raise SpectralError(f"noise must be 'camera', a variance >= 0 or 'snr:<dB>', got {text!r}") from exc
    if not math.isfinite(value):
        raise SpectralError(f"noise must be finite, got {text!r}")
    return value


def choice(registry, what: str):
    """A parser accepting only the keys of ``registry`` (estimators, interpolators, display methods)."""

    def parse(value) -> str:
        if not isinstance(value, str) or value not in registry:
            raise SpectralError(f"unknown {what} {value!r}; known: {', '.join(registry)}")
        return value

    parse.choices = tuple(registry)
    return parse
