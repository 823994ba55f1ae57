"""The render service in its own process, so the GUI thread never waits for the renderer's GIL.

:class:`RenderProcess` has the API of :class:`app.core.render_service.RenderService`
(``submit``, ``is_current``, ``latest_serial``, ``queued_jobs``, ``call``, ``load``,
``close``). A ``spawn`` child (never a fork of the Qt/VTK process) runs a plain
``RenderService`` on its own pipeline; this side keeps two daemon threads: a sender (the GUI
thread only appends to an outbox; older unsent renders are dropped there, newest wins) and a
receiver that waits in ``Connection.poll`` (GIL-free) and turns the child's messages into the
service's callbacks. Frames come back through shared memory (:mod:`app.core.frame_shm`).

Jobs are ``fn(pipeline, *args)`` pickled by reference: module-level functions with picklable
arguments (:mod:`app.core.render_jobs`); a closure is refused with a ``TypeError``. A frame
this side received stands for the child's copy of it (which has the band images); a
:class:`~app.core.export_job.Progress` argument is proxied (the child's reports reach it, its
cancel reaches the child while the job runs). Scenes
load in the child (:meth:`load`); this side receives an outline and the preview mesh.

A child that dies is reported through ``on_error("render process", error)``, waiting calls
fail, and a new child starts (the open part is loaded again): the next render works.
"""

from __future__ import annotations

import itertools
import logging
import multiprocessing
import os
import pickle
import sys
import threading
import types
import weakref
from contextlib import contextmanager

from app.core import frame_shm
from app.core.export_job import ExportCancelled, Progress
from app.core.frame import Frame
from app.core.render_server import ProgressRef
from app.core.render_service import NewestWins

log = logging.getLogger(__name__)
#: "0" runs the GUI's renderer in a thread of the GUI process (the fallback); default: a child process
ENV_SWITCH = "SPECTRACAD_RENDER_PROCESS"
POLL_S = 0.5  # how often the receiver checks that the child is alive while it is silent


class RenderProcessError(RuntimeError):
    """The render process stopped, could not start, or could not send a result back."""


def use_render_process() -> bool:
    """True unless :data:`ENV_SWITCH` is "0" (the thread worker)."""
    return os.environ.get(ENV_SWITCH, "1").strip() != "0"


class RenderProcess(NewestWins):
    """A render service whose worker is a child process; see the module docstring.

    Parameters
    ----------
    on_result : callable(request, frame), called in the receiver thread.
    on_error : callable(request or "render process", exception), called in the receiver thread.
    nice : niceness added to the whole child process (all its threads).
    """

    synchronous = False
    pipeline = None  # the pipeline lives in the child

    def __init__(self, on_result, on_error, *, nice: int = 0):
        self._ctx = multiprocessing.get_context("spawn")
        self._on_result, self._on_error, self._nice = on_result, on_error, nice
        self._serial, self._jobs = itertools.count(1), itertools.count(1)
        self._lock = threading.Lock()
        self._calls: dict[int, tuple[threading.Event, dict]] = {}
        self._refs: weakref.WeakKeyDictionary[Frame, int] = weakref.WeakKeyDictionary()
        self._progress: dict[int, Progress] = {}  # token -> Progress of a job in the child
        self._tokens = itertools.count(1)
        self._loaded = None  # (path, scripts, partial) of the newest load: replayed into a new child
        self._closing = False
        self._children: list[int] = []
        self.niced = False
        self.restarts = 0
        self._start()

    # ---------------------------------------------------------------- child lifecycle
    def _start(self) -> None:
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(target=_serve, args=(child, os.getpid(), self._nice),
                                 name="spectracad-render", daemon=True)
        with _main_module_hidden():
            proc.start()
        child.close()
        self._children.append(proc.pid)
        self._proc, self._conn, self._ready = proc, parent, threading.Event()
        self._outbox: list[tuple] = []
        self._out_cv = threading.Condition()
        self._sender = threading.Thread(target=self._send_loop, args=(parent, self._out_cv, self._outbox),
                                        name="render-process-send", daemon=True)
        self._receiver = threading.Thread(target=self._receive_loop, args=(proc, parent, self._ready),
                                          name="render-process-receive", daemon=True)
        self._sender.start()
        self._receiver.start()

    @property
    def pid(self) -> int:
        """The current child's process id."""
        return self._proc.pid

    @property
    def pids(self) -> tuple[int, ...]:
        """Every child started so far (restarts included): none may outlive :meth:`close`."""
        return tuple(self._children)

    def wait_ready(self, timeout: float | None = None) -> bool:
        """Wait until the current child has started (imports done); False on timeout."""
        return self._ready.wait(timeout)

    def _post(self, msg: tuple) -> None:
        with self._out_cv:
            if msg[0] == "submit":  # an unsent older render is stale: the child would drop it
                self._outbox[:] = [m for m in self._outbox if m[0] != "submit"]
            self._outbox.append(msg)
            self._out_cv.notify()

    @staticmethod
    def _send_loop(conn, cv, outbox) -> None:
        while True:
            with cv:
                while not outbox:
                    cv.wait()
                msg = outbox.pop(0)
            if msg is None:
                return
            try:
                conn.send(msg)
            except (OSError, ValueError):  # the child is gone: the receiver reports it
                return
            if msg[0] == "close":
                return

    def _receive_loop(self, proc, conn, ready) -> None:
        while True:
            try:
                if not conn.poll(POLL_S):
                    if proc.is_alive():
                        continue
                    break
                msg = conn.recv()
            except (EOFError, OSError):
                break
            if msg[0] == "ready":
                self.niced = msg[1]
                ready.set()
                continue
            try:
                self._dispatch(msg)
            except Exception:  # a callback's bug must not end the receiver: later frames still come
                log.exception("handling the render process's %r failed", msg[0])
        proc.join(5.0)
        if not self._closing:
            self._died(proc, ready.is_set())

    def _dispatch(self, msg: tuple) -> None:
        kind = msg[0]
        if kind == "frame":
            request, key, name, layout, timings, stats = msg[1:]
            if self._closing or not self.is_current(request):
                frame_shm.discard(name)  # stale on arrival: never copied
                return
            frame = frame_shm.frame_from_shm(name, layout, timings, stats)
            self._refs[frame] = key
            self._on_result(request, frame)
        elif kind == "failed":
            self._on_error(msg[1], msg[2])
        elif kind == "reply":
            self._finish(msg[1], msg[2], msg[3])
        elif kind == "progress":
            with self._lock:
                progress = self._progress.get(msg[1])
            if progress is not None:
                try:
                    progress.report(msg[2])
                except ExportCancelled:  # cancelled here meanwhile: the child hears of it
                    pass

    def _finish(self, job, value, error) -> None:
        with self._lock:
            waiting = self._calls.pop(job, None)
        if waiting is not None:
            event, box = waiting
            box["value"], box["error"] = value, error
            event.set()

    def _fail_calls(self, error: Exception) -> None:
        with self._lock:
            jobs = list(self._calls)
        for job in jobs:
            self._finish(job, None, error)

    def _died(self, proc, was_ready: bool) -> None:
        self._discard_segments(proc.pid)
        code = proc.exitcode
        if not was_ready:
            error = RenderProcessError(f"the renderer could not start (exit code {code})")
            self._fail_calls(error)
            self._on_error("render process", error)
            return
        error = RenderProcessError(f"the renderer stopped unexpectedly (exit code {code}) and was "
                                   "restarted; the next change renders again")
        log.error("%s", error)
        self._fail_calls(error)
        self.restarts += 1
        with self._out_cv:
            self._outbox.append(None)  # ends the old sender
            self._out_cv.notify()
        self._start()
        if self._loaded is not None:
            self._post(("load", None, *self._loaded))
        self._on_error("render process", error)

    def _discard_segments(self, child_pid: int) -> None:
        """Unlink frames a child wrote but this side never read (its death, close)."""
        mark = f"{frame_shm.segment_prefix(os.getpid())}{child_pid}-"
        for name in frame_shm.leftover_segments(os.getpid()):
            if name.startswith(mark):
                frame_shm.discard(name)

    # ---------------------------------------------------------------- API (any thread)
    def submit(self, settings, *, progressive: bool = False) -> int:
        """Queue a render in the child (see :meth:`RenderService.submit`); returns its id."""
        serial = next(self._serial)
        self._latest = serial
        self._post(("submit", settings, progressive, serial))
        return serial

    @property
    def queued_jobs(self) -> int:
        """Jobs sent to the child and not answered yet."""
        with self._lock:
            return len(self._calls)

    def call(self, fn, *args):
        """Run ``fn(pipeline, *args)`` in the child after its queued renders; its value or error.

        Raises ``TypeError`` when ``fn`` or an argument cannot be pickled (a lambda, a closure).
        """
        tokens: list[int] = []
        try:
            args = tuple(self._portable(a, tokens) for a in args)
            try:
                payload = pickle.dumps((fn, args))
            except (pickle.PicklingError, AttributeError, TypeError) as exc:
                raise TypeError(f"{getattr(fn, '__qualname__', fn)!r} cannot run in the render process "
                                "(a module-level function with picklable arguments can)") from exc
            return self._ask("call", payload)
        finally:
            with self._lock:
                for token in tokens:
                    self._progress.pop(token, None)

    def _portable(self, arg, tokens: list[int]):
        """``arg`` as it travels: a shown frame by reference, a Progress as a proxy."""
        if isinstance(arg, Frame) and arg in self._refs:
            return frame_shm.FrameRef(self._refs[arg])
        if isinstance(arg, Progress):
            token = next(self._tokens)
            with self._lock:
                self._progress[token] = arg
            tokens.append(token)
            arg.when_cancelled(lambda: self._cancel(token))
            return ProgressRef(token)
        return arg

    def _cancel(self, token: int) -> None:
        with self._lock:
            running = token in self._progress
        if running:  # a job that has ended needs no cancel
            self._post(("cancel", token))

    def load(self, path: str, allow_scripts: bool, allow_partial: bool = False):
        """Load ``path`` in the child (its pipeline renders it); (outline, preview mesh, notes).

        The outline is :func:`app.core.render_jobs.scene_outline` of the child's scene.
        """
        self._loaded = (str(path), bool(allow_scripts), bool(allow_partial))
        return self._ask("load", *self._loaded)

    def _ask(self, kind: str, *payload):
        event, box, job = threading.Event(), {}, next(self._jobs)
        with self._lock:
            if self._closing:
                raise RuntimeError("the render service was closed before this job ran")
            self._calls[job] = (event, box)
        self._post((kind, job, *payload))
        event.wait()
        if box["error"] is not None:
            raise box["error"]
        return box["value"]

    def close(self, timeout: float = 5.0) -> None:
        """Stop the child (killed after ``timeout``); waiting calls fail; no segment is left."""
        if self._closing:
            return
        self._closing = True
        self._post(("close",))
        self._sender.join(timeout)
        self._proc.join(timeout)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(5.0)
        self._receiver.join(timeout)
        self._conn.close()
        self._fail_calls(RuntimeError("the render service was closed before this job ran"))
        for pid in self._children:
            self._discard_segments(pid)


@contextmanager
def _main_module_hidden():
    """Hide ``__main__`` from spawn while a child starts: spawn re-imports the parent's main
    script in the child, and a script that imports Qt or VTK at its top would load them there
    (the child's target is this module's :func:`_serve`, it needs nothing from the script)."""
    main = sys.modules.get("__main__")
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        if main is not None:
            sys.modules["__main__"] = main


# ---------------------------------------------------------------------- child side
def _serve(conn, owner_pid: int, nice: int) -> None:
    """Child main: a render server on ``conn`` until "close" or the parent goes away."""
    from cad import mesh_worker

    os.environ[mesh_worker.ENV_SWITCH] = "0"  # meshing here holds only this process's GIL
    # the parent starts it as a daemon (ended with the GUI process), but its own children must
    # be allowed: CAD files are read in a forked, limited child (cad.guard)
    multiprocessing.current_process().daemon = False
    niced = False
    if nice > 0 and hasattr(os, "nice"):
        try:
            os.nice(nice)
            niced = True
        except OSError as exc:
            log.warning("could not lower the render process's priority: %s", exc)
    from app.core.render_server import RenderServer

    RenderServer(conn, owner_pid).run(niced)
