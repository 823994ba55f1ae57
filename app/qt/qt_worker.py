"""Adapt :class:`app.core.render_service.RenderService` callbacks to queued Qt signals.

The service calls back in its worker thread; emitting a signal of a QObject that lives
on the GUI thread queues the slot there, so widgets are only touched on the GUI thread.
``call_async`` runs ``fn(pipeline)`` in the worker without blocking the GUI thread and
delivers the result (or the exception) through the same queue.

The worker thread runs niced (``WORKER_NICE``, Linux per-thread): on 2 cores the render's
ray-casting and kernel threads otherwise take the CPU from Mesa's software-GL threads and
the X server that every preview draw of the GUI thread waits for (camera changes during a
full pass: max event-loop gap ~120 -> ~100 ms, tests/app/test_gui_camera_stall.py).

By default (``process=None`` and ``SPECTRACAD_RENDER_PROCESS`` unset or "1") the service is a
:class:`~app.core.render_process.RenderProcess`: the renderer runs in a niced child process and
the GUI thread no longer shares a GIL with it (bench/gui_latency.py). Jobs must then be
module-level functions with picklable arguments (``call_async(fn, ..., args=(...))``), the
pipeline is not reachable from this process (``pipeline`` is None) and frames carry no band
images (exports resolve the frame in the child). ``synchronous=True`` always runs in the caller.
"""

from __future__ import annotations

import logging
import os
import threading

from PySide6.QtCore import QObject, Signal

from app.core.render_process import RenderProcess, use_render_process
from app.core.render_service import RenderService

log = logging.getLogger(__name__)
#: niceness added to the render worker thread (Linux: per thread); the threads it starts
#: (ray-casting pools, numba's workers) inherit it
WORKER_NICE = int(os.environ.get("SPECTRACAD_WORKER_NICE", "10"))


def lower_thread_priority(increment: int = WORKER_NICE) -> bool:
    """Make the calling thread ``increment`` nicer; False where the OS does not allow it."""
    if increment <= 0 or not hasattr(os, "setpriority"):
        return False
    tid = threading.get_native_id()
    try:
        os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + increment)
    except OSError as exc:  # a sandbox may forbid it: the app still works, less smoothly
        log.warning("could not lower the render thread's priority: %s", exc)
        return False
    return True


class QtRenderWorker(QObject):
    """Qt face of the render worker: ``frame_ready(request, frame)``, ``failed(what, exc)``."""

    frame_ready = Signal(object, object)
    failed = Signal(object, object)
    call_done = Signal(object, object, object)  # callback, result, exception

    def __init__(self, pipeline_factory, *, synchronous: bool = False, process: bool | None = None,
                 parent=None):
        super().__init__(parent)
        self.process = not synchronous and (use_render_process() if process is None else process)
        if self.process:
            self.service = RenderProcess(self.frame_ready.emit, self.failed.emit, nice=WORKER_NICE)
        else:
            self.service = RenderService(pipeline_factory, self.frame_ready.emit, self.failed.emit,
                                         synchronous=synchronous)
        self.call_done.connect(self._deliver)
        self._threads: list[threading.Thread] = []
        self.busy = 0
        self._niced = not synchronous and not self.process and self.service.call(
            lambda _pipe: lower_thread_priority())

    @property
    def niced(self) -> bool:
        """The renderer runs at a lower priority (the render process: once it has started)."""
        return self.service.niced if self.process else self._niced

    @property
    def pipeline(self):
        return self.service.pipeline

    def submit(self, settings, *, progressive: bool = True) -> int:
        return self.service.submit(settings, progressive=progressive)

    def is_current(self, request) -> bool:
        return self.service.is_current(request)

    def call_async(self, fn, on_done, on_error=None, *, args: tuple = ()) -> None:
        """Run ``fn(pipeline, *args)`` after the queued renders; ``on_done(result)`` on the GUI
        thread (``on_error(exc)``, else the ``failed`` signal, when it raises)."""
        self._start_call(lambda: self.service.call(fn, *args), (on_done, on_error))

    def load_async(self, path: str, allow_scripts: bool, on_done, on_error=None, *, then=None,
                   allow_partial: bool = False) -> None:
        """Load a CAD file in the worker; ``on_done((scene, preview mesh, notes))``, with
        ``then(scene)``'s value appended when ``then`` is given.

        In the render process the scene stays there and ``scene`` is its outline
        (:func:`app.core.render_jobs.scene_outline`: no kernel shapes). ``then`` runs in this
        process off the GUI thread (niced), after the load: it may be any callable (the
        material library's CAD-colour match, whose swatch cache lives here).
        """
        def call():
            scene, mesh, notes = self.service.load(path, allow_scripts, allow_partial)
            if then is None:
                return scene, mesh, notes
            if not self.service.synchronous:  # a short-lived waiter thread: the GUI thread first
                lower_thread_priority()
            return scene, mesh, notes, then(scene)

        self._start_call(call, (on_done, on_error))

    def _start_call(self, call, callback) -> None:
        self.busy += 1
        if self.service.synchronous:
            self._run_call(call, callback)
            return
        # the service's call blocks its caller: a short-lived waiter thread keeps the GUI free
        t = threading.Thread(target=self._run_call, args=(call, callback), daemon=True)
        self._threads = [x for x in self._threads if x.is_alive()] + [t]
        t.start()

    def _run_call(self, call, callback) -> None:
        try:
            result = call()
        except Exception as exc:  # delivered to the caller's error slot or the notifier
            self.call_done.emit(callback, None, exc)
            return
        self.call_done.emit(callback, result, None)

    def _deliver(self, callback, result, exc) -> None:
        self.busy -= 1
        on_done, on_error = callback
        if exc is None:
            on_done(result)
        elif on_error is not None:
            on_error(exc)
        else:
            self.failed.emit("task", exc)

    def close(self) -> None:
        self.service.close()
        for t in self._threads:
            t.join(5.0)
        self._threads.clear()
