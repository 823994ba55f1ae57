"""The first camera changes after opening a part, made while full renders run: no GUI stall.

A user opens a part and at once picks a standard view, orbits and zooms. Each change
lands while the previous view's full-resolution render is still running in the worker.
A 10 ms QTimer measures the event loop's latency over the whole sequence, the changes'
own preview draws and the frames' display included: its largest gap must stay under
100 ms, the very first camera change after opening too.

Known to fail (xfail): the full pass re-tessellates the part at the finer pixel footprint
(~0.5 s in OCP's BRepMesh, which holds the GIL), and every Python callback the GUI thread
makes meanwhile (the timer's, VTK's render-window callbacks during a preview draw) waits
for it: gaps of 200-300 ms, the GUI thread asleep, not on the CPU. The test prints the
measured gaps; it passes once tessellation leaves the worker's GIL (a process, or meshes
prepared at load).
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from PySide6.QtCore import QEvent, QPoint, QPointF, Qt, QTimer
from PySide6.QtGui import QMouseEvent, QWheelEvent
from PySide6.QtWidgets import QApplication

from tests.app.conftest import FRAME_TIMEOUT_MS, _has_display, wait_full_frame

pytestmark = pytest.mark.gui

#: the GUI thread's event loop may not stall longer than this
MAX_STALL_MS = 100
TICK_MS = 10
#: consecutive on-time ticks that count as an idle event loop
IDLE_TICKS = 5
#: an orbit drag: this many mouse moves of this many pixels
ORBIT_STEPS, ORBIT_STEP_PX = 4, 10
WHEEL_NOTCHES = 2


@pytest.fixture(scope="module")
def window(qapp, tmp_path_factory):
    """A window at the default size, as `spectracad gui` opens it (nothing loaded yet)."""
    if not _has_display():
        pytest.skip("GUI tests need an X server (run under xvfb-run -a)")
    from app.qt.application import DEFAULT_SIZE, make_main_window

    ini = tmp_path_factory.mktemp("qsettings") / "spectracad.ini"
    w = make_main_window(settings_path=ini, dialogs=False, size=DEFAULT_SIZE,
                         confirm_script=lambda path: False)
    yield w
    w.close()
    w.deleteLater()
    qapp.processEvents()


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


@pytest.mark.xfail(reason="the worker's OCP tessellation holds the GIL for 100s of ms (see module)",
                   raises=AssertionError, strict=False)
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
                    and np.diff(ticks[-IDLE_TICKS:]).max() * 1e3 < MAX_STALL_MS / 2,
                    timeout=FRAME_TIMEOUT_MS)
    first_tick = len(ticks) - 1
    camera = w.viewport.camera_spec()
    changes = {"front view": lambda: w.standard_view("front"),
               "orbit": lambda: orbit(w.viewport), "zoom": lambda: zoom(w.viewport)}
    during_full = []
    for name, change in changes.items():
        serial = service._latest
        # the previous view's full pass runs now: its quarter pass is out, nothing is queued
        during_full.append((serial, scale_out(handed, serial)) if name != "front view" else None)
        QTimer.singleShot(0, change)  # from the event loop, like a user's input
        qtbot.waitUntil(lambda old=camera: w.viewport.camera_spec() != old, timeout=FRAME_TIMEOUT_MS)
        camera = w.viewport.camera_spec()
        # the camera rests, a new progressive render starts: wait for its quarter pass
        qtbot.waitUntil(lambda old=serial: service._latest != old
                        and (service._latest, 0.25) in handed, timeout=FRAME_TIMEOUT_MS)
        qtbot.waitUntil(lambda: not service._pending, timeout=FRAME_TIMEOUT_MS)
    last = service._latest
    qtbot.waitUntil(lambda: (last, 1.0) in shown, timeout=FRAME_TIMEOUT_MS)
    n = len(ticks)  # and the event loop's work after the last frame (status, diagram)
    qtbot.waitUntil(lambda: len(ticks) > n + IDLE_TICKS, timeout=FRAME_TIMEOUT_MS)
    timer.stop()
    assert w.session.request.serial == last and w.session.request.settings.camera == camera
    gaps_ms = np.diff(ticks[first_tick:]) * 1e3
    for serial, scales in filter(None, during_full):
        assert scales == [0.25], f"render {serial}: the full pass had already ended ({scales})"
    print(f"\ncamera changes during full renders: {len(gaps_ms)} gaps, max {gaps_ms.max():.0f} ms, "
          f"median {np.median(gaps_ms):.0f} ms, viewport {w.viewport.pixel_size()}")
    assert gaps_ms.max() < MAX_STALL_MS, f"event loop stalled {gaps_ms.max():.0f} ms"


def scale_out(handed, serial) -> list[float]:
    """The passes of render ``serial`` the worker has handed over so far."""
    return [scale for s, scale in handed if s == serial]
