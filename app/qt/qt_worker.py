"""Adapt :class:`app.render_service.RenderService` callbacks to queued Qt signals.

The service calls back in its worker thread; emitting a signal of a QObject that lives
on the GUI thread queues the slot there, so widgets are only touched on the GUI thread.
``call_async`` runs ``fn(pipeline)`` in the worker without blocking the GUI thread and
delivers the result (or the exception) through the same queue.
"""

from __future__ import annotations

import threading

from PySide6.QtCore import QObject, Signal

from app.render_service import RenderService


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
