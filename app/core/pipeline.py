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
from pathlib import Path

import colour  # noqa: F401  (spectral imports colour-science lazily: load it with the app, not in a first render)
import numpy as np

import cad
import spectral
from app.core import mis, stages
from app.core.frame import Frame
from app.core.memo import Memo
from app.core.preview_colors import part_preview_colors
from app.core.sample_priors import sample_prior_owners
from app.core.settings import CameraSpec, LightSpec, RenderSettings, check_material_map
from spectral.render import pixel_kernels
from spectral.render.brdf_sampling import BRDFSampler

#: views whose unfinished passes are kept (the full view and its quarter-resolution preview)
PROGRESS_KEPT = 2
#: passes whose bounce lights are kept for the next view (a few kB each)
BOUNCE_PASSES_KEPT = 256


class Pipeline:
    """Render a CAD scene in measured materials; see :mod:`app.core.pipeline`.

    Build with :meth:`from_file` or :meth:`from_settings`; change inputs with
    :meth:`update` (the ``set_*`` methods are one-line wrappers over it);
    :meth:`render` returns a :class:`~app.core.frame.Frame`.

    ``mesh_worker``: tessellate in the child process of :mod:`cad.mesh_worker` (True), in
    this one (False), or (None, default) only when rendering off the main thread, as the
    GUI's render service does; a CLI render in the main thread skips the child's start-up.
    """

    def __init__(self, scene: cad.Scene, settings: RenderSettings | None = None, *,
                 mesh_worker: bool | None = None, memo: Memo | None = None):
        self.scene = scene
        self.counters = {"tessellate": 0, "raycast": 0, "shade": 0, "relight": 0, "display": 0}
        self.memo = memo or Memo()
        self._mesh_cache = cad.MeshCache(worker=mesh_worker)
        self._cache: dict[str, tuple] = {}
        self._progress: dict = {}  # shade key -> stages.Accumulator of a view's passes so far
        self._camera_override = None
        self._last_mesh = None
        self._tracer = None
        self._settings = RenderSettings()
        self.update(settings or RenderSettings())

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
    def from_settings(cls, settings: RenderSettings, *, allow_scripts: bool = False,
                      allow_partial: bool = False) -> Pipeline:
        if not settings.part:
            raise ValueError("settings name no part file")
        scene = cad.load(settings.part, allow_scripts=allow_scripts, allow_partial=allow_partial)
        check_material_map(settings.material_map, scene.part_names, settings.part)
        return cls(scene, settings)

    def derive(self, *, mesh_cache=None, **changes) -> Pipeline:
        """A pipeline with some settings changed that shares this one's caches.

        The scene, mesh cache (or ``mesh_cache``, a ``cad.MeshCache``, if given), BVH
        (``cad.Tracer``), memo and cached stage outputs are shared, so a stage re-runs only
        where ``changes`` alter its inputs (the cache keys decide): probes of one view with
        another interpolation or wavelength step re-shade or relight only. Each pipeline's
        own cache entries are its own (a render of one never replaces the other's frames);
        ``counters`` start at zero. For use on one thread.
        """
        p = Pipeline(self.scene, self.settings.with_(**changes), memo=self.memo)
        p._mesh_cache = self._mesh_cache if mesh_cache is None else mesh_cache
        p._tracer, p._last_mesh = self._tracer, self._last_mesh
        p._camera_override = None if "camera" in changes else self._camera_override
        p._cache = dict(self._cache)
        return p

    # ------------------------------------------------------------------ the one input
    @property
    def settings(self) -> RenderSettings:
        """The current settings (read-only: change them with :meth:`update`)."""
        return self._settings

    def update(self, settings: RenderSettings | None = None, **changes) -> None:
        """Take new settings (whole, or flat/section ``changes`` over the current ones).

        What changed is resolved now (materials, illuminants, display profile), so a bad
        name fails here and the pipeline keeps its previous settings; the stages whose
        inputs changed re-run at the next :meth:`render`.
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
        """The scene's mesh at the view's footprint (plus the floor when the settings ask)."""
        timings = {} if timings is None else timings
        camera = camera or self.camera()
        visible = stages.visible_parts(self.scene, self.settings.hidden_parts)
        deflection = cad.deflection_for(self.scene, camera, self.settings.pixel_fraction)
        before = self._mesh_cache.stats.get("tessellations", 0)
        t0 = time.perf_counter()
        mesh = self._mesh_cache.get(self.scene, deflection, parts=visible)
        if self._mesh_cache.stats.get("tessellations", 0) != before:
            timings["tessellate"] = (time.perf_counter() - t0) * 1e3
            self.counters["tessellate"] += 1
        if self.settings.scene.floor:
            part = mesh
            mesh = self.memo.get("floor_mesh", stages.FLOOR, lambda: stages.with_floor(part), owner=part)
            if self.settings.scene.walls:
                floor = mesh
                mesh = self.memo.get("walls_mesh", stages.WALL, lambda: stages.with_walls(floor),
                                     owner=floor)
        self._last_mesh = mesh
        return mesh

    def _pass_lights(self, p: int) -> list:
        """The point-like lights of pass ``p`` (area lights' sample ``p``), memoised; with
        ``scene.bounce``, followed by the pass's bounce lights off the floor and walls."""
        lights = tuple(self.lights())
        direct = self.memo.get("pass_lights", (lights, p), lambda: stages.pass_lights(list(lights), p))
        if not self._bounce_key():
            self._cache.pop("bounce", None)  # let go of its tracer
            return direct
        return direct + self._bounce_lights(lights, direct, p)

    def _bounce_key(self) -> tuple:
        """What the bounce lights depend on besides the lights and the mesh; () when off."""
        sc = self.settings.scene
        return (sc.floor_albedo, sc.bounce_samples) if sc.bounce and sc.floor else ()

    def _bounce_lights(self, lights: tuple, direct: list, p: int) -> list:
        """Pass ``p``'s bounce lights for the current tracer (set by :meth:`gbuffer`).

        One cache entry per tracer, lights and bounce settings holds the reflectors and the
        first :data:`BOUNCE_PASSES_KEPT` passes' lights (a new view re-runs the passes with
        the same ones), and the tracer itself, so the id in its key names no other.
        """
        tracer, (albedo, count) = self._tracer, self._bounce_key()
        key = (id(tracer), lights, albedo, count)
        entry = self._cache.get("bounce")
        if entry is None or entry[0] != key:
            entry = (key, (tracer, stages.bounce_reflectors(tracer.mesh, albedo), {}))
            self._cache["bounce"] = entry
        _, refl, kept = entry[1]
        if p in kept:
            return kept[p]
        out = stages.bounce_lights(tracer, refl, list(direct), p, count)
        if len(kept) < BOUNCE_PASSES_KEPT:
            kept[p] = out
        return out

    def _tracer_for(self, mesh):
        if self._tracer is None or self._tracer.mesh is not mesh:
            self._tracer = cad.Tracer(mesh)  # the BVH survives camera and light changes
        return self._tracer

    def gbuffer(self, timings: dict | None = None):
        """The G-buffer of the first pass (pixel centres, the first sample of each area light)."""
        timings = {} if timings is None else timings
        camera = self.camera()
        mesh = self.mesh(timings, camera)
        tracer = self._tracer_for(mesh)
        lights = self._pass_lights(0)
        key = (id(mesh), camera, self.settings.lights.sources, self._bounce_key())
        gb = self._cached("raycast", key, lambda: cad.raycast(tracer, camera, lights), timings)
        if "raycast" in timings:
            for k, v in gb.stats.items():
                if k.endswith("_ms"):
                    timings[f"raycast.{k[:-3]}"] = v
        return gb

    def _shading_materials(self, gb) -> dict:
        mats = self.materials()
        if stages.FLOOR in gb.part_names:
            albedo = self.settings.scene.floor_albedo
            model = self.band_model()
            mats[stages.FLOOR] = self.memo.get("floor_material", albedo,
                                               lambda: stages.floor_material(model, albedo), owner=model)
            if stages.WALL in gb.part_names:  # the booth's walls: the floor's grey
                mats[stages.WALL] = mats[stages.FLOOR]
        return mats

    def shaded(self, timings: dict | None = None, passes: int | None = None) -> tuple[dict, np.ndarray]:
        """(band images per light group, hit mask): the mean over the passes, and their union.

        ``passes``: stop after this many of the ``spp`` passes (progressive display); the
        passes done are kept, so a later call (a relight at any pass, or the next step)
        continues from there instead of starting again.
        """
        timings = {} if timings is None else timings
        gb = self.gbuffer(timings)
        s, key = self.settings, self._shade_key(gb)
        done = self._cache.get("shade")
        if done is not None and done[0] == key:
            return done[1]
        target = s.spp if passes is None else max(1, min(int(passes), s.spp))
        acc = self._continue_passes(key, gb, target, timings)
        if acc.n < s.spp:
            return acc.mean_copy()
        self._progress.pop(key, None)
        result = acc.mean()
        self._cache["shade"] = (key, result)
        return result

    def _continue_passes(self, key, gb, target: int, timings: dict):
        """The accumulation of ``key`` brought to ``target`` passes (pass 0 from ``gb``)."""
        s = self.settings
        acc = self._progress.get(key)
        t0 = time.perf_counter()
        if acc is None:
            bands = self._shade_pass(gb, 0)
            self.counters["shade"] += 1
            acc = stages.Accumulator(bands, gb.hit, copy=s.spp > 1)
            while len(self._progress) >= PROGRESS_KEPT:  # the oldest view's passes are dropped
                self._progress.pop(next(iter(self._progress)))
            self._progress[key] = acc
        camera, tracer = self.camera(), self._tracer
        for p in range(acc.n, target):
            gb_p = cad.raycast(tracer, camera.jittered(*cad.pixel_jitter(p)), self._pass_lights(p))
            acc.add(self._shade_pass(gb_p, p), gb_p.hit)
            self.counters["raycast"] += 1
        timings["shade"] = timings.get("shade", 0.0) + (time.perf_counter() - t0) * 1e3
        timings["passes_done"] = acc.n
        return acc

    def _shade_pass(self, gb, p: int) -> dict:
        """Band images of pass ``p`` from its G-buffer: light samples, plus BRDF samples
        combined by MIS (:mod:`app.core.mis`) when the settings ask and a light is sampled."""
        s, mats = self.settings, self._shading_materials(gb)
        lights = self.lights()
        shade = lambda g: stages.shade(g, mats, s.interpolation)  # noqa: E731
        if not self.uses_mis():
            return shade(gb)
        samplers = [self._sampler(mats.get(name)) for name in gb.part_names]
        rotation = self.memo.get("pixel_rotation", gb.shape, lambda: mis.pixel_rotation(gb.shape))
        return mis.shade_pass(gb, lights, self._pass_lights(p), samplers, shade, self._tracer,
                              mis.pass_uniforms(gb.shape, p, rotation))

    def uses_mis(self) -> bool:
        """Whether the passes combine light and BRDF samples (``quality.sampling``, its "auto" rule)."""
        lights, how = self.lights(), self.settings.quality.sampling
        if how == "light" or not mis.has_sampled(lights):
            return False
        return how == "mis" or mis.wants_mis(lights, self.scene.bounds)

    def _sampler(self, material):
        """The BRDF sampling tables of a material (memoised per material object)."""
        if material is None:
            material = stages.floor_material(self.band_model(), spectral.render.shading.DEFAULT_GREY_ALBEDO)
        return self.memo.get("brdf_sampler", type(material).__name__,
                             lambda: BRDFSampler.of(material), owner=material)

    def _shade_key(self, gb) -> tuple:
        s = self.settings
        return (id(gb), tuple(sorted(s.material_map.items())), s.material, s.interpolation, s.spp,
                s.scene.floor_albedo, s.quality.sampling, s.scene.walls, self._bounce_key())

    def passes_done(self) -> int:
        """How many of the ``spp`` passes the current settings' band images hold (ray casts
        the first pass's G-buffer if the view changed: a render needs it anyway)."""
        key = self._shade_key(self.gbuffer())
        done = self._cache.get("shade")
        if done is not None and done[0] == key:
            return self.settings.spp
        acc = self._progress.get(key)
        return 0 if acc is None else acc.n

    def band_images(self, timings: dict | None = None) -> dict:
        """Band images (H, W, N) per light group: the accumulated camera signals c_k."""
        return self.shaded(timings)[0]

    def coverage(self) -> np.ndarray:
        """(H, W) bool: pixels that show a part in any pass."""
        return self.shaded()[1]

    def group_factor(self, group: str) -> float:
        """The group's intensity factor (0: switched off): a relight, never a re-render.

        An environment component's factor also carries its luminance share
        (:func:`app.core.stages.environment_groups`).
        """
        env = self._environment_groups().get(group)
        return self.settings.lights.scale_of(group) * (1.0 if env is None else env[1])

    def relight_matrices(self) -> dict:
        """Light group -> (3, N) matrix k Aᵀ W G times the group's factor (memoised)."""
        G, wl, s = self.G(), self.wavelengths, self.settings
        groups = sorted(self.light_groups())
        return {g: self.memo.get("relight_matrix", (str(self.illuminant_of(g)), s.exposure),
                                 lambda g=g: spectral.relight_matrix(G, self.illuminant_spd(g), wl,
                                                                     exposure=s.exposure), owner=G)
                * self.group_factor(g) for g in groups}

    def _relight_groups(self, bands: dict, hit: np.ndarray, index: np.ndarray) -> np.ndarray:
        """XYZ rows (K, 3): Σ_g f_g X_g, each group's X_g = M_g c_g kept while its inputs hold.

        One group's relit rows are recomputed only when its spectrum, G or the exposure
        change; switching a group on or off or scaling it (f_g) only recombines the rows,
        so it never re-reads the other groups' band images.
        """
        if len(bands) == 1:  # one group: the kernel applies its factor in the matrix
            return stages.relight(bands, self.relight_matrices(), hit, index)
        G, s, out = self.G(), self.settings, None
        for group, img in bands.items():
            key = (str(self.illuminant_of(group)), s.exposure)
            M = self.memo.get("relight_matrix", key, lambda g=group: spectral.relight_matrix(
                G, self.illuminant_spd(g), self.wavelengths, exposure=s.exposure), owner=G)
            rows = self._group_rows(group, img, M, hit, index)
            f = np.float32(self.group_factor(group))
            out = rows * f if out is None else out + rows * f
        return out

    def _group_rows(self, group: str, img, M: np.ndarray, hit, index) -> np.ndarray:
        name, key = f"relight_rows:{group}", (id(img), id(index), id(M))
        entry = self._cache.get(name)
        if entry is not None and entry[0] == key:
            return entry[1][0]
        rows = stages.relight({group: img}, {group: M}, hit, index)
        self._cache[name] = (key, (rows, img, index, M))  # the entry keeps what its ids name
        return rows

    def hit_index(self, hit: np.ndarray | None = None) -> np.ndarray:
        """Flat indices of the pixels that show a part (of ``hit``, default the finished
        coverage; kept per mask)."""
        hit = self.coverage() if hit is None else hit
        return self._cached("hit_index", (id(hit),), lambda: pixel_kernels.hit_index(hit), {})

    def render(self, passes: int | None = None) -> Frame:
        """Run the stages whose inputs changed and return the frame.

        ``passes``: render only the first passes of ``spp`` (the frame is the mean so far;
        ``frame.stats["passes"]`` says how many); None renders all of them.
        """
        timings: dict = {}
        t_all = time.perf_counter()
        bands, hit = self.shaded(timings, passes)
        s = self.settings
        gb = self._cache["raycast"][1]
        index = self.hit_index(hit)
        XYZ = self._cached("relight", (id(bands), s.spectral, s.lights.group_scale),
                           lambda: self._relight_groups(bands, hit, index), timings)
        shown = self._cached("display", (id(XYZ), s.display), lambda: stages.display(
            XYZ, hit, index, self.display_profile(), s.display.method,
            projection=lambda: (bands, self.projection_matrices(bands))), timings)
        timings["total"] = (time.perf_counter() - t_all) * 1e3
        mesh = self._last_mesh
        stats = {"triangles": mesh.n_triangles if mesh is not None else 0,
                 "width": s.width, "height": s.height,
                 "passes": timings.get("passes_done", s.spp), "spp": s.spp,
                 "sampling": "mis" if self.uses_mis() else "light",
                 "rays": gb.stats.get("n_primary_rays", 0) + gb.stats.get("n_shadow_rays", 0)}
        if stats["passes"] >= s.spp and gb.part_id.shape == shown.srgb.shape[:2]:
            stats["part_colors"] = part_preview_colors(shown.srgb, gb.part_id, gb.part_names)
        return Frame(srgb=shown.srgb, XYZ_hits=XYZ, index=index, bands=bands, hit=hit,
                     signals=shown.signals,
                     gamut_mask=shown.gamut_mask, timings=timings, stats=stats)

    def spectral_samples(self, mask: np.ndarray, bands: dict | None = None) -> np.ndarray:
        """v = W G c summed over light groups at the pixels of ``mask`` (H, W) -> (K, M) float32
        (of ``bands``, default the finished band images)."""
        G, wl, out = self.G(), self.wavelengths, None
        for group, img in (self.band_images() if bands is None else bands).items():
            v = spectral.spectral_radiance(img[mask], G, self.illuminant_spd(group), wl,
                                           exposure=self.settings.exposure) * self.group_factor(group)
            out = v if out is None else out + v
        return np.asarray(out, dtype=np.float32)

    def projected_spectra(self, hit: np.ndarray, index: np.ndarray, bands: dict) -> np.ndarray:
        """The hit pixels' spectra v = W G c projected for the spectral display method, (K, P + 3)
        (``v @ spectral_fast.target_projection(profile)``): one (N, P + 3) matrix per light
        group (:meth:`projection_matrices`); no (K, M) spectra."""
        return pixel_kernels.project_hits(bands, self.projection_matrices(bands), hit, index)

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

    def spectral_image(self) -> np.ndarray:
        """v = W G c summed over light groups, (H, W, M) float32 (on demand: export)."""
        hit = self.coverage()
        out = np.zeros(hit.shape + (self.wavelengths.size,), np.float32)
        out[hit] = self.spectral_samples(hit)
        return out

    def spectral_groups(self):
        """Every light group's band images (finished passes) with the data that relights them,
        a ``spectral.render.light_groups.SpectralGroups``: ``.spectral_radiance()`` equals
        :meth:`spectral_image` (float32 rounding). For ``write_spectral_exr(..., groups=)``."""
        from spectral.render.light_groups import LightGroupBands, SpectralGroups

        groups = tuple(LightGroupBands(g, img, str(self.illuminant_of(g)), self.illuminant_spd(g),
                                       self.group_factor(g)) for g, img in self.band_images().items())
        return SpectralGroups(groups, self.G(), self.wavelengths, self.band_model().band_centers_nm,
                              self.settings.exposure)

    # ------------------------------------------------------------------ probe
    def probe(self, x: int, y: int) -> dict:
        """Everything known about pixel (x, y) of the last render: part, angles, c, v, XYZ, Lab."""
        s, bands = self.settings, self.band_images()
        inputs = stages.ProbeInputs(
            gbuffer=self.gbuffer(), bands=bands, G=self.G(), wavelengths=self.wavelengths,
            illuminants={g: self.illuminant_spd(g) for g in bands},
            factors={g: self.group_factor(g) for g in bands},
            white_illuminant=self._illuminant(s.illuminant, self.wavelengths), exposure=s.exposure,
            material_of={n: s.material_map.get(n, s.material) for n in self.scene.part_names})
        return stages.probe(inputs, x, y)

    def save_settings(self, path: str | Path) -> None:
        self.settings.to_json(path)


__all__ = ["Pipeline", "Frame", "RenderSettings", "LightSpec", "CameraSpec"]
