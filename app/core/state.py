"""Qt-free evented application state: the models the GUI's widgets bind to.

The render models are mirrored generically from the sections of the settings schema
(:mod:`app.core.settings`): one evented model per section with the section's fields and
defaults, plus a few fields the GUI alone needs (the open file's part list, the gamut
warning overlay). Nothing maps a field by hand: :meth:`AppState.to_settings` builds each
section from its model's fields, :meth:`AppState.apply_settings` sets each model from
its section.

Each model is a psygnal evented dataclass: assigning a field emits
``model.events.<field>(new_value)`` when the value changed, and ``model.events``
relays every field change. Widgets set one model value from a slot and update
themselves from the model inside a signal blocker. Values are changed only on the
GUI thread.
"""

from __future__ import annotations

import dataclasses
from dataclasses import MISSING, dataclass, field, fields

from psygnal import evented

from app.core.bookmarks import BookmarkModel
from app.core.settings import SECTIONS, RenderSettings, Section


def _copy_default(f: dataclasses.Field):
    if f.default is not MISSING:
        return field(default=f.default)
    return field(default_factory=f.default_factory)


def mirror(section_cls: type[Section], name: str, doc: str, extra=(), methods=None):
    """An evented dataclass with the fields (and defaults) of a settings section, plus ``extra``.

    ``extra``: (name, type, dataclasses.field) triples of GUI-only fields; ``methods``:
    helpers added to the class namespace.
    """
    spec = [(f.name, f.type, _copy_default(f)) for f in fields(section_cls)] + list(extra)
    cls = dataclasses.make_dataclass(name, spec, namespace={"__doc__": doc, **(methods or {})})
    cls.section = section_cls
    cls.__module__ = __name__
    return evented(cls)


def section_fields(model) -> dict:
    """The model's values of its section's fields."""
    return {f.name: getattr(model, f.name) for f in fields(model.section)}


def _material_of(self, part: str) -> str:
    return self.material_map.get(part, self.material)


def _set_material(self, part: str, material: str) -> None:
    self.material_map = {**self.material_map, part: material}


def _set_visible(self, part: str, visible: bool) -> None:
    hidden = set(self.hidden_parts)
    hidden.discard(part) if visible else hidden.add(part)
    self.hidden_parts = tuple(sorted(hidden))  # the schema's canonical order


SceneModel = mirror(
    SECTIONS["scene"], "SceneModel", "The open file, its parts, their materials and visibility.",
    extra=[("parts", tuple, field(default=())), ("part_colors", dict, field(default_factory=dict))],
    methods={"material_of": _material_of, "set_material": _set_material, "set_visible": _set_visible})
ViewModel = mirror(SECTIONS["view"], "ViewModel",
                   "Camera and image size of the spectral render (the viewport's pixel size).")
LightModel = mirror(SECTIONS["lights"], "LightModel", "Scene lights (plain LightSpec data).")
SpectralModel = mirror(SECTIONS["spectral"], "SpectralModel",
                       "Rendering illuminant and the estimation of spectra from band signals (G).")
DisplayModel = mirror(SECTIONS["display"], "DisplayModel",
                      "Display profile, conversion method and the gamut-warning overlay.",
                      extra=[("gamut_warning", bool, field(default=False))])
RenderQualityModel = mirror(SECTIONS["quality"], "RenderQualityModel",
                            "Render quality knobs set by hand (auto quality lays its changes over them).")


@evented
@dataclass
class ProbeModel:
    """The last probed pixel's data (:meth:`app.core.pipeline.Pipeline.probe`), or None."""

    result: dict | None = None


@evented
@dataclass
class QualityModel:
    """Render quality: "manual", or "auto" (:func:`app.core.quality.choose` picks the settings).

    ``changes`` are settings values laid over the other models' (whatever knobs the chooser
    returned, applied generically); ``report`` says why; ``busy`` while the chooser runs.
    """

    mode: str = "manual"
    target_de: float = 1.0
    changes: dict = field(default_factory=dict)
    report: str = ""
    busy: bool = False


class AppState:
    """All models of one main window; :meth:`to_settings` is the render request."""

    def __init__(self):
        self.scene = SceneModel()
        self.view = ViewModel()
        self.lights = LightModel()
        self.spectral = SpectralModel()
        self.display = DisplayModel()
        self.render_quality = RenderQualityModel()
        self.probe = ProbeModel()
        self.quality = QualityModel()
        self.bookmarks = BookmarkModel()  # named cameras (View ▸ Bookmarks), saved in a session

    @property
    def sections(self) -> dict:
        """Section name -> the model that mirrors it."""
        return {"scene": self.scene, "view": self.view, "lights": self.lights, "spectral": self.spectral,
                "display": self.display, "quality": self.render_quality}

    @property
    def render_models(self) -> tuple:
        """The models whose changes need a new render."""
        return tuple(self.sections.values())

    def to_settings(self) -> RenderSettings:
        return self.base_settings().with_(**self.quality.changes)

    def base_settings(self) -> RenderSettings:
        """The render request without the quality changes (what the auto chooser starts from)."""
        return RenderSettings(**{name: model.section(**section_fields(model))
                                 for name, model in self.sections.items()})

    def apply_settings(self, s: RenderSettings) -> None:
        """Set every model from saved settings (File ▸ Open settings, session restore)."""
        for name, model in self.sections.items():
            section = getattr(s, name)
            for f in fields(section):
                setattr(model, f.name, getattr(section, f.name))
        self.quality.changes = {}
