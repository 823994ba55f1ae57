"""Renders off the calling thread: frozen requests in, frames out, stale work dropped.

Qt-free. One worker thread owns the :class:`~app.core.pipeline.Pipeline` (its caches are
not thread-safe), takes the newest request, and hands each result to a callback
together with the request. A request superseded before it starts is never run; a
result superseded before it is delivered is dropped (``is_current`` says so), so a
slow full-resolution render never replaces a newer view. The Qt layer adapts the
callback to a queued signal (``app.qt.worker``).
"""

from __future__ import annotations

import itertools
import logging
import threading
from dataclasses import dataclass

from app.core import render_jobs
from app.core.settings import RenderSettings
from cad import mesh_worker

log = logging.getLogger(__name__)
_CLOSED = object()  # handed to queued jobs when the service closes under them


@dataclass(frozen=True)
class RenderRequest:
    """One render to do: the full settings, a scale (0.25 = quarter-resolution pass), an id."""

    settings: RenderSettings
    scale: float = 1.0
    serial: int = 0
    passes: int | None = None  # progressive steps: stop after this many of spp passes

    @property
    def final(self) -> bool:
        """The full-resolution frame with every pass (what a caller waits for)."""
        return self.scale == 1.0 and (self.passes is None or self.passes >= self.settings.spp)

    def scaled_settings(self) -> RenderSettings:
        s = self.settings
        if self.scale == 1.0:
            return s
        # a preview: one pass at reduced resolution
        return s.with_(width=max(8, int(s.width * self.scale)), height=max(8, int(s.height * self.scale)),
                       spp=1)


def pass_steps(spp: int) -> list[int]:
    """Progressive steps for ``spp`` passes: 1, 2, 4, … and spp itself (each step shown)."""
    steps, n = [], 1
    while n < spp:
        steps.append(n)
        n *= 2
    return steps + [spp]


class NewestWins:
    """Knows the newest submitted render, the one whose frames may still be shown.

    The base of :class:`RenderService` and of
    :class:`app.core.render_process.RenderProcess`: each sets ``_latest`` when it numbers a
    submitted render.
    """

    _latest = 0

    def is_current(self, request: RenderRequest) -> bool:
        """True while ``request`` is the newest submitted render (its frame may be shown)."""
        return request.serial == self._latest

    @property
    def latest_serial(self) -> int:
        """Serial of the newest submitted render (the one a shown frame must match)."""
        return self._latest


class RenderService(NewestWins):
    """A single worker thread that renders the newest :class:`RenderRequest`.

    Parameters
    ----------
    pipeline_factory : callable(settings) -> Pipeline, called in the worker when the part changes.
    on_result : callable(request, frame), called in the worker thread.
    on_error : callable(request, exception), called in the worker thread.
    synchronous : run requests in the calling thread (tests, scripts).
    """

    def __init__(self, pipeline_factory, on_result, on_error, *, synchronous: bool = False):
        self._factory = pipeline_factory
        self._on_result, self._on_error = on_result, on_error
        self._serial = itertools.count(1)
        self._pending: list[RenderRequest] = []
        self._cv = threading.Condition()
        self._stop = False
        self.pipeline = None
        self._part = None
        self.synchronous = synchronous
        self._thread = None
        if not synchronous:
            self._thread = threading.Thread(target=self._loop, name="render-worker", daemon=True)
            self._thread.start()
            # The worker thread's tessellations run in cad.mesh_worker's child process (BRepMesh
            # would hold the GIL the GUI needs): start it now, its ~2 s of imports off the
            # first render's path (the wait for it is GIL-free).
            threading.Thread(target=mesh_worker.shared_worker, name="mesh-worker-start",
                             daemon=True).start()

    # ---------------------------------------------------------------- API (any thread)
    def submit(self, settings: RenderSettings, *, progressive: bool = False,
               serial: int | None = None) -> int:
        """Queue a render (a quarter-resolution pass first when ``progressive``); returns its id.

        With ``spp`` > 1 the full-resolution render arrives in steps (1, 2, 4, … passes: each
        a frame, the image refining); a newer submit drops the steps not yet started, and
        the pipeline keeps the passes done, so a relight continues from them. ``serial``
        numbers the render from outside (a render process takes its parent's numbers).
        """
        serial = next(self._serial) if serial is None else serial
        reqs = [RenderRequest(settings, 0.25, serial)] if progressive else []
        steps = pass_steps(settings.spp) if settings.spp > 1 else [None]
        reqs += [RenderRequest(settings, 1.0, serial, passes=n) for n in steps]
        with self._cv:
            self._latest = serial
            # older renders are stale: drop them unstarted; queued jobs (probe, export, loading)
            # still run, in order, ahead of the new renders: their callers are waiting for them
            self._pending = [item for item in self._pending if callable(item)] + reqs
            self._cv.notify()
        if self.synchronous:
            self._drain()
        return serial

    @property
    def queued_jobs(self) -> int:
        """Jobs (not renders) waiting for the worker: probes, exports, loads."""
        with self._cv:
            return sum(callable(item) for item in self._pending)

    def post(self, fn, on_done, *args) -> None:
        """Queue ``fn(pipeline, *args)`` after queued renders; ``on_done(value, error)`` follows.

        ``on_done`` runs in the worker (``error`` is None on success), or in :meth:`close`
        with an error when the service closes before the job ran. Never blocks.
        """
        def job(pipe):
            if pipe is _CLOSED:
                on_done(None, RuntimeError("the render service was closed before this job ran"))
                return
            try:
                value = fn(pipe, *args)
            except Exception as exc:  # handed back to the caller, never lost
                on_done(None, exc)
                return
            on_done(value, None)

        with self._cv:
            self._pending.append(job)
            self._cv.notify()
        if self.synchronous:
            self._drain()

    def call(self, fn, *args):
        """Run ``fn(pipeline, *args)`` in the worker after queued renders (probe, exports,
        loading) and return its value (or raise its exception).

        ``pipeline`` is None until the first render (or a job that sets ``self.pipeline``).
        """
        done, box = threading.Event(), {}

        def finished(value, error):
            box["value"], box["error"] = value, error
            done.set()

        self.post(fn, finished, *args)
        done.wait()
        if box["error"] is not None:
            raise box["error"]
        return box["value"]

    def load(self, path: str, allow_scripts: bool, allow_partial: bool = False):
        """Load ``path`` in the worker: (scene, preview mesh, notes) of
        :func:`app.core.render_jobs.load_scene` (the render process's :meth:`load` returns the
        scene's outline instead, its shapes staying in the child)."""
        return self.call(render_jobs.load_scene, path, allow_scripts, allow_partial)

    def close(self, timeout: float = 10.0) -> None:
        with self._cv:
            self._stop = True
            jobs = [item for item in self._pending if callable(item)]
            self._pending.clear()
            self._cv.notify()
        for job in jobs:  # release their callers with an error instead of leaving them waiting
            job(_CLOSED)
        if self._thread is not None:
            self._thread.join(timeout)

    # ---------------------------------------------------------------- worker
    def _loop(self) -> None:
        while True:
            with self._cv:
                while not self._pending and not self._stop:
                    self._cv.wait()
                if self._stop:
                    return
                item = self._pending.pop(0)
            self._run(item)

    def _drain(self) -> None:
        while True:
            with self._cv:
                if not self._pending:
                    return
                item = self._pending.pop(0)
            self._run(item)

    def _pipeline_for(self, settings: RenderSettings):
        if self.pipeline is None or settings.part != self._part:
            self.pipeline = self._factory(settings)
            self._part = settings.part
        self.pipeline.update(settings)
        return self.pipeline

    def _run(self, item) -> None:
        if callable(item):
            item(self.pipeline)
            return
        if not self.is_current(item):
            return
        try:
            pipe = self._pipeline_for(item.scaled_settings())
            if not item.final and item.passes is not None and pipe.passes_done() >= item.passes:
                return  # an earlier step (or render) already holds these passes: no repeat frame
            frame = pipe.render(item.passes)
        except Exception as exc:  # reported to the GUI's notifier, the worker keeps running
            log.exception("render failed")
            self._on_error(item, exc)
            return
        if self.is_current(item):
            self._on_result(item, frame)
