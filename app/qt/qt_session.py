"""The session: state changes in, render requests out, frames back to the viewport.

It owns the :class:`~app.core.state.AppState`, the render worker and the viewport binding.
Any change of a render model submits ``state.to_settings()`` (a camera or size change
progressively: quarter resolution first); a frame is shown only when it is still the
newest request and the camera has not moved since (stale frames are dropped). Files
load in the worker; errors go to the notifier and the window keeps its old scene.

Files the user imports (SPD, material, display profile) are read in the worker with the
pipeline's readers before any model takes them (:meth:`Session.check_import`). A render
that fails all the same puts the models back to the last settings that rendered (the
camera stays), says so with the real cause, and renders again (:mod:`app.core.recovery`).
"""

from __future__ import annotations

import logging
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from PySide6.QtCore import QObject, Signal

import cad
from app.core import import_checks, recovery, render_jobs
from app.core.export_job import ExportCancelled
from app.core.pipeline import Pipeline
from app.core.settings import SettingsError
from app.core.state import AppState
from app.demo import scene_materials
from app.qt import exports
from app.qt.environment_lights import EnvironmentLights
from app.qt.qt_partial_open import load_failed
from app.qt.qt_worker import QtRenderWorker

log = logging.getLogger(__name__)
CAD_SUFFIXES = (".step", ".stp", ".iges", ".igs", ".brep", ".brp")
SCRIPT_SUFFIXES = (".py",)
GAMUT_WARNING_RGB = (255, 0, 255)


def with_gamut_warning(srgb: np.ndarray, mask) -> np.ndarray:
    """The frame with out-of-gamut pixels striped magenta (every other row)."""
    if mask is None or not mask.any():
        return srgb
    out = srgb.copy()
    stripes = mask.copy()
    stripes[1::2] = False
    out[stripes] = GAMUT_WARNING_RGB
    return out


def first_materials_of(path: str, scene, first_materials):
    """For a file that names no materials of its own (the demo does): the parts' first
    materials ``first_materials(scene)`` -> (part -> material, lines saying why); else None.
    Runs off the GUI thread after the load (:meth:`app.qt.qt_worker.QtRenderWorker.load_async`)."""
    own = scene_materials(path, scene.part_names)
    return first_materials(scene) if first_materials and not own else None


class Session(QObject):
    """Binds state, worker and viewport; see the module docstring."""

    scene_loaded = Signal(str)
    frame_shown = Signal(object, object)  # request, frame
    spectral_info = Signal(object)
    exported = Signal(str, object)  # kind, paths
    environment_groups_known = Signal()  # the worker read an environment file's light groups
    reverted = Signal(str)  # after a failed render: what went back to the last settings that rendered
    render_failed = Signal(str)  # the newest render failed: the cause (and what went back), one line

    def __init__(self, viewport, notifier, *, synchronous: bool = False, confirm_script=None,
                 parent=None):
        super().__init__(parent)
        self.state = AppState()
        self.viewport, self.notifier = viewport, notifier
        self.confirm_script = confirm_script or (lambda path: False)
        #: (path, reason) -> bool: read what a truncated or damaged file holds? (the window asks)
        self.confirm_partial = lambda path, reason: False
        #: scene -> (part -> material, lines): the library's CAD colour/name match (qt_library)
        self.first_materials = None
        self.first_material_lines: list[str] = []
        self._scenes: dict[str, object] = {}
        self.worker = QtRenderWorker(self._make_pipeline, synchronous=synchronous, parent=self)
        self.worker.frame_ready.connect(self._on_frame)
        self.worker.failed.connect(self._on_failed)
        self.frame = self.request = None
        self._changed_at = None
        self.last_latency_ms = None
        self._progressive_next = False
        self._loading = False
        self._bases: dict[int, object] = {}  # serial -> base settings submitted (what a revert restores)
        self._good_base = None  # base settings of the newest request that rendered
        self.environments = EnvironmentLights(self)
        for model in self.state.render_models:
            model.events.connect(self._on_model_change)
        self.state.view.events.connect(self._mark_progressive)
        self.state.spectral.events.connect(self.refresh_spectral_info)
        self.state.lights.events.sources.connect(self._show_lights)
        self.state.lights.events.sources.connect(self.environments.read_unknown)
        self.state.scene.events.hidden_parts.connect(viewport.set_hidden_parts)
        viewport.camera_rested.connect(self._on_camera_rest)

    # ------------------------------------------------------------------ pipeline
    def _make_pipeline(self, settings):
        scene = self._scenes.get(str(settings.part))
        if scene is None:
            return Pipeline.from_settings(settings)
        return Pipeline(scene, settings)

    @property
    def pipeline(self):
        return self.worker.pipeline

    # ------------------------------------------------------------------ files
    def open_file(self, path, settings=None, *, allow_partial: bool = False) -> bool:
        """Load a CAD file in the worker; False if refused (unknown type, script not confirmed).

        ``settings`` (a session's, a settings file's): the part opens with them instead of the
        defaults (materials, lights, camera, ...), at the viewport's pixel size. A file that
        looks truncated or damaged is offered for a partial read (``allow_partial``)."""
        path = str(path)
        suffix = Path(path).suffix.lower()
        if suffix not in CAD_SUFFIXES + SCRIPT_SUFFIXES:
            self.notifier.error("Open", f"{Path(path).name}: not a CAD file "
                                f"({', '.join(CAD_SUFFIXES + SCRIPT_SUFFIXES)})")
            return False
        allow = suffix in SCRIPT_SUFFIXES
        if allow and not self.confirm_script(path):
            return False
        self.viewport.hide_image()
        first = None if settings is not None else self.first_materials  # a session names its own
        then = None if first is None else (lambda scene: first_materials_of(path, scene, first))
        self.worker.load_async(path, allow, lambda res: self._loaded(path, *res, settings=settings),
                               lambda exc: load_failed(self, path, exc, settings), then=then,
                               allow_partial=allow_partial)
        return True

    def _loaded(self, path: str, scene, mesh, notes, first=None, settings=None) -> None:
        self._loading = True  # the model changes below submit one render, at the end
        try:
            self._scenes = {path: scene}
            sc = self.state.scene
            sc.part = path
            sc.parts = scene.part_names
            sc.part_colors = {p.name: p.color for p in scene.parts if p.color}
            own = scene_materials(path, scene.part_names)  # the demo's; else the library's match
            sc.material_map, self.first_material_lines = first or (own, [])
            for line in self.first_material_lines:
                log.info("%s", line)
            sc.hidden_parts = ()
            self.viewport.set_mesh(mesh, [p.color for p in scene.parts], scene.bounds)
            w, h = self.viewport.pixel_size()
            self.viewport.set_camera(cad.standard_view(scene.bounds, "iso", w, h))
            v = self.state.view
            v.camera, v.width, v.height = self.viewport.camera_spec(), w, h
            if settings is not None:
                self._apply(settings.with_(part=path))
            self._show_lights()
        finally:
            self._loading = False
        self._progressive_next = True
        self.submit()
        if notes:
            self.notifier.notify("warning", f"Opened {Path(path).name} with repairs", "\n".join(notes))
        self.scene_loaded.emit(path)
        self.refresh_spectral_info()

    def apply_booth(self, name: str | None) -> None:
        """Light the open part with booth ``name`` (None: back to one directional light).

        Every model takes the booth's settings at once and one render follows; later tube
        switches (``lights.group_scale``) are relights. The booth lights the settings set by
        hand (auto quality's changes are not copied into the models; Auto chooses again).
        """
        scene = next(iter(self._scenes.values()), None)
        if scene is None:
            return
        from app.core import booths
        from app.core.settings import LightSpec

        current = self.state.base_settings()
        try:
            s = (booths.apply_booth(current, name, scene.bounds) if name else
                 current.with_(lights=(LightSpec(),), group_scale={}, group_illuminants={}, floor=False,
                               exposure=1.0))
        except ValueError as exc:
            self.notifier.error("Booth", exc)
            return
        with self.one_render():
            self.state.apply_settings(s)

    def apply_settings(self, settings) -> None:
        """Set every model from ``settings`` (a session, a settings file, an undo step) and
        render once; the viewport takes the settings' camera, at its own pixel size."""
        view = self.state.view.camera, self.state.view.width, self.state.view.height
        self._loading = True
        try:
            self._apply(settings)
        finally:
            self._loading = False
        v = self.state.view
        self._progressive_next |= (v.camera, v.width, v.height) != view
        self.submit()

    def _apply(self, settings) -> None:
        w, h = self.viewport.pixel_size()
        self.state.apply_settings(settings.with_(width=w, height=h))
        scene = next(iter(self._scenes.values()), None)
        camera = settings.camera
        if camera.eye is None and scene is not None:  # a standard view: frame the part
            camera = cad.standard_view(scene.bounds, camera.view, w, h)
        if camera.eye is not None:
            self.viewport.set_camera(camera)
            self.state.view.camera = self.viewport.camera_spec()

    def set_camera(self, camera) -> None:
        """Put the viewport's camera at ``camera`` (a CameraSpec with an eye) and render that view."""
        self.viewport.set_camera(camera)
        self._on_camera_rest(self.viewport.camera_spec(), *self.viewport.pixel_size())

    def scene_bounds(self):
        """The open part's bounds ``(lo, hi)`` in mm, or None (where new lights go)."""
        scene = next(iter(self._scenes.values()), None)
        return None if scene is None else scene.bounds

    def choose_environment(self, path) -> None:
        """Light the part with the lat-long map ``path`` too (None: remove the environment);
        the map is read in the worker first (:meth:`EnvironmentLights.choose`)."""
        self.environments.choose(path)

    def environment_groups(self, spec) -> tuple:
        """The light groups of environment ``spec`` (:meth:`EnvironmentLights.groups`)."""
        return self.environments.groups(spec)

    def _show_lights(self, *_) -> None:
        scene = next(iter(self._scenes.values()), None)
        if scene is not None:
            sources = self.state.lights.sources
            dirs = [l.vector for l in sources if l.kind == "directional"]
            self.viewport.set_lights(dirs, scene.bounds, sources)

    # ------------------------------------------------------------------ renders
    @contextmanager
    def one_render(self):
        """The model changes made inside submit one render, at the end (none if they raise)."""
        self._loading = True
        try:
            yield
        finally:
            self._loading = False
        self.submit()

    def _mark_progressive(self, *_):
        self._progressive_next = True

    def _on_model_change(self, *_):
        if not self._loading:
            self.submit()

    def submit(self) -> int | None:
        """Render the current state (no-op until a part is open)."""
        if not self.state.scene.part or str(self.state.scene.part) not in self._scenes:
            return None
        progressive, self._progressive_next = self._progressive_next, False
        self._changed_at = time.perf_counter()
        try:
            base = self.state.base_settings()
        except SettingsError as exc:  # a value the schema refuses reached a model (script, typed name)
            models = self.state.sections
            back = recovery.differing_sections(models, self._good_base)
            self._revert("Settings refused", exc, models, back)
            return None
        serial = self.worker.submit(base.with_(**self.state.quality.changes), progressive=progressive)
        self._bases = {k: v for k, v in self._bases.items() if k > serial - 16}
        self._bases[serial] = base
        return serial

    def _on_camera_rest(self, camera, width: int, height: int) -> None:
        v = self.state.view
        if (v.camera, v.width, v.height) == (camera, width, height):
            return  # already rendered (or queued) for this view
        with v.events.blocked():
            v.camera, v.width, v.height = camera, width, height
        self._progressive_next = True
        self.submit()

    def _on_frame(self, request, frame) -> None:
        if not self.worker.is_current(request):
            return  # stale: a newer request exists
        self._rendered(request.serial)
        s = request.settings
        shown = frame.srgb
        if self.state.display.gamut_warning:
            shown = with_gamut_warning(shown, frame.gamut_mask)
        if not self.viewport.show_image(shown, s.camera, (s.width, s.height)):
            return
        if request.scale == 1.0:  # full resolution, possibly not yet every pass (refining)
            self.frame, self.request = frame, request
            if self._changed_at is not None and request.final:
                self.last_latency_ms = (time.perf_counter() - self._changed_at) * 1e3
            if "part_colors" in frame.stats:  # the preview while orbiting: the parts as rendered
                self.viewport.set_part_colors(frame.stats["part_colors"])
        self.frame_shown.emit(request, frame)

    def _rendered(self, serial: int) -> None:
        self._good_base = self._bases.get(serial, self._good_base)
        self._bases = {k: v for k, v in self._bases.items() if k >= serial}

    def _on_failed(self, what, exc) -> None:
        if what == "task":
            self.notifier.error("Task failed", recovery.cause(exc))
            return
        if not self.worker.is_current(what):
            return  # a newer request decides (and reports if it fails too)
        failed = self._bases.get(what.serial, self.state.base_settings())
        self._revert("Render failed", exc, failed, recovery.reverted_sections(failed, self._good_base))

    def _revert(self, title: str, exc, failed, sections: dict) -> None:
        """Report ``exc``; put the models of ``sections`` back (one render follows)."""
        text = recovery.cause(exc)
        if sections:
            changed = ", ".join(recovery.changed_fields(failed, sections)) or "settings"
            self._loading = True  # one render for every model put back
            try:
                recovery.restore(self.state.sections, sections)
            finally:
                self._loading = False
            text += f" — back to the last settings that rendered ({changed})"
        self._show_last_frame()
        self.notifier.error(title, text)
        self.render_failed.emit(text)
        if sections:
            self.reverted.emit(text)
            self.submit()

    def _show_last_frame(self) -> None:
        """The last good full frame, if the view has not moved since (else the preview stays)."""
        if self.frame is not None and self.request is not None:
            s = self.request.settings
            self.viewport.show_image(self.frame.srgb, s.camera, (s.width, s.height))

    # ------------------------------------------------------------------ imports
    def check_import(self, kind: str, value, apply, *, part: str | None = None, rejected=None) -> None:
        """Read ``value`` (a key of :data:`app.core.import_checks.CHECKS`: "illuminant",
        "material", "display profile") in the worker with the pipeline's reader; ``apply(value)``
        on the GUI thread if it passes, else one line to the notifier and no model changes.

        ``part``: the part a material is for (it must share the band model of the others);
        ``rejected()``: called after a rejection (a widget shows the model's value again).
        """
        step = self.state.spectral.wavelength_step

        def refused(exc) -> None:
            self.notifier.error(f"Import {kind}", str(exc) if isinstance(exc, import_checks.ImportRejected)
                                else import_checks.one_line(value, exc))
            if rejected is not None:
                rejected()

        self.worker.call_async(import_checks.check_in_worker, apply, refused,
                               args=(kind, value, part, step))

    # ------------------------------------------------------------------ probe, info, export
    def probe(self, x: int, y: int) -> None:
        """Probe viewport pixel (x, y) of the shown full-resolution frame."""
        if self.frame is None:
            return
        self.worker.call_async(render_jobs.probe, lambda res: setattr(self.state.probe, "result", res),
                               lambda exc: self.notifier.error("Probe", exc), args=(int(x), int(y)))

    def refresh_spectral_info(self, *_) -> None:
        if not self._scenes:
            return
        settings = self.state.to_settings()
        self.worker.call_async(render_jobs.spectral_info, self.spectral_info.emit,
                               lambda exc: self.notifier.error("Spectral settings", exc), args=(settings,))

    def export(self, kind: str, path, *, size=None, progress=None, ended=None) -> None:
        """Export the shown frame (``size``: its view rendered again at that size) in the worker;
        ``ended(exc or None)`` on the GUI thread either way (a cancel is no error to report).
        ``progress`` (:class:`~app.core.export_job.Progress`) reaches a render process too."""
        frame, settings = self.frame, self.request.settings if self.request is not None else None

        def done(paths) -> None:
            if ended is not None:
                ended(None)
            self.exported.emit(kind, paths)

        def failed(exc) -> None:
            if ended is not None:
                ended(exc)
            if not isinstance(exc, ExportCancelled):
                self.notifier.error(f"Export {kind}", recovery.cause(exc))

        self.worker.call_async(exports.export_job, done, failed,
                               args=(kind, frame, path, settings, size, progress))

    def close(self) -> None:
        for model in self.state.render_models:
            model.events.disconnect()
        self.state.lights.events.sources.disconnect()
        self.state.scene.events.hidden_parts.disconnect()
        self.viewport.camera_rested.disconnect(self._on_camera_rest)
        self.worker.close()

