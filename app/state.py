"""Qt-free evented application state: the models the GUI's widgets bind to.

Each model is a psygnal evented dataclass: assigning a field emits
``model.events.<field>(new_value)`` when the value changed, and ``model.events``
relays every field change. Widgets set one model value from a slot and update
themselves from the model inside a signal blocker; the session turns the state into
a frozen :class:`~app.settings.RenderSettings` (:meth:`AppState.to_settings`) and
submits it to the render worker. Values are changed only on the GUI thread.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from psygnal import evented

from app.settings import CameraSpec, LightSpec, RenderSettings


@evented
@dataclass
class SceneModel:
    """The open file, its parts, their materials and visibility."""

    file: str | None = None
    parts: tuple[str, ...] = ()
    part_colors: dict[str, tuple] = field(default_factory=dict)
    material: str = "red-satin"
    material_map: dict[str, str] = field(default_factory=dict)
    hidden_parts: tuple[str, ...] = ()

    def material_of(self, part: str) -> str:
        return self.material_map.get(part, self.material)

    def set_material(self, part: str, material: str) -> None:
        self.material_map = {**self.material_map, part: material}

    def set_visible(self, part: str, visible: bool) -> None:
        hidden = set(self.hidden_parts)
        hidden.discard(part) if visible else hidden.add(part)
        self.hidden_parts = tuple(p for p in self.parts if p in hidden)


@evented
@dataclass
class SpectralModel:
    """Rendering illuminant and the estimation of spectra from band signals (G)."""

    illuminant: str = "D65"
    prior: str = "ohta"
    estimator: str = "wiener"
    noise: float | str = "camera"
    exposure: float = 1.0


@evented
@dataclass
class LightModel:
    """Scene lights (plain :class:`LightSpec` data)."""

    lights: tuple[LightSpec, ...] = (LightSpec(),)


@evented
@dataclass
class DisplayModel:
    """Display profile, conversion method and the gamut-warning overlay."""

    profile: str = "sRGB"
    method: str = "spectral"
    gamut_warning: bool = False


@evented
@dataclass
class ViewModel:
    """Camera and image size of the spectral render (the viewport's pixel size)."""

    camera: CameraSpec = field(default_factory=CameraSpec)
    width: int = 800
    height: int = 600


@evented
@dataclass
class ProbeModel:
    """The last probed pixel's data (:meth:`app.pipeline.Pipeline.probe`), or None."""

    result: dict | None = None


@evented
@dataclass
class QualityModel:
    """Render quality: "manual", or "auto" (:func:`app.quality.choose` picks the settings).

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
        self.spectral = SpectralModel()
        self.lights = LightModel()
        self.display = DisplayModel()
        self.view = ViewModel()
        self.probe = ProbeModel()
        self.quality = QualityModel()

    @property
    def render_models(self) -> tuple:
        """The models whose changes need a new render."""
        return self.scene, self.spectral, self.lights, self.display, self.view

    def to_settings(self) -> RenderSettings:
        return self.base_settings().with_(**self.quality.changes)

    def base_settings(self) -> RenderSettings:
        """The render request without the quality changes (what the auto chooser starts from)."""
        sc, sp, d, v = self.scene, self.spectral, self.display, self.view
        return RenderSettings(
            part=sc.file, width=v.width, height=v.height, camera=v.camera,
            lights=self.lights.lights, material=sc.material, material_map=dict(sc.material_map),
            illuminant=sp.illuminant, prior=sp.prior, estimator=sp.estimator, noise=sp.noise,
            exposure=sp.exposure, display=d.profile, display_method=d.method,
            hidden_parts=sc.hidden_parts,
        )

    def apply_settings(self, s: RenderSettings) -> None:
        """Set every model from saved settings (File ▸ Open settings, session restore)."""
        _assign(self.scene, file=s.part, material=s.material, material_map=dict(s.material_map),
                hidden_parts=s.hidden_parts)
        _assign(self.spectral, illuminant=s.illuminant, prior=s.prior, estimator=s.estimator,
                noise=s.noise, exposure=s.exposure)
        _assign(self.lights, lights=s.lights)
        _assign(self.display, profile=s.display, method=s.display_method)
        _assign(self.view, camera=s.camera, width=s.width, height=s.height)
        base = self.base_settings()  # what no other model holds goes into the quality changes
        self.quality.changes = {f.name: getattr(s, f.name) for f in fields(s)
                                if getattr(s, f.name) != getattr(base, f.name)}


def _assign(model, **values) -> None:
    names = {f.name for f in fields(model)}
    for key, value in values.items():
        if key not in names:
            raise AttributeError(f"{type(model).__name__} has no field {key!r}")
        setattr(model, key, value)
