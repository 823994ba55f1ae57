"""Render settings: the one schema of everything that defines a view (issue 11).

A knob is declared once, here: its section, type, parser (which checks the range),
default, documentation and the pipeline stage its change invalidates. The GUI's evented
models (:mod:`app.core.state`, mirrored generically from these sections), the pipeline
(:meth:`app.core.pipeline.Pipeline.update`), settings files and the docs table
(:mod:`app.core.settings_doc`) derive from it; CLI flag values pass through it.

Sections (frozen dataclasses)::

    RenderSettings
      scene     part, material, material_map, hidden_parts, floor, floor_albedo, walls, bounce,
                bounce_samples
      view      width, height, camera
      lights    sources (LightSpec, ...)
      spectral  illuminant, group_illuminants, prior, estimator, noise, exposure, wavelength_step
      display   profile, method
      quality   interpolation, pixel_fraction, spp, terminator, sampling

Fields of every section except the two whose names collide (``lights``, ``display``) are
also read flat (``settings.illuminant`` is ``settings.spectral.illuminant``), and
:meth:`RenderSettings.with_` takes flat names, so scripts written against the flat
settings of version 1 keep working. Settings files carry ``format`` and ``version``;
version-1 (flat) files are migrated on reading (:func:`migrate`).
"""

from __future__ import annotations

import difflib
import json
from dataclasses import MISSING, dataclass, field, fields, replace
from enum import StrEnum
from pathlib import Path

from app.core import settings_fields as P

FORMAT = "spectracad-settings"
VERSION = 3
#: wavelength grid steps the pipeline renders on (nm); 5 nm is ``spectral.WAVELENGTHS``
WAVELENGTH_STEPS = P.WAVELENGTH_STEPS
DEFAULT_WAVELENGTH_STEP = 5.0
check_wavelength_step = P.wavelength_step
SettingsError = P.SettingsError
LightSpec, CameraSpec = P.LightSpec, P.CameraSpec


class Stage(StrEnum):
    """The first pipeline stage a change re-runs (every later stage follows)."""

    LOAD = "load"
    TESSELLATE = "tessellate"
    RAYCAST = "raycast"
    SHADE = "shade"
    RELIGHT = "relight"
    DISPLAY = "display"


def knob(default, parse, invalidates: Stage, doc: str, *, type_: str, range_: str = ""):
    """A schema field: default, parser (raises ValueError naming the expectation), what it invalidates."""
    meta = {"parse": parse, "invalidates": invalidates, "doc": doc, "type": type_, "range": range_}
    if isinstance(default, (dict, list)):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)


class Section:
    """Base of the frozen sections: every field is parsed (and range-checked) at construction."""

    def __post_init__(self):
        problems = []
        for f in fields(self):
            try:
                object.__setattr__(self, f.name, f.metadata["parse"](getattr(self, f.name)))
            except (TypeError, ValueError) as exc:
                problems.append(f"{self.section_name}.{f.name}: {exc}")
        if problems:
            raise SettingsError("\n".join(problems))

    @property
    def section_name(self) -> str:
        return SECTION_NAMES[type(self)]

    def to_dict(self) -> dict:
        return {f.name: P.to_json(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True)
class SceneSection(Section):
    part: str | None = knob(None, P.optional_path, Stage.LOAD, "CAD file of the view", type_="path or null")
    material: str = knob("red-satin", P.name, Stage.SHADE, "material of every part not in material_map",
                         type_="material name or .h5 path")
    material_map: dict = knob({}, P.name_map, Stage.SHADE, "part name -> material", type_="{part: material}")
    hidden_parts: tuple = knob((), P.sorted_names, Stage.TESSELLATE, "parts not rendered (sorted)",
                               type_="[part, ...]")
    floor: bool = knob(False, P.flag, Stage.RAYCAST, "a floor under the part (booth floor, contact shadow)",
                       type_="bool")
    floor_albedo: float = knob(0.5, P.fraction, Stage.SHADE,
                               "the floor's (and walls') grey reflectance; with bounce a change also "
                               "ray casts (the bounce lights carry it)", type_="float", range_="[0, 1]")
    walls: bool = knob(False, P.flag, Stage.RAYCAST,
                       "back and side walls on the floor's edges, open towards −y (a booth's cabin; "
                       "with floor only)", type_="bool")
    bounce: bool = knob(False, P.flag, Stage.RAYCAST,
                        "one bounce of light off the floor and walls onto the part and each other "
                        "(virtual point lights, per group: still a relight)", type_="bool")
    bounce_samples: int = knob(1, P.bounce_samples, Stage.RAYCAST,
                               "floor/wall points per pass of the bounce, each a light per group",
                               type_="int", range_=f"1..{P.MAX_BOUNCE_SAMPLES}")


@dataclass(frozen=True)
class ViewSection(Section):
    width: int = knob(640, P.pixels, Stage.RAYCAST, "image width", type_="int px", range_="1–32768")
    height: int = knob(480, P.pixels, Stage.RAYCAST, "image height", type_="int px", range_="1–32768")
    camera: CameraSpec = knob(CameraSpec(), P.camera, Stage.RAYCAST,
                              "standard view or eye/target/up/fov (re-tessellates on a 2× footprint change)",
                              type_="CameraSpec", range_="view in cad.VIEW_NAMES or custom; fov (0, 180) °")


@dataclass(frozen=True)
class LightsSection(Section):
    sources: tuple = knob((LightSpec(),), P.lights, Stage.RAYCAST,
                          "directional, point, area and environment lights",
                          type_="[LightSpec, ...]",
                          range_="kind directional, point, rect (u, v), sphere (radius) or environment "
                                 "(file .exr/.hdr, rotation_deg); intensity ≥ 0")
    group_scale: dict = knob({}, P.group_scales, Stage.RELIGHT,
                             "light group -> intensity factor (0 switches a group off)",
                             type_="{group: float}", range_="≥ 0")

    def scale_of(self, group: str) -> float:
        return self.group_scale.get(group, 1.0)

    def __iter__(self):  # the flat settings of version 1 held the tuple itself
        return iter(self.sources)

    def __len__(self) -> int:
        return len(self.sources)

    def __getitem__(self, i):
        return self.sources[i]


@dataclass(frozen=True)
class SpectralSection(Section):
    illuminant: object = knob("D65", P.illuminant, Stage.RELIGHT, "illuminant of every light group",
                              type_="IlluminantSpec",
                              range_="registry name, blackbody:<K>, D:<CCT>, SPD file")
    group_illuminants: dict = knob({}, P.group_illuminants, Stage.RELIGHT, "light group -> illuminant",
                                   type_="{group: IlluminantSpec}")
    prior: object = knob("ohta", P.prior, Stage.RELIGHT, "prior of the estimation matrix G",
                         type_="PriorSpec", range_="spectral.prior_names(), markov:<ρ in [0,1)>, a+b, CSV")
    estimator: str = knob("wiener", P.estimator, Stage.RELIGHT, "estimation method of G",
                          type_="str", range_="spectral.ESTIMATORS")
    noise: object = knob("camera", P.noise, Stage.RELIGHT, "noise model of the estimation",
                         type_="NoiseSpec", range_="camera, variance ≥ 0, snr:<dB>")
    exposure: float = knob(1.0, P.positive, Stage.RELIGHT, "white at normal incidence -> Y = 100·exposure",
                           type_="float", range_="> 0, finite")
    wavelength_step: float = knob(DEFAULT_WAVELENGTH_STEP, P.wavelength_step, Stage.RELIGHT,
                                  "render wavelength grid step", type_="float nm", range_="1, 5, 10, 20")


@dataclass(frozen=True)
class DisplaySection(Section):
    profile: str = knob("sRGB", P.name, Stage.DISPLAY, "sRGB, P3, a bundled profile or a profile JSON",
                        type_="str", range_="spectral.display_profile_names(), sRGB, P3, .json path")
    method: str = knob("spectral", P.display_method, Stage.DISPLAY, "conversion to display signals",
                       type_="str", range_="spectral.DISPLAY_METHODS")


@dataclass(frozen=True)
class QualitySection(Section):
    interpolation: str = knob("multilinear", P.interpolation, Stage.SHADE, "BRDF table interpolation",
                              type_="str", range_="spectral.INTERPOLATORS")
    pixel_fraction: float = knob(0.5, P.positive, Stage.TESSELLATE,
                                 "tessellation chord error in pixels (footprint)", type_="float px",
                                 range_="> 0, finite")
    spp: int = knob(1, P.samples, Stage.RAYCAST,
                    "samples per pixel: passes, each with a pixel jitter (box filter) and one sample "
                    "of every area light", type_="int", range_="1..4096")
    terminator: bool = knob(True, P.flag, Stage.RAYCAST,
                            "shadow rays from the smooth surface the vertex normals imply (Hanika "
                            "2021): no jagged black terminator on coarse curved meshes; false: from "
                            "the flat triangle", type_="bool")
    sampling: str = knob("auto", P.light_sampling, Stage.SHADE,
                         "area and environment lights: "
                         + "; ".join(f"{k}: {v}" for k, v in P.LIGHT_SAMPLING.items()),
                         type_="str", range_=", ".join(P.LIGHT_SAMPLING))


SECTIONS = {"scene": SceneSection, "view": ViewSection, "lights": LightsSection, "spectral": SpectralSection,
            "display": DisplaySection, "quality": QualitySection}
SECTION_NAMES = {cls: name for name, cls in SECTIONS.items()}
#: for a section name given a plain value: the field that value is (``display="sRGB"``)
PRIMARY_FIELD = {"lights": "sources", "display": "profile"}
#: flat name (settings version 1) -> (section, field)
FLAT = {f.name: (name, f.name) for name, cls in SECTIONS.items() for f in fields(cls)
        if f.name not in SECTIONS}
FLAT.update({"display_method": ("display", "method")})


def _route(changes: dict) -> dict[str, tuple]:
    """Flat or section-keyed changes -> {section: (Section given or None, {field: value})}."""
    out: dict[str, tuple] = {}
    for key, value in changes.items():
        if key in SECTIONS and isinstance(value, SECTIONS[key]):
            out[key] = (value, out.get(key, (None, {}))[1])
            continue
        if key in SECTIONS:
            section, name = key, PRIMARY_FIELD.get(key, key)
        elif key in FLAT:
            section, name = FLAT[key]
        else:
            raise SettingsError(f"settings: unknown field {key!r}{_nearest(key, [*FLAT, *SECTIONS])}")
        out.setdefault(section, (None, {}))[1][name] = value
    return out


def _build(cls, base, changes: dict):
    if base is None:
        return cls(**changes)
    return replace(base, **changes) if changes else base


def _nearest(key: str, names) -> str:
    close = difflib.get_close_matches(str(key), list(names), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


@dataclass(frozen=True, init=False)
class RenderSettings:
    """One view of one part: the six sections. Build from sections, flat names, or both."""

    scene: SceneSection
    view: ViewSection
    lights: LightsSection
    spectral: SpectralSection
    display: DisplaySection
    quality: QualitySection

    def __init__(self, **values):
        routed = _route(values)
        for name, cls in SECTIONS.items():
            object.__setattr__(self, name, _build(cls, *routed.get(name, (None, {}))))

    def __getattr__(self, name: str):
        target = FLAT.get(name)
        if target is None:
            raise AttributeError(f"RenderSettings has no field {name!r}")
        return getattr(object.__getattribute__(self, target[0]), target[1])

    def with_(self, **changes) -> RenderSettings:
        """A copy with flat or section changes (``with_(illuminant="A", display="P3")``)."""
        routed = _route(changes)
        out = {}
        for name in SECTIONS:
            base, change = routed.get(name, (None, {}))
            out[name] = _build(SECTIONS[name], base or getattr(self, name), change)
        return RenderSettings(**out)

    def changed_sections(self, other: RenderSettings | None) -> set[str]:
        """Names of the sections that differ from ``other`` (all of them if None)."""
        if other is None:
            return set(SECTIONS)
        return {name for name in SECTIONS if getattr(self, name) != getattr(other, name)}

    def first_stage(self, other: RenderSettings | None) -> Stage | None:
        """The earliest stage a change from ``other`` re-runs (None: nothing changed)."""
        order = list(Stage)
        stages = []
        for name in self.changed_sections(other):
            mine, theirs = getattr(self, name), None if other is None else getattr(other, name)
            stages += [f.metadata["invalidates"] for f in fields(SECTIONS[name])
                       if theirs is None or getattr(mine, f.name) != getattr(theirs, f.name)]
        return min(stages, key=order.index) if stages else None

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION,
                **{name: getattr(self, name).to_dict() for name in SECTIONS}}

    def to_json(self, path: str | Path | None = None) -> str:
        text = json.dumps(self.to_dict(), indent=2)
        if path is not None:
            Path(path).write_text(text + "\n")
        return text

    @classmethod
    def from_dict(cls, data, source: str = "settings") -> RenderSettings:
        """Validated settings from a parsed document of any known version; one line per problem."""
        data = migrate(data, source)
        problems, sections = [], {}
        for name, section_cls in SECTIONS.items():
            body = data.get(name, {})
            if not isinstance(body, dict):
                problems.append(f"{source}: {name}: expected an object, got {type(body).__name__}")
                continue
            known = {f.name for f in fields(section_cls)}
            for key in sorted(set(body) - known):
                problems.append(f"{source}: {name}.{key}: unknown field{_nearest(key, known)}")
            try:
                sections[name] = section_cls(**{k: v for k, v in body.items() if k in known})
            except SettingsError as exc:
                problems += [f"{source}: {line}" for line in str(exc).splitlines()]
        for key in sorted(set(data) - set(SECTIONS) - {"format", "version"}):
            problems.append(f"{source}: {key}: unknown section{_nearest(key, SECTIONS)}")
        if problems:
            raise SettingsError("\n".join(problems))
        return cls(**sections)

    @classmethod
    def from_json(cls, path_or_text: str | Path) -> RenderSettings:
        text, source = P.read_document(path_or_text)
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, RecursionError) as exc:
            raise SettingsError(f"{source}: cannot read JSON: {exc}") from exc
        return cls.from_dict(data, source)

    @staticmethod
    def schema_rows() -> list[dict]:
        """The schema as table rows: section, field, type, range, default, invalidates, doc."""
        rows = []
        for name, cls in SECTIONS.items():
            for f in fields(cls):
                default = f.default if f.default is not MISSING else f.default_factory()
                rows.append({"section": name, "field": f.name, "type": f.metadata["type"],
                             "range": f.metadata["range"], "default": P.to_json(default),
                             "invalidates": str(f.metadata["invalidates"]), "doc": f.metadata["doc"]})
        return rows


def check_material_map(material_map: dict, part_names, source: str) -> None:
    """Refuse ``scene.material_map`` entries naming parts that ``source`` does not have.

    A misspelt part name would otherwise silently leave that part in the default material.
    """
    problems = [f"settings: scene.material_map.{name}: no part of that name in {source}"
                f"{_nearest(name, part_names)}" for name in sorted(set(material_map) - set(part_names))]
    if problems:
        raise SettingsError("\n".join(problems))


def knob_doc(section: str, name: str) -> str:
    """The documentation of field ``name`` of ``section`` (tooltips, help texts)."""
    return next(f.metadata["doc"] for f in fields(SECTIONS[section]) if f.name == name)


def migrate(data, source: str = "settings") -> dict:
    """A settings document of any known version as the current version's dict.

    Version 1 (flat keys, ``lights`` a list, ``display`` the profile) becomes sections.
    """
    if not isinstance(data, dict):
        raise SettingsError(f"{source}: expected a JSON object, got {type(data).__name__}")
    if data.get("format") != FORMAT:
        raise SettingsError(f"{source}: format: expected {FORMAT!r}, got {data.get('format')!r}")
    version = data.get("version", 1)
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= VERSION:
        raise SettingsError(f"{source}: version: expected an integer 1..{VERSION}, got {version!r}")
    if version >= 2:  # version 3 only added fields with defaults (floor, group_scale, spp; later
        # walls, bounce, bounce_samples: off by default, so an older file renders as before)
        return {**data, "version": VERSION}
    flat = {k: v for k, v in data.items() if k not in ("format", "version")}
    try:
        routed = _route(flat)
    except SettingsError as exc:
        raise SettingsError(f"{source}: {exc}") from None
    return {"format": FORMAT, "version": VERSION, **{name: change for name, (_, change) in routed.items()}}
