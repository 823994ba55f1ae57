"""Display profiles: primaries' SPDs, black, tone, wiring (JSON: docs/formats.md, "Display profile").

Model (additive display)
------------------------
The emitted spectrum for drive signals s (P,) in [0, 1] is

    v(λ) = black(λ) + Σ_i tone_i(s_i) · primaries_i(λ)

with ``primaries_i`` the SPD the channel *adds* above black at full drive. SPDs are
in W sr⁻¹ m⁻² nm⁻¹ (``units = "W sr-1 m-2 nm-1"``) or any relative unit
(``units = "relative"``): conversions only use their shapes and ratios, because
display XYZ is normalised so that the display white (all signals 1) has Y = 100,
the same 0–100 scale as a rendered perfect white diffuser.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from spectral.colorimetry import spectra_to_XYZ
from spectral.display.tone import ToneResponse
from spectral.errors import SpectralError
from spectral.wavelengths import WAVELENGTHS, grid_step, resample, validate_spectrum

FORMAT = "spectracad-display-profile"
VERSION = 1
UNITS = ("relative", "W sr-1 m-2 nm-1")
WIRING_KINDS = ("6-channel", "rgb", "dual-rgb")
_ALIASES = {"srgb": "sRGB", "p3": "P3", "display p3": "P3", "displayp3": "P3", "six": "six-primary"}
_WHITE_RTOL = 5e-3


def _profiles_dir() -> Path:
    import resources

    return resources.ROOT / "profiles"


def display_profile_names() -> list[str]:
    """Names of the bundled profiles (file stems in resources/profiles/)."""
    return sorted(p.stem for p in _profiles_dir().glob("*.json"))


@dataclass(frozen=True, eq=False)
class DisplayProfile:
    """An additive display (see the module docstring for the model and units).

    Attributes
    ----------
    name : str
    wavelengths : (M,) nm, the grid of every spectrum here.
    primaries : (P, M) SPD each channel adds at full drive, above black.
    black : (M,) SPD at all-zero drive.
    tone : ToneResponse, per channel drive -> linear light.
    wiring : {"kind": "6-channel"} | {"kind": "rgb"}
        | {"kind": "dual-rgb", "map": [[0, 1, 2], [3, 4, 5]]}
    white : (3,) XYZ at all-ones drive, Y = 100 (computed; a value given must agree).
    additive : the additivity assumption (conversions always use the additive model).
    """

    name: str
    wavelengths: np.ndarray
    primaries: np.ndarray
    black: np.ndarray
    tone: ToneResponse
    wiring: dict = field(default_factory=lambda: {"kind": "6-channel"})
    white: np.ndarray | None = None
    additive: bool = True
    channel_names: tuple[str, ...] = ()
    units: str = "relative"
    description: str = ""

    def __post_init__(self):
        wl, prim = validate_spectrum(self.wavelengths, self.primaries, f"{self.name}: primaries")
        _, black = validate_spectrum(wl, self.black, f"{self.name}: black")
        if prim.ndim != 2 or prim.shape[0] < 3:
            raise SpectralError(f"{self.name}: need (P >= 3, M) primaries, got shape {prim.shape}")
        if black.shape != wl.shape:
            raise SpectralError(f"{self.name}: black must be ({wl.size},), got {black.shape}")
        grid_step(wl)
        for name, value in (("wavelengths", wl), ("primaries", prim), ("black", black)):
            value = value.copy()
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        self._check_tone_wiring()
        self._check_gamut()
        object.__setattr__(self, "white", self._checked_white())
        if not self.channel_names:
            object.__setattr__(self, "channel_names", tuple(f"P{i + 1}" for i in range(len(prim))))
        if len(self.channel_names) != len(prim) or self.units not in UNITS:
            raise SpectralError(
                f"{self.name}: {len(self.channel_names)} channel names for "
                f"{len(prim)} primaries, units {self.units!r} (known: {UNITS})"
            )

    # ------------------------------------------------------------------ checks
    def _check_tone_wiring(self) -> None:
        n = self.tone.n_channels()
        if n is not None and n != self.n_primaries:
            raise SpectralError(
                f"{self.name}: tone response has {n} channels, "
                f"profile has {self.n_primaries} primaries"
            )
        kind = self.wiring.get("kind")
        if kind not in WIRING_KINDS:
            raise SpectralError(f"{self.name}: wiring kind {kind!r} unknown; known: {WIRING_KINDS}")
        need = {"6-channel": 6, "rgb": 3}.get(kind)
        if need is not None and need != self.n_primaries:
            raise SpectralError(
                f"{self.name}: wiring {kind!r} needs {need} primaries, got {self.n_primaries}"
            )
        if kind == "dual-rgb":
            _check_dual_map(self.wiring.get("map"), self.n_primaries, self.name)

    def _check_gamut(self) -> None:
        C = self.primaries_XYZ()
        if np.any(C[:, 1] < 0) or np.any(np.linalg.norm(C, axis=1) <= 0):
            raise SpectralError(f"{self.name}: every primary needs visible output")
        if np.linalg.matrix_rank(C / np.linalg.norm(C, axis=1, keepdims=True), tol=1e-6) < 3:
            raise SpectralError(f"{self.name}: primaries span fewer than 3 colour dimensions")

    def _checked_white(self) -> np.ndarray:
        w = self.black_XYZ() + self.primaries_XYZ().sum(axis=0)
        if self.white is not None:
            given = np.asarray(self.white, float)
            if given.shape != (3,) or not np.allclose(given, w, rtol=_WHITE_RTOL, atol=0.05):
                raise SpectralError(
                    f"{self.name}: white XYZ {given.tolist()} disagrees with the "
                    f"primaries' sum {np.round(w, 3).tolist()}"
                )
        w.setflags(write=False)
        return w

    # -------------------------------------------------------------- colorimetry
    @property
    def n_primaries(self) -> int:
        return int(self.primaries.shape[0])

    @cached_property
    def k(self) -> float:
        """Scale: XYZ = k Σ v A Δλ gives the display white Y = 100."""
        total = self.black + self.primaries.sum(axis=0)
        y = float(spectra_to_XYZ(total, self.wavelengths)[1])
        if y <= 0:
            raise SpectralError(f"{self.name}: display white has no luminance")
        return 100.0 / y

    def spectra_to_XYZ(self, spectra: np.ndarray, observer: str = "CIE 1931 2°") -> np.ndarray:
        """XYZ (..., 3) on this display's scale of emitted spectra (..., M)."""
        return spectra_to_XYZ(spectra, self.wavelengths, observer, self.k)

    def primaries_XYZ(self, observer: str = "CIE 1931 2°") -> np.ndarray:
        """(P, 3) XYZ each primary adds at full drive (display scale, white Y = 100)."""
        return self._xyz(observer)[0].copy()

    def black_XYZ(self, observer: str = "CIE 1931 2°") -> np.ndarray:
        """(3,) XYZ of black (all signals 0)."""
        return self._xyz(observer)[1].copy()

    def _xyz(self, observer: str) -> tuple[np.ndarray, np.ndarray]:
        # cached per observer: the conversions ask for these on every call
        cache = self.__dict__.setdefault("_xyz_cache", {})
        if observer not in cache:
            cache[observer] = (
                self.spectra_to_XYZ(self.primaries, observer),
                self.spectra_to_XYZ(self.black, observer),
            )
        return cache[observer]

    def peak_luminance(self) -> float | None:
        """White luminance in cd/m² when the SPDs are radiometric, else None."""
        if self.units == "relative":
            return None
        return 683.0 * 100.0 / self.k  # k Σ v ȳ Δλ = 100 at white; 683 Σ v ȳ Δλ is cd/m²

    @cached_property
    def fingerprint(self) -> str:
        """Content hash: caches (LUTs, gamut geometry) key on it."""
        import hashlib

        h = hashlib.sha1()
        for arr in (self.wavelengths, self.primaries, self.black):
            h.update(np.ascontiguousarray(arr).tobytes())
        h.update(json.dumps(self.tone.to_json()).encode())
        return h.hexdigest()

    # --------------------------------------------------------------------- I/O
    @classmethod
    def load(cls, path_or_name, wavelengths: np.ndarray = WAVELENGTHS) -> DisplayProfile:
        """Read a profile from a JSON file or a bundled name (``display_profile_names()``).

        Spectra are resampled onto ``wavelengths``.
        """
        path = _resolve(path_or_name)
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise SpectralError(f"{path}: cannot read display profile ({exc})") from exc
        return from_json(doc, wavelengths, str(path))

    def save(self, path) -> Path:
        """Write the profile as JSON (docs/formats.md, "Display profile")."""
        path = Path(path)
        path.write_text(json.dumps(to_json(self), indent=1) + "\n", encoding="utf-8")
        return path

    @classmethod
    def from_measurements(cls, source, **kwargs) -> DisplayProfile:
        """Fit a profile to spectroradiometer ramps (:func:`.measurements.fit_profile`)."""
        from spectral.display.measurements import fit_profile

        return fit_profile(source, **kwargs)


def _check_dual_map(m, n: int, name: str) -> None:
    flat = np.asarray(m, dtype=object).ravel().tolist() if m is not None else []
    ok = (
        isinstance(m, list | tuple)
        and len(m) == 2
        and all(len(x) == 3 for x in m)
        and all(isinstance(i, int) and 0 <= i < n for i in flat)
        and len(set(flat)) == 6
    )
    if not ok:
        raise SpectralError(
            f"{name}: dual-rgb map must be two triples of distinct channel "
            f"indices in 0..{n - 1}, got {m!r}"
        )


def _resolve(path_or_name) -> Path:
    text = str(path_or_name)
    p = Path(text)
    if p.suffix.lower() == ".json" or p.exists():
        if not p.exists():
            raise FileNotFoundError(f"display profile not found: {p}")
        return p
    names = {n.lower(): n for n in display_profile_names()}
    key = _ALIASES.get(text.lower(), text).lower()
    if key not in names:
        raise SpectralError(
            f"unknown display profile {text!r}; bundled: "
            f"{', '.join(display_profile_names())}, or a FILE.json"
        )
    return _profiles_dir() / f"{names[key]}.json"


def _spectrum(pairs, wl: np.ndarray, what: str) -> np.ndarray:
    try:
        arr = np.asarray(pairs, float)
    except (TypeError, ValueError) as exc:
        raise SpectralError(f"{what}: expected [[wavelength, value], ...] ({exc})") from exc
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise SpectralError(f"{what}: expected [[wavelength, value], ...], got shape {arr.shape}")
    src, values = validate_spectrum(arr[:, 0], arr[:, 1], what)
    return resample(src, values, wl, what=what)


def from_json(doc: dict, wavelengths: np.ndarray = WAVELENGTHS, where: str = "profile"):
    """Build a :class:`DisplayProfile` from a parsed JSON document."""
    if doc.get("format") != FORMAT:
        raise SpectralError(
            f"{where}: not a display profile (format {doc.get('format')!r}, expected {FORMAT!r})"
        )
    if doc.get("version", 0) > VERSION:
        raise SpectralError(f"{where}: version {doc.get('version')} is newer than {VERSION}")
    try:
        prims = doc["primaries"]
        primaries = np.stack(
            [
                _spectrum(p["spd"], wavelengths, f"{where}: primary {p.get('name', i)}")
                for i, p in enumerate(prims)
            ]
        )
        return DisplayProfile(
            name=doc["name"],
            wavelengths=np.asarray(wavelengths, float),
            primaries=primaries,
            black=_spectrum(doc["black"], wavelengths, f"{where}: black"),
            tone=ToneResponse.from_json(doc["tone"]),
            wiring=dict(doc["wiring"]),
            white=doc.get("white_XYZ"),
            additive=bool(doc.get("additive", True)),
            channel_names=tuple(p.get("name", f"P{i + 1}") for i, p in enumerate(prims)),
            units=doc.get("units", "relative"),
            description=doc.get("description", ""),
        )
    except (KeyError, TypeError) as exc:
        raise SpectralError(f"{where}: missing or malformed entry ({exc!r})") from exc


def to_json(p: DisplayProfile) -> dict:
    """The JSON document of a profile (spectra as [[wavelength, value], ...])."""
    pairs = lambda v: np.column_stack([p.wavelengths, v]).round(10).tolist()  # noqa: E731
    return {
        "format": FORMAT,
        "version": VERSION,
        "name": p.name,
        "description": p.description,
        "units": p.units,
        "additive": p.additive,
        "wiring": p.wiring,
        "tone": p.tone.to_json(),
        "white_XYZ": np.round(p.white, 6).tolist(),
        "primaries": [
            {"name": n, "spd": pairs(v)} for n, v in zip(p.channel_names, p.primaries, strict=True)
        ],
        "black": pairs(p.black),
    }
