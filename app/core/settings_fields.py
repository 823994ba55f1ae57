"""Field types and parsers of the settings schema (:mod:`app.core.settings`).

Each parser takes a value as it comes from Python, JSON or a widget and returns the
canonical typed value, or raises ``ValueError`` saying what was expected. The spectral
ones delegate to ``spectral``'s registries and specs, which own names and ranges.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, fields, is_dataclass
from pathlib import Path

import numpy as np

import spectral
from spectral.core.specs import IlluminantSpec, NoiseSpec, PriorSpec, choice
from spectral.display.methods import DISPLAY_METHODS

WAVELENGTH_STEPS = (1.0, 5.0, 10.0, 20.0)
#: largest settings document read (bytes): a view is a few kB
MAX_DOCUMENT_BYTES = 1 << 20
#: largest samples per pixel a render takes (each is one pass: ray cast and shade)
MAX_SPP = 4096
#: bounce points per pass (``scene.bounce_samples``): each is one light per light group
MAX_BOUNCE_SAMPLES = 64
VIEW_NAMES = ("iso", "front", "back", "left", "right", "top", "bottom", "custom")


class SettingsError(ValueError):
    """Settings that do not fit the schema; one line per problem (file, field, expectation)."""


LIGHT_KINDS = ("directional", "point", "rect", "sphere", "environment")
#: light group prefix of an environment without one: groups "env:R", "env:G", "env:B" (RGB map)
ENVIRONMENT_GROUP = "env"
ENVIRONMENT_COMPONENTS = ("R", "G", "B")


@dataclass(frozen=True)
class LightSpec:
    """A light as plain data.

    ``kind`` "directional" (``vector``: the direction light travels), "point" (``vector``:
    position, mm), "rect" (``vector``: centre, ``u``/``v``: edge vectors, mm; emits on the
    side of u × v), "sphere" (``vector``: centre, ``radius`` mm) or "environment" (``file``:
    a lat-long ``.exr``/``.hdr``, RGB or spectral (Fichet et al. 2021 layout), ``rotation_deg``
    about +z; ``vector`` unused). ``intensity`` is the intensity at 1 m of a point or
    directional light, the radiance of an area light (relative units), the factor on an
    environment's radiance; ``group`` the light group whose spectrum it takes (an
    environment: the prefix of its groups ``<group>:R|G|B``, or ``<group>:S0`` .. for the K
    components a spectral EXR is split into, see ``spectral.io.spectral_environment``).
    """

    kind: str = "directional"
    vector: tuple[float, float, float] = (-0.4, 0.5, -0.77)
    intensity: float = 1.0
    group: str = "key"
    u: tuple[float, float, float] | None = None
    v: tuple[float, float, float] | None = None
    radius: float | None = None
    file: str | None = None
    rotation_deg: float | None = None

    @property
    def groups(self) -> tuple[str, ...]:
        """The light groups this light feeds: its group, or an environment's ``<group>:R|G|B``.

        Known from the spec alone, so an environment's are those of an RGB map; a spectral
        EXR's (``<group>:S0`` ..) depend on its split: ``Pipeline.light_groups()`` reads it.
        """
        if self.kind == "environment":
            return tuple(f"{self.group}:{c}" for c in ENVIRONMENT_COMPONENTS)
        return (self.group,)


@dataclass(frozen=True)
class CameraSpec:
    """Camera as plain data; ``view`` frames the scene when eye/target are not given."""

    view: str = "iso"
    eye: tuple[float, float, float] | None = None
    target: tuple[float, float, float] | None = None
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov_deg: float = 30.0


# ---------------------------------------------------------------------- scalars
def _number(value, what: str = "a number") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"expected {what}, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {value!r}")
    return value


def positive(value) -> float:
    value = _number(value, "a positive number")
    if value <= 0:
        raise ValueError(f"expected a positive number, got {value:g}")
    return value


#: the widest or tallest image (OpenEXR and our tiles handle more; memory is checked per render)
MAX_PIXELS_PER_SIDE = 32768


def pixels(value) -> int:
    if isinstance(value, bool) or not isinstance(value, int) and not (
            isinstance(value, float) and value.is_integer()):
        raise ValueError(f"expected a whole number of pixels, got {value!r}")
    if value < 1:
        raise ValueError(f"expected at least 1 pixel, got {value!r}")
    if value > MAX_PIXELS_PER_SIDE:
        raise ValueError(f"expected at most {MAX_PIXELS_PER_SIDE} pixels, got {value!r}")
    return int(value)


def wavelength_step(step) -> float:
    """``step`` (nm) as a float if it is one of :data:`WAVELENGTH_STEPS`."""
    try:
        value = float(step)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"wavelength_step must be a number of nm, got {step!r}") from exc
    if value not in WAVELENGTH_STEPS:
        allowed = ", ".join(f"{s:g}" for s in WAVELENGTH_STEPS)
        raise ValueError(f"wavelength_step must be one of {allowed} nm, got {step!r}")
    return value


def name(value) -> str:
    if isinstance(value, os.PathLike):
        value = os.fspath(value)
    if not isinstance(value, str) or not value:
        raise ValueError(f"expected a non-empty name, got {value!r}")
    return value


def optional_path(value) -> str | None:
    return None if value is None else name(value)


def name_map(value) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"expected an object of name -> name, got {type(value).__name__}")
    return {name(k): name(v) for k, v in value.items()}


def sorted_names(value) -> tuple:
    if isinstance(value, str) or not isinstance(value, (list, tuple, set, frozenset)):
        raise ValueError(f"expected a list of names, got {value!r}")
    return tuple(sorted({name(v) for v in value}))


# ---------------------------------------------------------------------- geometry
def _vector(value, what: str) -> tuple[float, float, float]:
    if isinstance(value, str) or not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"{what}: expected 3 numbers, got {value!r}")
    return tuple(_number(v, f"{what}: a number") for v in value)


def _from_mapping(cls, value, what: str):
    if isinstance(value, cls):
        value = asdict(value)
    if not isinstance(value, dict):
        raise ValueError(f"{what}: expected an object, got {type(value).__name__}")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(value) - known)
    if unknown:
        raise ValueError(f"{what}: unknown keys {unknown} (known: {', '.join(sorted(known))})")
    return value


def camera(value) -> CameraSpec:
    d = _from_mapping(CameraSpec, value, "camera")
    view = d.get("view", "iso")
    if view not in VIEW_NAMES:
        raise ValueError(f"camera.view: expected one of {', '.join(VIEW_NAMES)}, got {view!r}")
    fov = _number(d.get("fov_deg", 30.0), "camera.fov_deg: a number")
    if not 0 < fov < 180:
        raise ValueError(f"camera.fov_deg: expected (0, 180) degrees, got {fov:g}")
    opt = {k: None if d.get(k) is None else _vector(d[k], f"camera.{k}") for k in ("eye", "target")}
    return CameraSpec(view=view, up=_vector(d.get("up", (0.0, 0.0, 1.0)), "camera.up"), fov_deg=fov, **opt)


def light(value) -> LightSpec:
    d = _from_mapping(LightSpec, value, "light")
    kind = d.get("kind", "directional")
    if kind not in LIGHT_KINDS:
        raise ValueError(f"light.kind: expected one of {', '.join(LIGHT_KINDS)}, got {kind!r}")
    intensity = _number(d.get("intensity", 1.0), "light.intensity: a number")
    if intensity < 0:
        raise ValueError(f"light.intensity: expected >= 0, got {intensity:g}")
    shape = _environment(d) if kind == "environment" else _light_shape(kind, d)
    default_group = ENVIRONMENT_GROUP if kind == "environment" else "key"
    group = name(d.get("group", default_group))
    if ":" in group and kind == "environment":
        raise ValueError(f"light.environment: group is a prefix without ':', got {group!r}")
    return LightSpec(kind=kind, vector=_vector(d.get("vector", LightSpec.vector), "light.vector"),
                     intensity=intensity, group=group, **shape)


def _environment(d: dict) -> dict:
    """``file`` (an .exr/.hdr path; read at render) and ``rotation_deg`` of an environment."""
    from spectral.io.environment_maps import SUFFIXES

    extra = sorted(k for k in ("u", "v", "radius") if d.get(k) is not None)
    if extra:
        raise ValueError(f"light.environment: expected no {', '.join(extra)}")
    path = name(d["file"]) if d.get("file") is not None else None
    if path is None or Path(path).suffix.lower() not in SUFFIXES:
        raise ValueError(f"light.environment: expected a file {', '.join(SUFFIXES)}, got {path!r}")
    rotation = _number(d.get("rotation_deg") or 0.0, "light.rotation_deg: a number")
    return {"file": path, "rotation_deg": rotation}


def _light_shape(kind: str, d: dict) -> dict:
    """The shape fields an area light needs (and no others)."""
    stray = sorted(k for k in ("file", "rotation_deg") if d.get(k) is not None)
    if stray:
        raise ValueError(f"light.{kind}: {', '.join(stray)} belong to an environment light")
    given = {k for k in ("u", "v", "radius") if d.get(k) is not None}
    need = {"rect": {"u", "v"}, "sphere": {"radius"}}.get(kind, set())
    if given != need:
        want = " and ".join(sorted(need)) or "no u, v or radius"
        raise ValueError(f"light.{kind}: expected {want}, got {', '.join(sorted(given)) or 'none'}")
    if kind == "rect":
        u, v = _vector(d["u"], "light.u"), _vector(d["v"], "light.v")
        if float(np.linalg.norm(np.cross(u, v))) <= 0:
            raise ValueError("light.rect: u and v must span a rectangle (not parallel, not zero)")
        return {"u": u, "v": v}
    if kind == "sphere":
        return {"radius": positive(d["radius"])}
    return {}


def group_scales(value) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"expected an object of group -> scale, got {type(value).__name__}")
    out = {}
    for k, v in value.items():
        scale = _number(v, f"scale of group {k!r}: a number")
        if scale < 0:
            raise ValueError(f"scale of group {k!r}: expected >= 0, got {scale:g}")
        out[name(k)] = scale
    return out


#: how sampled lights (area, environment) are integrated (:mod:`app.core.mis`): name -> what it does
LIGHT_SAMPLING = {
    "auto": "mis for an area light wider than twice its distance to the part, "
            "light samples otherwise (the default)",
    "mis": "light samples combined with one BRDF sample per pixel by multiple importance sampling",
    "light": "light samples only",
}


def light_sampling(value) -> str:
    if value not in LIGHT_SAMPLING:
        raise ValueError(f"expected one of {', '.join(LIGHT_SAMPLING)}, got {value!r}")
    return value


def flag(value) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"expected true or false, got {value!r}")
    return value


def fraction(value) -> float:
    value = _number(value, "a number in [0, 1]")
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"expected a number in [0, 1], got {value:g}")
    return value


def samples(value) -> int:
    n = pixels(value) if not isinstance(value, bool) else None
    if n is None or n > MAX_SPP:
        raise ValueError(f"expected a whole number of samples in 1..{MAX_SPP}, got {value!r}")
    return n


def bounce_samples(value) -> int:
    n = pixels(value) if not isinstance(value, bool) else None
    if n is None or n > MAX_BOUNCE_SAMPLES:
        raise ValueError(f"expected a whole number of points in 1..{MAX_BOUNCE_SAMPLES}, got {value!r}")
    return n


def lights(value) -> tuple:
    if isinstance(value, (str, dict)) or not isinstance(value, (list, tuple)):
        raise ValueError(f"expected a list of lights, got {type(value).__name__}")
    return tuple(light(v) for v in value)


# ---------------------------------------------------------------------- spectral
def illuminant(value) -> IlluminantSpec:
    return IlluminantSpec(value)


def group_illuminants(value) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"expected an object of group -> illuminant, got {type(value).__name__}")
    return {name(k): IlluminantSpec(v) for k, v in value.items()}


def prior(value) -> PriorSpec:
    return PriorSpec(value)


def noise(value) -> NoiseSpec:
    return NoiseSpec.parse(value)


estimator = choice(spectral.ESTIMATORS, "estimator")
interpolation = choice(spectral.INTERPOLATORS, "interpolation")
display_method = choice(DISPLAY_METHODS, "display method")


# ---------------------------------------------------------------------- files
def to_json(value):
    """A field value in its settings-file form."""
    if isinstance(value, NoiseSpec):
        return value.to_json()
    if isinstance(value, str):
        return str(value)
    if is_dataclass(value):
        return {k: to_json(v) for k, v in asdict(value).items()}
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_json(v) for v in value]
    return value


def read_document(path_or_text) -> tuple[str, str]:
    """(text, source name) of a settings document given as JSON text or a path (bounded read)."""
    text = str(path_or_text)
    if text.lstrip().startswith(("{", "[")):
        return text, "settings"
    path = Path(text)
    try:
        if not path.is_file():
            raise SettingsError(f"{path}: not a regular file")
        if path.stat().st_size > MAX_DOCUMENT_BYTES:
            raise SettingsError(f"{path}: larger than {MAX_DOCUMENT_BYTES} bytes: not a settings file")
        return path.read_text(encoding="utf-8-sig"), str(path)
    except (OSError, UnicodeDecodeError) as exc:
        raise SettingsError(f"{path}: cannot read: {exc}") from exc
