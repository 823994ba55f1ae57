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
from app.core.settings import CameraSpec, LightSpec, RenderSettings, check_material_map
from app.core.stage_inputs import StageInputs
from spectral.render import pixel_kernels
from spectral.render.brdf_sampling import BRDFSampler

#: views whose unfinished passes are kept (the full view and its quarter-resolution preview)
PROGRESS_KEPT = 2
#: passes whose bounce lights are kept for the next view (a few kB each)
BOUNCE_PASSES_KEPT = 256


class Pipeline(StageInputs):
    """Render a CAD scene in measured materials; see :mod:`app.core.pipeline`.

    Build with :meth:`from_file` or :meth:`from_settings`; change inputs with
    :meth:`update` (the ``set_*`` methods are one-line wrappers over it); the inputs the
    stages take are those of :class:`~app.core.stage_inputs.StageInputs`;
    :meth:`render` returns a :class:`~app.core.frame.Frame`.

    ``mesh_worker``: tessellate in the child process of :mod:`cad.mesh_worker` (True), in
    this one (False), or (None, default) only when rendering off the main thread, as the
    GUI's render service does; a CLI render in the main thread skips the child's start-up.
    """

    def __init__(self, scene: cad.Scene, settings: RenderSettings | None = None, *,
                 mesh_worker: bool | None = None, memo: Memo | None = None):
        self.counters = {"tessellate": 0, "raycast": 0, "shade": 0, "relight": 0, "display": 0}
        self._mesh_cache = cad.MeshCache(worker=mesh_worker)
        self._cache: dict[str, tuple] = {}
        self._progress: dict = {}  # shade key -> stages.Accumulator of a view's passes so far
        self._last_mesh = None
        self._tracer = None
        super().__init__(scene, settings, memo=memo)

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
        key = (id(mesh), camera, self.settings.lights.sources, self._bounce_key(), self.settings.terminator)
        gb = self._cached("raycast", key, lambda: cad.raycast(tracer, camera, lights,
                                                              terminator=self.settings.terminator), timings)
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
            gb_p = cad.raycast(tracer, camera.jittered(*cad.pixel_jitter(p)), self._pass_lights(p),
                               terminator=s.terminator)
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
