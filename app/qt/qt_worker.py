"""Adapt :class:`app.core.render_service.RenderService` callbacks to queued Qt signals.

The service calls back in its worker thread; emitting a signal of a QObject that lives
on the GUI thread queues the slot there, so widgets are only touched on the GUI thread.
``call_async`` runs ``fn(pipeline)`` in the worker without blocking the GUI thread and
delivers the result (or the exception) through the same queue.

The worker thread runs niced (``WORKER_NICE``, Linux per-thread): on 2 cores the render's
ray-casting and kernel threads otherwise take the CPU from Mesa's software-GL threads and
the X server that every preview draw of the GUI thread waits for (camera changes during a
full pass: max event-loop gap ~120 -> ~100 ms, tests/app/test_gui_camera_stall.py).
"""

from __future__ import annotations

import logging
import os
import threading

from PySide6.QtCore import QObject, Signal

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

    def __init__(self, pipeline_factory, *, synchronous: bool = False, parent=None):
        super().__init__(parent)
        self.service = RenderService(pipeline_factory, self.frame_ready.emit, self.failed.emit,
                                     synchronous=synchronous)
        self.call_done.connect(self._deliver)
        self._threads: list[threading.Thread] = []
        self.busy = 0
        self.niced = not synchronous and self.service.call(lambda _pipe: lower_thread_priority())

    @property
    def pipeline(self):
        return self.service.pipeline

    def submit(self, settings, *, progressive: bool = True) -> int:
        return self.service.submit(settings, progressive=progressive)

    def is_current(self, request) -> bool:
        return self.service.is_current(request)

    def call_async(self, fn, on_done, on_error=None) -> None:
        """Run ``fn(pipeline)`` after the queued renders; ``on_done(result)`` on the GUI thread."""
        self.busy += 1
        callback = (on_done, on_error)
        if self.service.synchronous:
            self._run_call(fn, callback)
            return
        # RenderService.call blocks its caller: a short-lived waiter thread keeps the GUI free
        t = threading.Thread(target=self._run_call, args=(fn, callback), daemon=True)
        self._threads = [x for x in self._threads if x.is_alive()] + [t]
        t.start()

    def _run_call(self, fn, callback) -> None:
        try:
            result = self.service.call(fn)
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
