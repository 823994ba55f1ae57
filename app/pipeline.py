"""Qt-free orchestration of the render pipeline (DESIGN.md, "Data flow").

Every stage is a pure function of the packages ``cad`` and ``spectral``; the pipeline
only keeps their inputs and caches their outputs, and re-runs a stage only when one of
its inputs changed:

    scene ─tessellate─▶ mesh ─raycast─▶ gbuffer ─shade─▶ bands ─relight─▶ XYZ ─display─▶ sRGB
                         ▲ camera         ▲ lights    ▲ materials   ▲ G, illuminant  ▲ profile

Changing the illuminant or G therefore costs one relight (a 3 × N matmul per pixel):
no ray casting, no table lookup. ``counters`` counts each stage so tests can prove it.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import colour  # noqa: F401  (spectral imports colour-science lazily: load it with the app, not in a first render)
import numpy as np

import cad
import spectral
from app import stages
from app.frame import Frame
from app.settings import CameraSpec, LightSpec, RenderSettings
from spectral.render import pixel_kernels


class Pipeline:
    """Render a CAD scene in measured materials; see :mod:`app.pipeline`.

    Build with :meth:`from_file` or :meth:`from_settings`; change inputs with the
    ``set_*`` methods; :meth:`render` returns a :class:`~app.frame.Frame`.

    ``mesh_worker``: tessellate in the child process of :mod:`cad.mesh_worker` (True), in
    this one (False), or (None, default) only when rendering off the main thread, as the
    GUI's render service does; a CLI render in the main thread skips the child's start-up.
    """

    def __init__(self, scene: cad.Scene, settings: RenderSettings | None = None, *,
                 mesh_worker: bool | None = None):
        self.scene = scene
        self.settings = settings or RenderSettings()
        self.counters = {"tessellate": 0, "raycast": 0, "shade": 0, "relight": 0, "display": 0}
        self._mesh_cache = cad.MeshCache(worker=mesh_worker)
        self._cache: dict[str, tuple] = {}
        self._camera_override = None
        self._last_mesh = None
        self._tracer = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_file(cls, path, *, allow_scripts: bool = False, size=(640, 480), **settings) -> Pipeline:
        """Load a CAD file and set up a view; keyword arguments are :class:`RenderSettings` fields."""
        t0 = time.perf_counter()
        scene = cad.load(path, allow_scripts=allow_scripts)
        p = cls(scene, RenderSettings(part=str(path), width=size[0], height=size[1], **settings))
        p.load_ms = (time.perf_counter() - t0) * 1e3
        return p

    @classmethod
    def from_settings(cls, settings: RenderSettings, *, allow_scripts: bool = False) -> Pipeline:
        if not settings.part:
            raise ValueError("settings name no part file")
        scene = cad.load(settings.part, allow_scripts=allow_scripts)
        return cls(scene, settings)

    def derive(self, *, mesh_cache=None, **changes) -> Pipeline:
        """A pipeline with some settings changed that shares this one's caches.

        The scene, mesh cache (or ``mesh_cache``, a ``cad.MeshCache``, if given), BVH
        (``cad.Tracer``) and cached stage outputs are shared, so a stage re-runs only where
        ``changes`` alter its inputs (the cache keys decide): probes of one view with another
        interpolation or wavelength step re-shade or relight only. Each pipeline's own cache
        entries are its own (a render of one never replaces the other's frames); ``counters``
        start at zero. For use on one thread.
        """
        p = Pipeline(self.scene, self.settings.with_(**changes))
        p._mesh_cache = self._mesh_cache if mesh_cache is None else mesh_cache
        p._tracer, p._last_mesh = self._tracer, self._last_mesh
        p._camera_override = None if "camera" in changes else self._camera_override
        p._cache = dict(self._cache)
        return p

    # ------------------------------------------------------------------ inputs
    def _set(self, **changes) -> None:
        self.settings = replace(self.settings, **changes)

    def set_illuminant(self, spec: str, group: str | None = None) -> None:
        """Illuminant of every light group, or of one group. Relight only."""
        spectral.illuminant(spec, self.wavelengths)  # validate now, fail at the call
        if group is None:
            self._set(illuminant=spec, group_illuminants={})
        else:
            self._set(group_illuminants={**self.settings.group_illuminants, group: spec})

    def set_prior(self, prior: str, *, estimator: str | None = None, noise=None) -> None:
        """Prior (and optionally estimator and noise) of the estimation matrix G. Relight only."""
        changes = {"prior": prior}
        if estimator is not None:
            changes["estimator"] = estimator
        if noise is not None:
            changes["noise"] = noise
        self._set(**changes)

    def set_material(self, material: str, part: str | None = None) -> None:
        """Material of every part, or of one named part. Re-shades, no ray casting."""
        stages.material(material)  # validate now
        if part is None:
            self._set(material=material, material_map={})
        else:
            if part not in self.scene.part_names:
                raise ValueError(f"no part named {part!r}; parts: {', '.join(self.scene.part_names)}")
            self._set(material_map={**self.settings.material_map, part: material})

    def set_size(self, width: int, height: int) -> None:
        self._set(width=int(width), height=int(height))

    def set_camera(self, camera) -> None:
        """Use an explicit ``cad.Camera`` (its size is taken from the settings at render)."""
        self._camera_override = camera
        self._set(camera=CameraSpec(view="custom", eye=tuple(map(float, camera.eye)),
                                    target=tuple(map(float, camera.target)),
                                    up=tuple(map(float, camera.up)), fov_deg=float(camera.fov_deg)))

    def set_view(self, view: str) -> None:
        self._camera_override = None
        self._set(camera=CameraSpec(view=view, fov_deg=self.settings.camera.fov_deg))

    def set_lights(self, lights) -> None:
        """Lights as ``cad.DirectionalLight``/``cad.PointLight`` or :class:`LightSpec`."""
        self._set(lights=tuple(stages.light_to_spec(light) for light in lights))

    def set_display(self, profile: str, method: str = "spectral") -> None:
        """Display profile (bundled name, "sRGB", "P3" or a JSON path) and conversion method."""
        stages.display_profile(profile)  # validate now
        self._set(display=str(profile), display_method=method)

    def set_wavelength_step(self, step: float) -> None:
        """Render grid step (nm, one of ``settings.WAVELENGTH_STEPS``). Relight only."""
        self._set(wavelength_step=step)

    def set_exposure(self, exposure: float) -> None:
        self._set(exposure=float(exposure))

    def set_part_visible(self, part: str, visible: bool) -> None:
        hidden = set(self.settings.hidden_parts)
        hidden.discard(part) if visible else hidden.add(part)
        self._set(hidden_parts=tuple(sorted(hidden)))

    # ------------------------------------------------------------------ derived
    @property
    def wavelengths(self) -> np.ndarray:
        """The render grid (M,) nm: 380–780 nm at ``settings.wavelength_step``."""
        return stages.wavelength_grid(self.settings.wavelength_step)

    def camera(self):
        """The ``cad`` camera of the current settings."""
        s = self.settings
        if self._camera_override is not None:
            return self._camera_override.resized(s.width, s.height)
        return stages.make_camera(s.camera, self.scene.bounds, s.width, s.height)

    def lights(self) -> list:
        return [stages.spec_to_light(spec) for spec in self.settings.lights]

    def materials(self) -> dict:
        """Part name -> material object (``spectral.MeasuredBRDF`` or analytic)."""
        s = self.settings
        return {name: stages.material(s.material_map.get(name, s.material))
                for name in self.scene.part_names}

    def band_model(self):
        """The band model all materials share (H of the first material)."""
        return stages.common_band_model(list(self.materials().values()))

    def band_matrix(self) -> np.ndarray:
        """H (N, M) of the shared band model on the render grid (each band's integral kept)."""
        return stages.band_matrix(self.band_model(), self.wavelengths)

    def G(self) -> np.ndarray:
        """Estimation matrix (M, N) for the current prior, estimator and noise."""
        s = self.settings
        return stages.estimation_matrix(self.band_model(), s.estimator, s.prior, s.noise,
                                        self.wavelengths)

    def illuminant_of(self, group: str) -> str:
        return self.settings.group_illuminants.get(group, self.settings.illuminant)

    # ------------------------------------------------------------------ caching
    def _cached(self, name: str, key: tuple, compute, timings: dict):
        hit = self._cache.get(name)
        if hit is not None and hit[0] == key:
            return hit[1]
        t0 = time.perf_counter()
        value = compute()
        timings[name] = (time.perf_counter() - t0) * 1e3
        if name in self.counters:
            self.counters[name] += 1
        self._cache[name] = (key, value)
        return value

    # ------------------------------------------------------------------ stages
    def mesh(self, timings: dict | None = None, camera=None):
        timings = {} if timings is None else timings
        camera = camera or self.camera()
        visible = stages.visible_parts(self.scene, self.settings.hidden_parts)
        deflection = cad.deflection_for(self.scene, camera, self.settings.pixel_fraction)
        before = self._mesh_cache.stats.get("tessellations", 0)
        t0 = time.perf_counter()
        mesh = self._mesh_cache.get(self.scene, deflection, parts=visible)
        self._last_mesh = mesh
        if self._mesh_cache.stats.get("tessellations", 0) != before:
            timings["tessellate"] = (time.perf_counter() - t0) * 1e3
            self.counters["tessellate"] += 1
        return mesh

    def gbuffer(self, timings: dict | None = None):
        timings = {} if timings is None else timings
        camera = self.camera()
        mesh = self.mesh(timings, camera)
        lights = self.lights()
        if self._tracer is None or self._tracer.mesh is not mesh:
            self._tracer = cad.Tracer(mesh)  # the BVH survives camera and light changes
        key = (id(mesh), camera, tuple(self.settings.lights))
        gb = self._cached("raycast", key, lambda: cad.raycast(self._tracer, camera, lights), timings)
        if "raycast" in timings:
            for k, v in gb.stats.items():
                if k.endswith("_ms"):
                    timings[f"raycast.{k[:-3]}"] = v
        return gb

    def band_images(self, timings: dict | None = None) -> dict:
        timings = {} if timings is None else timings
        gb = self.gbuffer(timings)
        mats = self.materials()
        s = self.settings
        key = (id(gb), tuple(sorted(s.material_map.items())), s.material, s.interpolation)
        return self._cached("shade", key, lambda: stages.shade(gb, mats, s.interpolation), timings)

    def relight_matrices(self) -> dict:
        """Light group -> (3, N) matrix k Aᵀ W G."""
        G = self.G()
        groups = {spec.group for spec in self.settings.lights}
        return {g: spectral.relight_matrix(G, spectral.illuminant(self.illuminant_of(g), self.wavelengths),
                                           self.wavelengths, exposure=self.settings.exposure)
                for g in sorted(groups)}

    def hit_index(self) -> np.ndarray:
        """Flat indices of the pixels that show a part (kept per G-buffer)."""
        gb = self.gbuffer()
        return self._cached("hit_index", (id(gb),), lambda: pixel_kernels.hit_index(gb.hit), {})

    def _relight(self, bands: dict) -> np.ndarray:
        gb = self.gbuffer()
        return pixel_kernels.relight_pixels(bands, self.relight_matrices(), gb.hit, self.hit_index())

    def render(self) -> Frame:
        """Run the stages whose inputs changed and return the frame."""
        timings: dict = {}
        t_all = time.perf_counter()
        bands = self.band_images(timings)
        s = self.settings
        rkey = (id(bands), s.prior, s.estimator, str(s.noise), s.illuminant,
                tuple(sorted(s.group_illuminants.items())), s.exposure, s.wavelength_step)
        XYZ = self._cached("relight", rkey, lambda: self._relight(bands), timings)
        dkey = (id(XYZ), s.display, s.display_method)
        shown = self._cached("display", dkey, lambda: stages.display(XYZ, self, s), timings)
        gb = self._cache["raycast"][1]
        timings["total"] = (time.perf_counter() - t_all) * 1e3
        mesh = self._last_mesh
        stats = {"triangles": mesh.n_triangles if mesh is not None else 0,
                 "width": s.width, "height": s.height,
                 "rays": gb.stats.get("n_primary_rays", 0) + gb.stats.get("n_shadow_rays", 0)}
        return Frame(srgb=shown.srgb, XYZ=XYZ, bands=bands, hit=gb.hit, signals=shown.signals,
                     gamut_mask=shown.gamut_mask, timings=timings, stats=stats)

    def spectral_samples(self, mask: np.ndarray) -> np.ndarray:
        """v = W G c summed over light groups at the pixels of ``mask`` (H, W) -> (K, M) float32."""
        G, wl, out = self.G(), self.wavelengths, None
        for group, img in self.band_images().items():
            S = spectral.illuminant(self.illuminant_of(group), wl)
            v = spectral.spectral_radiance(img[mask], G, S, wl, exposure=self.settings.exposure)
            out = v if out is None else out + v
        return np.asarray(out, dtype=np.float32)

    def spectral_image(self) -> np.ndarray:
        """v = W G c summed over light groups, (H, W, M) float32 (on demand: export)."""
        hit = self.gbuffer().hit
        out = np.zeros(hit.shape + (self.wavelengths.size,), np.float32)
        out[hit] = self.spectral_samples(hit)
        return out

    # ------------------------------------------------------------------ probe
    def probe(self, x: int, y: int) -> dict:
        """Everything known about pixel (x, y) of the last render: part, angles, c, v, XYZ, Lab."""
        return stages.probe(self, x, y)

    def save_settings(self, path: str | Path) -> None:
        self.settings.to_json(path)


__all__ = ["Pipeline", "Frame", "RenderSettings", "LightSpec", "CameraSpec"]
