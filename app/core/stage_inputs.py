"""The inputs of the render stages: a scene under render settings, what they resolve to, memoised.

:class:`StageInputs` holds the one input, the :class:`~app.core.settings.RenderSettings`
(changed through :meth:`~StageInputs.update`, checked there: a bad name fails before any
render), and derives from it what the stages take: the render grid, camera, lights,
environment groups, materials, band model, H, G, illuminant SPDs, display profile, each
group's factor and the relight and projection matrices. Each is memoised in the shared
:class:`~app.core.memo.Memo`; nothing here renders. :class:`app.core.pipeline.Pipeline`
builds on it with the stages' caches and the render.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import cad
import spectral
from app.core import stages
from app.core.memo import Memo
from app.core.sample_priors import sample_prior_owners
from app.core.settings import CameraSpec, LightSpec, RenderSettings


class StageInputs:
    """A scene, its render settings and the stage inputs derived from them (memoised).

    Parameters
    ----------
    scene : cad.Scene
    settings : the render settings (default ``RenderSettings()``), checked as :meth:`update` does.
    memo : the memo of derived inputs (shared between pipelines of one scene); a new one if None.
    """

    def __init__(self, scene: cad.Scene, settings: RenderSettings | None = None, *,
                 memo: Memo | None = None):
        self.scene = scene
        self.memo = memo or Memo()
        self._camera_override = None  # an explicit cad.Camera (set_camera), until the view changes
        self._settings = RenderSettings()
        self.update(settings or RenderSettings())

    # ------------------------------------------------------------------ the one input
    @property
    def settings(self) -> RenderSettings:
        """The current settings (read-only: change them with :meth:`update`)."""
        return self._settings

    def update(self, settings: RenderSettings | None = None, **changes) -> None:
        """Take new settings (whole, or flat/section ``changes`` over the current ones).

        What changed is resolved now (materials, illuminants, display profile), so a bad
        name fails here and the pipeline keeps its previous settings; the stages whose
        inputs changed re-run at the next render (:meth:`app.core.pipeline.Pipeline.render`).
        """
        new = settings if settings is not None else self._settings
        if not isinstance(new, RenderSettings):
            raise TypeError(f"settings must be RenderSettings, got {type(new).__name__}")
        if changes:
            new = new.with_(**changes)
        changed = new.changed_sections(self._settings) if new is not self._settings else set()
        self._check(new, changed)
        if "view" in changed and new.camera != self._settings.camera:
            self._camera_override = None
        self._settings = new

    def _check(self, s: RenderSettings, changed: set[str]) -> None:
        wl = stages.wavelength_grid(s.wavelength_step)
        if "scene" in changed:
            for name in {s.material, *s.material_map.values()}:
                self._material(name)
        if "spectral" in changed:
            for spec in {s.illuminant, *s.group_illuminants.values()}:
                self._illuminant(spec, wl)
        if "display" in changed:
            self._profile(s.display.profile, wl)

    def set_illuminant(self, spec: str, group: str | None = None) -> None:
        """Illuminant of every light group, or of one group. Relight only."""
        self.update(**({"illuminant": spec, "group_illuminants": {}} if group is None else
                       {"group_illuminants": {**self.settings.group_illuminants, group: spec}}))

    def set_prior(self, prior: str, *, estimator: str | None = None, noise=None) -> None:
        """Prior (and optionally estimator and noise) of the estimation matrix G. Relight only."""
        optional = {"estimator": estimator, "noise": noise}
        self.update(prior=prior, **{k: v for k, v in optional.items() if v is not None})

    def set_material(self, material: str, part: str | None = None) -> None:
        """Material of every part, or of one named part. Re-shades, no ray casting."""
        if part is not None and part not in self.scene.part_names:
            raise ValueError(f"no part named {part!r}; parts: {', '.join(self.scene.part_names)}")
        self.update(**({"material": material, "material_map": {}} if part is None else
                       {"material_map": {**self.settings.material_map, part: material}}))

    def set_size(self, width: int, height: int) -> None:
        self.update(width=int(width), height=int(height))

    def set_camera(self, camera) -> None:
        """Use an explicit ``cad.Camera`` (its size is taken from the settings at render)."""
        self.update(camera=CameraSpec(view="custom", eye=tuple(map(float, camera.eye)),
                                      target=tuple(map(float, camera.target)),
                                      up=tuple(map(float, camera.up)), fov_deg=float(camera.fov_deg)))
        self._camera_override = camera

    def set_view(self, view: str) -> None:
        self.update(camera=CameraSpec(view=view, fov_deg=self.settings.camera.fov_deg))
        self._camera_override = None

    def set_lights(self, lights) -> None:
        """Lights as ``cad.DirectionalLight``/``cad.PointLight`` or :class:`LightSpec`."""
        self.update(lights=tuple(stages.light_to_spec(light) for light in lights))

    def set_display(self, profile: str, method: str = "spectral") -> None:
        """Display profile (bundled name, "sRGB", "P3" or a JSON path) and conversion method."""
        self.update(display=str(profile), display_method=method)

    def set_wavelength_step(self, step: float) -> None:
        """Render grid step (nm, one of ``settings.WAVELENGTH_STEPS``). Relight only."""
        self.update(wavelength_step=step)

    def set_exposure(self, exposure: float) -> None:
        self.update(exposure=float(exposure))

    def set_part_visible(self, part: str, visible: bool) -> None:
        hidden = set(self.settings.hidden_parts)
        hidden.discard(part) if visible else hidden.add(part)
        self.update(hidden_parts=tuple(hidden))

    # ------------------------------------------------------------------ memoised inputs
    def _material(self, name: str):
        if name in spectral.brdf.library.REGISTERED:  # registered objects may be replaced
            return spectral.brdf.library.REGISTERED[name]
        return self.memo.get("material", name, lambda: stages.material(name))

    def _illuminant(self, spec, wl: np.ndarray) -> np.ndarray:
        return self.memo.get("illuminant", (str(spec), float(wl[1] - wl[0])),
                             lambda: spectral.illuminant(spec, wl))

    def _profile(self, name: str, wl: np.ndarray):
        return self.memo.get("profile", (str(name), float(wl[1] - wl[0])),
                             lambda: stages.display_profile(name, wl))

    # ------------------------------------------------------------------ derived
    @property
    def wavelengths(self) -> np.ndarray:
        """The render grid (M,) nm: 380–780 nm at ``settings.wavelength_step``."""
        step = self.settings.wavelength_step
        return self.memo.get("grid", step, lambda: stages.wavelength_grid(step))

    def camera(self):
        """The ``cad`` camera of the current settings."""
        s = self.settings
        if self._camera_override is not None:
            return self._camera_override.resized(s.width, s.height)
        bounds = tuple(tuple(map(float, np.ravel(b))) for b in self.scene.bounds)
        key = (s.camera, bounds, s.width, s.height)
        return self.memo.get("camera", key, lambda: stages.make_camera(s.camera, bounds, s.width, s.height))

    def lights(self) -> list:
        """The ``cad`` lights of the settings (an environment's map read once per file version)."""
        return [self.environment_light(spec) if spec.kind == "environment" else stages.spec_to_light(spec)
                for spec in self.settings.lights]

    def _environment_components(self, spec: LightSpec):
        """An environment file's components, read (and split) once per file version."""
        path = Path(spec.file)
        stamp = path.stat().st_mtime_ns if path.is_file() else None
        return self.memo.get("environment_components", (spec.file, stamp),
                             lambda: stages.read_environment(spec.file))

    def environment_light(self, spec: LightSpec):
        """The ``cad.EnvironmentLight`` of an environment spec, its file read (and split) once
        per file version (memoised); raises ``spectral.SpectralError`` for a bad file."""
        components = self._environment_components(spec)
        return self.memo.get("environment", spec, lambda: stages.environment_light(spec, components),
                             owner=components)

    def _environment_groups(self) -> dict:
        """Environment component group -> (illuminant, luminance factor)."""
        wl, out = self.wavelengths, {}
        for spec in self.settings.lights:
            if spec.kind == "environment":
                comps = self._environment_components(spec)
                out.update(self.memo.get("environment_groups", (spec.group, float(wl[1] - wl[0])),
                                         lambda c=comps, g=spec.group: stages.environment_groups(g, c, wl),
                                         owner=comps))
        return out

    def light_groups(self) -> list[str]:
        """Every light group of the settings' lights, in their order (an environment's: one per
        component of its file, which is read for it; ``LightSpec.groups`` names RGB ones only)."""
        return list(dict.fromkeys(
            g for spec in self.settings.lights
            for g in (self.environment_light(spec).groups if spec.kind == "environment" else spec.groups)))

    def materials(self) -> dict:
        """Part name -> material object (``spectral.MeasuredBRDF`` or analytic)."""
        s = self.settings
        return {name: self._material(s.material_map.get(name, s.material)) for name in self.scene.part_names}

    def band_model(self):
        """The band model all materials share (H of the first material)."""
        return stages.common_band_model(list(self.materials().values()))

    def band_matrix(self) -> np.ndarray:
        """H (N, M) of the shared band model on the render grid (each band's integral kept)."""
        model, wl = self.band_model(), self.wavelengths
        return self.memo.get("H", float(wl[1] - wl[0]), lambda: stages.band_matrix(model, wl), owner=model)

    def G(self) -> np.ndarray:
        """Estimation matrix (M, N) for the current prior, estimator and noise."""
        s, model, wl = self.settings, self.band_model(), self.wavelengths
        mats = list(self.materials().values())  # the "sample" prior is the scene materials' own spectra
        key = (s.estimator, str(s.prior), str(s.noise), float(wl[1] - wl[0]),
               sample_prior_owners(s.prior, mats))
        return self.memo.get("G", key, lambda: stages.estimation_matrix(model, s.estimator, s.prior,
                                                                        s.noise, wl, mats), owner=model)

    def illuminant_of(self, group: str):
        """A group's illuminant spec: as set, else an environment component's emission (a basis
        name, or a ``spectral.SampledIlluminant`` of a spectral map), else the default."""
        s = self.settings
        if group in s.group_illuminants:
            return s.group_illuminants[group]
        env = self._environment_groups().get(group)
        return env[0] if env is not None else s.illuminant

    def illuminant_spd(self, group: str) -> np.ndarray:
        """(M,) SPD of a light group's illuminant on the render grid."""
        return self._illuminant(self.illuminant_of(group), self.wavelengths)

    def display_profile(self):
        """The display profile (or monitor space name) of the current settings, on the render grid."""
        return self._profile(self.settings.display.profile, self.wavelengths)

    def group_factor(self, group: str) -> float:
        """The group's intensity factor (0: switched off): a relight, never a re-render.

        An environment component's factor also carries its luminance share
        (:func:`app.core.stages.environment_groups`).
        """
        env = self._environment_groups().get(group)
        return self.settings.lights.scale_of(group) * (1.0 if env is None else env[1])

    # ------------------------------------------------------------------ matrices of the stages
    def relight_matrices(self) -> dict:
        """Light group -> (3, N) matrix k Aᵀ W G times the group's factor (memoised)."""
        G, wl, s = self.G(), self.wavelengths, self.settings
        groups = sorted(self.light_groups())
        return {g: self.memo.get("relight_matrix", (str(self.illuminant_of(g)), s.exposure),
                                 lambda g=g: spectral.relight_matrix(G, self.illuminant_spd(g), wl,
                                                                     exposure=s.exposure), owner=G)
                * self.group_factor(g) for g in groups}

    def projection_matrices(self, bands: dict) -> dict:
        """Light group -> (N, P + 3) matrix taking band signals c to ``v @ target_projection``
        (v = W G c times the group's factor), memoised per illuminant, G, exposure and profile."""
        from spectral.display.spectral_fast import target_projection

        G, wl, s, profile = self.G(), self.wavelengths, self.settings, self.display_profile()
        matrices = {}
        for group in bands:
            key = (str(self.illuminant_of(group)), s.exposure, profile.fingerprint)
            B = self.memo.get("projection_matrix", key, lambda g=group: spectral.spectral_radiance(
                np.eye(G.shape[1]), G, self.illuminant_spd(g), wl, exposure=s.exposure)
                @ target_projection(profile), owner=G)
            matrices[group] = B * self.group_factor(group)
        return matrices
