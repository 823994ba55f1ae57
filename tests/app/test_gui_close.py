"""Closing the main window leaves no widgets and no VTK objects alive."""

from __future__ import annotations

import functools
import gc
import weakref

import pytest
from PySide6.QtCore import QCoreApplication, QEvent

from tests.app.conftest import GUI_SIZE, _has_display, wait_full_frame

pytestmark = pytest.mark.gui


def _vtk_objects() -> int:
    from vtkmodules.vtkCommonCore import vtkObjectBase

    return sum(issubclass(type(o), vtkObjectBase) for o in gc.get_objects())  # type(): no proxy deref


def test_close_leaves_no_widgets_or_vtk_objects(qapp, qtbot, tmp_path, demo_path):
    if not _has_display():
        pytest.skip("GUI tests need an X server (run under xvfb-run -a)")
    from app.qt.application import make_main_window

    gc.collect()
    widgets_before = set(map(id, qapp.topLevelWidgets()))
    vtk_before = _vtk_objects()
    window = make_main_window(settings_path=tmp_path / "s.ini", dialogs=False, size=GUI_SIZE)
    wait_full_frame(qtbot, window, functools.partial(window.open_file, demo_path))
    refs = [weakref.ref(o) for o in (window, window.viewport, window.viewport.plotter,
                                      window.session, window.session.worker)]
    window.close()
    window.deleteLater()
    del window
    qtbot.waitUntil(lambda: not [w for w in qapp.topLevelWidgets() if id(w) not in widgets_before
                                 and w.isVisible()])
    for _ in range(3):  # deleteLater needs the DeferredDelete events delivered
        QCoreApplication.sendPostedEvents(None, QEvent.DeferredDelete)
        qapp.processEvents()
        gc.collect()
    alive = [r() for r in refs if r() is not None]
    assert not alive, f"still alive after close: {alive}"
    assert _vtk_objects() <= vtk_before
    leftover = [w for w in qapp.topLevelWidgets() if id(w) not in widgets_before]
    assert not leftover, f"top-level widgets left: {leftover}"
