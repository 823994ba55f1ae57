"""Closing the main window leaves no widgets and no VTK objects alive.

conftest's leak check fails the test on any top-level widget, plotter or render window
left; here the window's own Python objects must also be collected.
"""

from __future__ import annotations

import functools
import gc
import weakref

import pytest

from tests.app.conftest import GUI_SIZE, _leaked_since, _live_gui_objects, main_window, wait_full_frame

pytestmark = pytest.mark.gui


def test_close_leaves_no_widgets_or_vtk_objects(qapp, qtbot, tmp_path_factory, demo_path):
    windows = main_window(qapp, tmp_path_factory, dialogs=False, size=GUI_SIZE)
    window = next(windows)
    wait_full_frame(qtbot, window, functools.partial(window.open_file, demo_path))
    refs = [weakref.ref(o) for o in (window, window.viewport, window.viewport.plotter,
                                      window.session, window.session.worker)]
    del window
    next(windows, None)  # closes and deletes the window
    gc.collect()  # the generator's frame held the window until it ended
    alive = [r() for r in refs if r() is not None]
    assert not alive, f"still alive after close: {alive}"


def test_leak_check_sees_a_window_and_a_plotter_left_alive(qapp):
    import pyvista
    from PySide6.QtWidgets import QWidget

    before = _live_gui_objects()
    widget, plotter = QWidget(), pyvista.Plotter(off_screen=True)
    leaked = _leaked_since(before)
    assert any(d.startswith("widget QWidget") for d in leaked), leaked
    assert any(d.startswith("plotter Plotter") for d in leaked), leaked
    assert any(d.startswith("render window") for d in leaked), leaked
    plotter.close()
    widget.deleteLater()
    del widget, plotter
    assert _leaked_since(before) == []
