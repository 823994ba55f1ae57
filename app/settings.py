"""Render settings: everything that defines one view, as plain JSON.

``spectracad render --settings view.json`` and the GUI's File ▸ Export ▸ Settings use
this, so a view exported from the GUI is reproduced exactly on the command line.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

FORMAT = "spectracad-settings"
VERSION = 1
#: wavelength grid steps the pipeline renders on (nm); 5 nm is ``spectral.WAVELENGTHS``
WAVELENGTH_STEPS = (1.0, 5.0, 10.0, 20.0)
DEFAULT_WAVELENGTH_STEP = 5.0


@dataclass(frozen=True)
class LightSpec:
    """A light as plain data: ``kind`` "directional" (direction it travels) or "point"."""

    kind: str = "directional"
    vector: tuple[float, float, float] = (-0.4, 0.5, -0.77)
    intensity: float = 1.0
    group: str = "key"


@dataclass(frozen=True)
class CameraSpec:
    """Camera as plain data; ``view`` frames the scene when eye/target are not given."""

    view: str = "iso"
    eye: tuple[float, float, float] | None = None
    target: tuple[float, float, float] | None = None
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov_deg: float = 30.0


@dataclass(frozen=True)
class RenderSettings:
    """One view of one part: geometry, materials, light, estimation, display."""

    part: str | None = None
    width: int = 640
    height: int = 480
    camera: CameraSpec = field(default_factory=CameraSpec)
    lights: tuple[LightSpec, ...] = (LightSpec(),)
    material: str = "red-satin"
    material_map: dict[str, str] = field(default_factory=dict)
    illuminant: str = "D65"
    group_illuminants: dict[str, str] = field(default_factory=dict)
    prior: str = "ohta"
    estimator: str = "wiener"
    noise: float | str = "camera"
    exposure: float = 1.0
    interpolation: str = "multilinear"
    pixel_fraction: float = 0.5
    display: str = "sRGB"
    display_method: str = "spectral"
    hidden_parts: tuple[str, ...] = ()
    wavelength_step: float = DEFAULT_WAVELENGTH_STEP

    def __post_init__(self):
        object.__setattr__(self, "wavelength_step", check_wavelength_step(self.wavelength_step))

    def to_json(self, path: str | Path | None = None) -> str:
        text = json.dumps({"format": FORMAT, "version": VERSION, **asdict(self)}, indent=2)
        if path is not None:
            Path(path).write_text(text + "\n")
        return text

    @classmethod
    def from_json(cls, path_or_text: str | Path) -> RenderSettings:
        p = Path(path_or_text) if not str(path_or_text).lstrip().startswith("{") else None
        try:
            data = json.loads(p.read_text() if p else str(path_or_text))
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"settings {path_or_text}: cannot read JSON: {exc}") from exc
        if data.pop("format", None) != FORMAT:
            raise ValueError(f"settings {path_or_text}: not a {FORMAT} file")
        data.pop("version", None)
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"settings: unknown keys {sorted(unknown)}")
        data["camera"] = CameraSpec(**_tuples(data.get("camera", {})))
        data["lights"] = tuple(LightSpec(**_tuples(d)) for d in data.get("lights", []))
        data["hidden_parts"] = tuple(data.get("hidden_parts", ()))
        return cls(**data)

    def with_(self, **changes) -> RenderSettings:
        return replace(self, **changes)


def check_wavelength_step(step) -> float:
    """``step`` (nm) as a float if it is one of :data:`WAVELENGTH_STEPS`, else a ValueError."""
    try:
        value = float(step)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"wavelength_step must be a number of nm, got {step!r}") from exc
    if value not in WAVELENGTH_STEPS:
        allowed = ", ".join(f"{s:g}" for s in WAVELENGTH_STEPS)
        raise ValueError(f"wavelength_step must be one of {allowed} nm, got {step!r}")
    return value


def _tuples(d: dict) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
