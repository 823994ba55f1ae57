"""GUI test helpers: a main window on the demo scene, waits for shown frames, and a leak check.

The GUI tests need an X server (``xvfb-run -a``, as ``make test`` runs them); without
one they skip. Renders are small (the window is 1000×600) to stay fast on 2 cores.

Every GUI test (marked ``gui`` or using ``qapp``/``qtbot``) fails when it leaves a Qt
top-level widget, a PyVista plotter or a VTK render window alive that it created; every
test module fails (at its last test's teardown) when its module-scoped windows do
(pyvista's and napari's leak fixtures).
"""

from __future__ import annotations

import gc
import os
import sys

import pytest

GUI_SIZE = (1000, 600)
#: a first render includes loading the part and JIT-cached kernels: generous on a busy CI box
FRAME_TIMEOUT_MS = 180_000


def _has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def main_window(qapp, tmp_path_factory, *, thread_worker: bool = False, **options):
    """Yield a main window made with ``options`` (its QSettings in a temporary file), then
    close it; skips without an X server. The body of every module's window fixture.

    ``thread_worker`` renders in a thread of this process (the fallback worker: tests that
    read ``frame.bands`` or run closures in the worker) instead of the render process.
    """
    if not _has_display():
        pytest.skip("GUI tests need an X server (run under xvfb-run -a)")
    from app.core.render_process import ENV_SWITCH
    from app.qt.application import make_main_window

    ini = tmp_path_factory.mktemp("qsettings") / "spectracad.ini"
    saved = os.environ.get(ENV_SWITCH)
    if thread_worker:
        os.environ[ENV_SWITCH] = "0"  # read once, when the window's worker is made
    try:
        window = make_main_window(settings_path=ini, **options)
    finally:
        if thread_worker:
            os.environ.pop(ENV_SWITCH) if saved is None else os.environ.__setitem__(ENV_SWITCH, saved)
    yield window
    window.close()
    window.deleteLater()
    _flush_deletes()


@pytest.fixture(scope="module")
def gui_window(qapp, tmp_path_factory):
    """A main window with nothing open yet (module-scoped: one per test file)."""
    yield from main_window(qapp, tmp_path_factory, dialogs=False, size=GUI_SIZE,
                           confirm_script=lambda path: False)


@pytest.fixture(scope="module")
def opened(gui_window, demo_path, request):
    """The module's main window with the demo part open and its first full frame shown."""
    from pytestqt.qtbot import QtBot

    wait_full_frame(QtBot(request), gui_window, lambda: gui_window.open_file(demo_path))
    return gui_window


def worker_counters(window) -> dict:
    """How often each pipeline stage ran in the window's renderer (thread or process)."""
    from app.core import render_jobs

    return window.session.worker.service.call(render_jobs.counters)


def full_frame(request, frame) -> bool:
    """The full-resolution frame with every pass of the request's spp."""
    return request.final


def wait_full_frame(qtbot, window, action, timeout=FRAME_TIMEOUT_MS):
    """Run ``action()`` and wait until a full-resolution frame is shown; returns (request, frame)."""
    with qtbot.waitSignal(window.session.frame_shown, timeout=timeout,
                          check_params_cb=full_frame) as blocker:
        action()
    return blocker.args


def assert_loop_turned(ticks, start: float, end: float, slices: int = 4) -> None:
    """The GUI event loop turned throughout ``[start, end]`` (s, perf_counter): a timer tick
    in each of ``slices`` equal slices of that span.

    A functional check relative to the work's own duration, not a wall-clock bound: a GUI
    thread that waits for the worker for more than one slice of the work fails however fast
    or loaded the machine is. The latency figures themselves are benchmarks (bench/).
    """
    import numpy as np

    inside = [t for t in ticks if start <= t <= end]
    slices = max(1, min(slices, len(inside) // 5))  # a short render: fewer, wider slices
    counts = np.histogram(inside, bins=np.linspace(start, end, slices + 1))[0]
    assert counts.min() > 0, (f"the event loop stood still for a 1/{slices} slice of a "
                              f"{(end - start) * 1e3:.0f} ms job (ticks per slice {counts.tolist()})")


def process_alive(pid: int) -> bool:
    """The process exists and is not a zombie (an orphan's exit is reaped by whoever adopts it)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.fixture(scope="module")
def demo_path():
    from app.demo import demo_part

    return str(demo_part())


# ---------------------------------------------------------------------- leak check
#: Qt's own top-level widgets, made once on first use and reused for the whole process
QT_SINGLETON_WIDGETS = ("QTipLabel",)


def _flush_deletes() -> None:
    """Deliver pending deleteLater()s and collect Python garbage (three rounds: a deletion
    can post further deletions)."""
    from PySide6.QtCore import QCoreApplication, QEvent

    app = QCoreApplication.instance()
    for _ in range(3):
        if app is not None:
            QCoreApplication.sendPostedEvents(None, QEvent.DeferredDelete)
            app.processEvents()
        gc.collect()


def vtk_render_windows() -> list:
    """The VTK render windows Python holds (type(): no VTK proxy is dereferenced)."""
    from vtkmodules.vtkRenderingCore import vtkRenderWindow

    return [o for o in gc.get_objects() if issubclass(type(o), vtkRenderWindow)]


def _cpp_address(widget) -> int:
    """The widget's C++ address: its Python wrapper (and id()) may be made anew per call."""
    import shiboken6

    return shiboken6.getCppPointer(widget)[0]


def _may_leak(widget) -> bool:
    """A parentless window, or an owned one left open; a hidden owned window (a combo
    box's popup, a dialog kept for reuse) goes with its owner, which is checked itself."""
    if widget.metaObject().className() in QT_SINGLETON_WIDGETS:
        return False
    return widget.parent() is None or widget.isVisible()


def _describe(widget) -> str:
    parent = widget.parent()
    owner = f" of {parent.metaObject().className()}" if parent is not None else ""
    return f"widget {widget.metaObject().className()} {widget.windowTitle()!r}{owner}"


def _live_gui_objects() -> dict[object, str]:
    """key (C++ address, or id() of a plotter) -> description of every top-level widget,
    open plotter and VTK render window."""
    live: dict[int, str] = {}
    if "PySide6.QtWidgets" in sys.modules:
        from PySide6.QtWidgets import QApplication

        if QApplication.instance() is not None:
            live.update((_cpp_address(w), _describe(w)) for w in QApplication.topLevelWidgets()
                        if _may_leak(w))
    if "pyvista" in sys.modules:
        from pyvista.plotting.plotter import _ALL_PLOTTERS  # pyvista's registry of open plotters

        live.update((id(p), f"plotter {type(p).__name__} {name}") for name, p in _ALL_PLOTTERS.items())
    if "vtkmodules.vtkRenderingCore" in sys.modules:
        live.update((w.__this__, f"render window {type(w).__name__}") for w in vtk_render_windows())
    return live


def _leaked_since(before: dict[object, str]) -> list[str]:
    if not before and "PySide6.QtWidgets" not in sys.modules and "pyvista" not in sys.modules:
        return []
    _flush_deletes()
    return sorted(d for i, d in _live_gui_objects().items() if i not in before)


def _close_leftovers(before: dict[object, str]) -> None:
    """Close what leaked, so one leak fails one test, not every test after it."""
    from PySide6.QtWidgets import QApplication

    for w in QApplication.topLevelWidgets():
        if _may_leak(w) and _cpp_address(w) not in before:
            w.close()
            if w.parent() is None:  # a child window is its parent's to delete
                w.deleteLater()
    if "pyvista" in sys.modules:
        from pyvista.plotting.plotter import _ALL_PLOTTERS

        for p in [p for p in _ALL_PLOTTERS.values() if id(p) not in before]:
            p.close()
    _flush_deletes()


def _is_gui_test(item) -> bool:
    return item.get_closest_marker("gui") is not None or {"qapp", "qtbot"} & set(item.fixturenames)


@pytest.fixture(scope="module", autouse=True)
def _no_gui_leaks_per_module():
    """Module-scoped windows are closed by the end of their module."""
    before = _live_gui_objects()
    yield
    leaked = _leaked_since(before)
    if leaked:
        _close_leftovers(before)
        pytest.fail("left alive by this module's fixtures: " + "; ".join(leaked), pytrace=False)


@pytest.fixture(autouse=True)
def _no_gui_leaks(request):
    """A GUI test closes and deletes every widget, plotter and render window it made."""
    if not _is_gui_test(request.node):
        yield
        return
    before = _live_gui_objects()
    yield
    leaked = _leaked_since(before)
    if leaked:
        _close_leftovers(before)
        pytest.fail("left alive by this test: " + "; ".join(leaked), pytrace=False)
