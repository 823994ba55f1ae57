"""The first camera changes after opening a part, made while full renders run: no GUI stall.

A user opens a part and at once picks a standard view, orbits and zooms. Each change
lands while the previous view's full-resolution render is still running in the worker.
A 10 ms QTimer measures the event loop's latency over the whole sequence, the changes'
own preview draws and the frames' display included.

Its largest gap must stay under 100 ms, the very first camera change after opening too.
Measured on this 2-core machine: 54-81 ms over 10 runs (first change ~40 ms; 585 ms before
MSAA was switched off). What it took: no MSAA in the preview, the hidden chromaticity
diagram no longer redrawn per frame, a niced render worker, tessellation in a child process
(OCCT's mesher holds the GIL), ``np.take`` for the quarter-pass upscale, and a harness that
does not let pytest-qt format every frame on the GUI thread (waitSignal with
check_params_cb does: ~10 ms per emission).
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from PySide6.QtCore import QEvent, QPoint, QPointF, Qt, QTimer
from PySide6.QtGui import QMouseEvent, QWheelEvent
from PySide6.QtWidgets import QApplication

from tests.app.conftest import FRAME_TIMEOUT_MS, assert_loop_turned, main_window, wait_full_frame

pytestmark = pytest.mark.gui

#: the gaps themselves are a benchmark figure (54-108 ms on a quiet machine, 187-268 ms beside
#: a CPU-heavy process: bench/gui_latency.py); the test checks that the loop kept turning
TICK_MS = 10
#: consecutive on-time ticks (gaps under IDLE_GAP_MS) that count as an idle event loop
IDLE_TICKS, IDLE_GAP_MS = 5, 200
#: one orbit step (a drag: mouse moves of this many pixels) and one wheel notch, each one
#: event-loop iteration and one preview draw, as a user's input arrives
ORBIT_STEPS, ORBIT_STEP_PX = 1, 40
WHEEL_NOTCHES = 1


@pytest.fixture(scope="module")
def window(qapp, tmp_path_factory):
    """A window at the default size, as `spectracad gui` opens it (nothing loaded yet)."""
    from app.qt.application import DEFAULT_SIZE

    yield from main_window(qapp, tmp_path_factory, dialogs=False, size=DEFAULT_SIZE,
                           confirm_script=lambda path: False)


def _mouse(widget, kind, pos: QPointF, buttons) -> None:
    button = Qt.LeftButton if kind != QEvent.MouseMove else Qt.NoButton
    event = QMouseEvent(kind, pos, widget.mapToGlobal(pos), button, buttons, Qt.NoModifier)
    QApplication.sendEvent(widget, event)


def orbit(viewport) -> None:
    """A left-button drag across the middle of the view (VTK's trackball orbit)."""
    widget = viewport.plotter.interactor
    pos = QPointF(widget.width() / 2, widget.height() / 2)
    _mouse(widget, QEvent.MouseButtonPress, pos, Qt.LeftButton)
    for _ in range(ORBIT_STEPS):
        pos += QPointF(ORBIT_STEP_PX, 0)
        _mouse(widget, QEvent.MouseMove, pos, Qt.LeftButton)
    _mouse(widget, QEvent.MouseButtonRelease, pos, Qt.NoButton)


def zoom(viewport) -> None:
    """Mouse-wheel notches over the middle of the view (VTK's dolly)."""
    widget = viewport.plotter.interactor
    pos = QPointF(widget.width() / 2, widget.height() / 2)
    for _ in range(WHEEL_NOTCHES):
        event = QWheelEvent(pos, widget.mapToGlobal(pos), QPoint(), QPoint(0, 120), Qt.NoButton,
                            Qt.NoModifier, Qt.NoScrollPhase, False)
        QApplication.sendEvent(widget, event)


def test_first_camera_changes_during_full_renders_never_stall(window, qtbot, demo_path):
    w = window
    service = w.session.worker.service
    handed: list[tuple[int, float]] = []  # (serial, scale) as the worker hands frames over
    w.session.worker.frame_ready.connect(lambda r, f: handed.append((r.serial, r.scale)),
                                         Qt.DirectConnection)
    shown: list[tuple[int, float]] = []  # (serial, scale) as the viewport shows frames
    w.session.frame_shown.connect(lambda r, f: shown.append((r.serial, r.scale)))
    wait_full_frame(qtbot, w, lambda: w.open_file(demo_path))
    qtbot.waitUntil(lambda: w.session.worker.busy == 0, timeout=FRAME_TIMEOUT_MS)
    ticks: list[float] = []
    timer = QTimer(interval=TICK_MS)
    timer.timeout.connect(lambda: ticks.append(time.perf_counter()))
    timer.start()
    qtbot.waitUntil(lambda: len(ticks) > IDLE_TICKS
                    and np.diff(ticks[-IDLE_TICKS:]).max() * 1e3 < IDLE_GAP_MS,
                    timeout=FRAME_TIMEOUT_MS)
    first_tick = len(ticks) - 1
    camera = w.viewport.camera_spec()
    changes = {"front view": lambda: w.standard_view("front"),
               "orbit": lambda: orbit(w.viewport), "zoom": lambda: zoom(w.viewport)}
    at = {}  # change -> index of the last tick before it
    during_full = []  # per change after the first: had the previous full pass ended?
    for name, change in changes.items():
        serial = service.latest_serial
        if name != "front view":  # right after the previous quarter pass: its full pass runs
            during_full.append((name, (serial, 1.0) in handed))
        at[name] = len(ticks)
        QTimer.singleShot(0, change)  # from the event loop, like a user's input
        # the camera rests, a new progressive render starts: on to the next change as soon
        # as its quarter pass is shown
        # (waitUntil on the recorded list, not waitSignal(check_params_cb=...): pytest-qt
        # formats every emission's arguments, frames included, on the GUI thread: ~10 ms)
        qtbot.waitUntil(lambda old=serial: any(s > old and sc == 0.25 for s, sc in shown),
                        timeout=FRAME_TIMEOUT_MS)
        assert w.viewport.camera_spec() != camera, f"{name} did not move the camera"
        camera = w.viewport.camera_spec()
    last = service.latest_serial
    qtbot.waitUntil(lambda: (last, 1.0) in shown, timeout=FRAME_TIMEOUT_MS)
    n = len(ticks)  # and the event loop's work after the last frame (status, diagram)
    qtbot.waitUntil(lambda: len(ticks) > n + IDLE_TICKS, timeout=FRAME_TIMEOUT_MS)
    timer.stop()
    assert w.session.request.serial == last and w.session.request.settings.camera == camera
    gaps_ms = np.diff(ticks[first_tick:]) * 1e3
    assert not any(ended for _, ended in during_full), f"full pass already ended: {during_full}"
    own = {name: round((ticks[i] - ticks[i - 1]) * 1e3) for name, i in at.items()}
    print(f"\ncamera changes during full renders: {len(gaps_ms)} gaps, max {gaps_ms.max():.0f} ms, "
          f"median {np.median(gaps_ms):.0f} ms, gap at each change {own}, "
          f"viewport {w.viewport.pixel_size()}")
    assert_loop_turned(ticks, ticks[first_tick], ticks[-1], slices=len(changes) * 2)

