"""One worker thread for the rig's blocking calls; results come back as queued signals.

Device exchanges must not overlap (one serial port, one command at a time), so every
manual operation goes through a single-thread executor in submission order. The plan
estimate has its own thread (it touches no device) and keeps only the newest request:
a stale estimate is dropped on arrival. ``synchronous=True`` runs calls inline (tests of
the widgets' logic without threads).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

from PySide6.QtCore import QObject, Signal


class QtRigWorker(QObject):
    """``submit(fn, on_done, on_error)``: ``fn()`` in the worker, callbacks on the GUI thread."""

    finished = Signal(object, object, object)   # callbacks, result, exception
    busy_changed = Signal(int)                   # operations queued or running

    def __init__(self, *, name: str = "rig", synchronous: bool = False, parent=None):
        super().__init__(parent)
        self.synchronous = synchronous
        self._pool = None if synchronous else ThreadPoolExecutor(1, thread_name_prefix=name)
        self.pending = 0
        self.finished.connect(self._deliver)

    def submit(self, fn, on_done, on_error=None) -> None:
        self.pending += 1
        self.busy_changed.emit(self.pending)
        callbacks = (on_done, on_error)
        if self._pool is None:
            self._run(fn, callbacks)
        else:
            self._pool.submit(self._run, fn, callbacks)

    def _run(self, fn, callbacks) -> None:
        try:
            result = fn()
        except Exception as exc:  # delivered to the caller's error slot, never lost
            self.finished.emit(callbacks, None, exc)
            return
        self.finished.emit(callbacks, result, None)

    def _deliver(self, callbacks, result, exc) -> None:
        self.pending -= 1
        self.busy_changed.emit(self.pending)
        on_done, on_error = callbacks
        if exc is None:
            on_done(result)
        elif on_error is not None:
            on_error(exc)

    def close(self, wait: bool = True) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=wait, cancel_futures=True)
            self._pool = None


class QtLatest(QObject):
    """Keep only the newest request's answer (the plan estimate)."""

    def __init__(self, worker: QtRigWorker, parent=None):
        super().__init__(parent)
        self.worker, self.generation = worker, 0

    def submit(self, fn, on_done, on_error) -> None:
        self.generation += 1
        gen = self.generation
        self.worker.submit(fn, lambda r: gen == self.generation and on_done(r),
                           lambda e: gen == self.generation and on_error(e))
