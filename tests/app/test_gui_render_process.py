"""The window's renderer is a child process by default; closing the window ends it."""

from __future__ import annotations

import functools
import os

import pytest

from app.core import frame_shm, render_jobs
from app.core.render_process import RenderProcess
from tests.app.conftest import GUI_SIZE, main_window, process_alive, wait_full_frame

pytestmark = pytest.mark.gui


def test_closing_the_window_leaves_no_render_process(qapp, qtbot, tmp_path_factory, demo_path):
    windows = main_window(qapp, tmp_path_factory, dialogs=False, size=GUI_SIZE)
    window = next(windows)
    worker = window.session.worker
    assert worker.process and isinstance(worker.service, RenderProcess)
    wait_full_frame(qtbot, window, functools.partial(window.open_file, demo_path))
    assert window.viewport.image_shown and window.session.frame.bands == {}  # bands stay there
    pids = list(worker.service.pids)
    assert pids and all(process_alive(pid) for pid in pids)
    assert worker.service.call(render_jobs.counters)["raycast"] >= 1
    # a camera change in flight when the window closes: its frame must not outlive the close
    window.standard_view("front")
    del window, worker
    next(windows, None)  # closes and deletes the window
    assert not any(process_alive(pid) for pid in pids), "a render process outlived its window"
    assert frame_shm.leftover_segments(os.getpid()) == []
