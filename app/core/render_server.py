"""The render process's side of :mod:`app.core.render_process`: a RenderService on a pipe.

The child's main thread reads requests and queues them on a plain
:class:`~app.core.render_service.RenderService` (its worker thread renders, newest wins, as
in the GUI process); every reply, frame and error goes back from that worker through one
lock. Messages (tuples):

- in: ``("submit", settings, progressive, serial)``, ``("call", job, pickled (fn, args))``,
  ``("load", job, path, allow_scripts, allow_partial)``, ``("cancel", token)``, ``("close",)``
- out: ``("ready", niced)``, ``("frame", request, key, segment, layout, timings, stats)``,
  ``("failed", request, error)``, ``("reply", job, value, error)``, ``("progress", token, fraction)``

A job's :class:`~app.core.export_job.Progress` argument travels as a :class:`ProgressRef`: the
job gets a Progress of this process whose reports go back as "progress" messages and which a
"cancel" message (read by the main thread while the worker runs the job) cancels.
"""

from __future__ import annotations

import itertools
import logging
import pickle
import threading
import traceback
from collections import OrderedDict
from dataclasses import dataclass

from app.core import frame_shm, render_jobs
from app.core.export_job import Progress
from app.core.render_service import RenderService

log = logging.getLogger(__name__)
CLOSE_WAIT_S = 0.5  # s the closing child waits for a render in progress (the window is closing)
KEPT_FRAMES = 4  # full-resolution frames kept for jobs that name them (exports of the shown one)


@dataclass(frozen=True)
class ProgressRef:
    """Stands for a job's Progress of the GUI process (reports and cancels travel by ``token``)."""

    token: int


def portable(exc: BaseException) -> Exception:
    """``exc`` itself when it pickles, else a RuntimeError with its message (the user's words);
    either way with the child's traceback as a note (the GUI process's log shows where)."""
    where = "in the render process:\n" + "".join(traceback.format_exception(exc)).rstrip()
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:  # any failure to round-trip: keep only the message
        exc = RuntimeError(str(exc) or type(exc).__name__)
    exc.add_note(where)
    return exc


class RenderServer:
    """Serve one GUI process's render requests on ``conn``; see the module docstring."""

    def __init__(self, conn, owner_pid: int):
        self.conn, self.owner_pid = conn, owner_pid
        self._lock = threading.Lock()
        self.scenes: dict[str, object] = {}
        self.kept: OrderedDict[int, object] = OrderedDict()
        self._keys = itertools.count(1)
        self._progress: dict[int, Progress] = {}  # token -> this side's Progress of a running job
        self._progress_lock = threading.Lock()
        self.service = RenderService(self._make_pipeline, self._on_result, self._on_error)

    def _send(self, msg: tuple) -> bool:
        try:
            with self._lock:
                self.conn.send(msg)
        except (OSError, ValueError, pickle.PicklingError):
            log.exception("could not send %s to the GUI process", msg[0])
            return False
        return True

    def _make_pipeline(self, settings):
        from app.core.pipeline import Pipeline

        scene = self.scenes.get(str(settings.part))
        return Pipeline.from_settings(settings) if scene is None else Pipeline(scene, settings)

    # ---------------------------------------------------------------- worker callbacks
    def _on_result(self, request, frame) -> None:
        key = next(self._keys)
        if request.scale == 1.0:
            self.kept[key] = frame
            while len(self.kept) > KEPT_FRAMES:
                self.kept.popitem(last=False)
        name, layout = frame_shm.frame_to_shm(frame, self.owner_pid)
        if not self._send(("frame", request, key, name, layout, frame.timings, frame.stats)):
            frame_shm.discard(name)

    def _on_error(self, request, exc) -> None:
        self._send(("failed", request, portable(exc)))

    def _reply(self, job, value, error) -> None:
        if job is None:  # a load replayed after a restart: nobody waits
            return
        if error is None:
            try:
                pickle.dumps(value)
            except Exception as exc:  # any pickling failure: the caller gets it as an error
                value, error = None, RuntimeError(f"the renderer's result cannot be sent back: {exc}")
        self._send(("reply", job, value, None if error is None else portable(error)))

    # ---------------------------------------------------------------- jobs
    def _call(self, pipe, payload: bytes):
        fn, args = pickle.loads(payload)
        tokens = [a.token for a in args if isinstance(a, ProgressRef)]
        try:
            return fn(pipe, *(self._resolve(a) for a in args))
        finally:
            with self._progress_lock:
                for token in tokens:
                    self._progress.pop(token, None)

    def progress_of(self, token: int) -> Progress:
        """This side's Progress for ``token`` (made by the job or by a cancel that came first)."""
        with self._progress_lock:
            progress = self._progress.get(token)
            if progress is None:
                progress = self._progress[token] = Progress(
                    lambda fraction: self._send(("progress", token, fraction)))
            return progress

    def _resolve(self, arg):
        if isinstance(arg, ProgressRef):
            return self.progress_of(arg.token)
        if isinstance(arg, frame_shm.FrameRef):
            if arg.key not in self.kept:
                raise ValueError("that frame is no longer kept by the renderer; render again")
            return self.kept[arg.key]
        return arg

    def _load(self, pipe, path: str, allow_scripts: bool, allow_partial: bool = False):
        scene, mesh, notes = render_jobs.load_scene(pipe, path, allow_scripts, allow_partial)
        self.scenes = {path: scene}
        return render_jobs.scene_outline(scene), mesh, notes

    # ---------------------------------------------------------------- main loop
    def run(self, niced: bool) -> None:
        self._send(("ready", niced))
        while True:
            try:
                msg = self.conn.recv()
            except (EOFError, OSError):  # the GUI process went away
                break
            if msg[0] == "close":
                break
            self._handle(msg)
        # a render in progress is not waited for long: its thread is a daemon, the process ends
        self.service.close(timeout=CLOSE_WAIT_S)
        self.conn.close()

    def _handle(self, msg: tuple) -> None:
        kind = msg[0]
        if kind == "submit":
            settings, progressive, serial = msg[1:]
            self.service.submit(settings, progressive=progressive, serial=serial)
        elif kind == "call":
            job = msg[1]
            self.service.post(self._call, lambda v, e: self._reply(job, v, e), msg[2])
        elif kind == "load":
            job = msg[1]
            self.service.post(self._load, lambda v, e: self._reply(job, v, e), *msg[2:])
        elif kind == "cancel":  # here, not queued: the job it cancels is running in the worker
            self.progress_of(msg[1]).cancel()
        else:
            log.error("unknown request %r", kind)
