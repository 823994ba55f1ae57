"""GUI test helpers: a main window on the demo scene, and waits for shown frames.

The GUI tests need an X server (``xvfb-run -a``, as ``make test`` runs them); without
one they skip. Renders are small (the window is 1000×600) to stay fast on 2 cores.
"""

from __future__ import annotations

import os

import pytest

GUI_SIZE = (1000, 600)
#: a first render includes loading the part and JIT-cached kernels: generous on a busy CI box
FRAME_TIMEOUT_MS = 180_000


def _has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def main_window(qapp, tmp_path_factory, **options):
    """Yield a main window made with ``options`` (its QSettings in a temporary file), then
    close it; skips without an X server. The body of every module's window fixture."""
    if not _has_display():
        pytest.skip("GUI tests need an X server (run under xvfb-run -a)")
    from app.qt.application import make_main_window

    ini = tmp_path_factory.mktemp("qsettings") / "spectracad.ini"
    window = make_main_window(settings_path=ini, **options)
    yield window
    window.close()
    window.deleteLater()
    qapp.processEvents()


@pytest.fixture(scope="module")
def gui_window(qapp, tmp_path_factory):
    """A main window with nothing open yet (module-scoped: one per test file)."""
    yield from main_window(qapp, tmp_path_factory, dialogs=False, size=GUI_SIZE,
                           confirm_script=lambda path: False)


def full_frame(request, frame) -> bool:
    return request.scale == 1.0


def wait_full_frame(qtbot, window, action, timeout=FRAME_TIMEOUT_MS):
    """Run ``action()`` and wait until a full-resolution frame is shown; returns (request, frame)."""
    with qtbot.waitSignal(window.session.frame_shown, timeout=timeout,
                          check_params_cb=full_frame) as blocker:
        action()
    return blocker.args


@pytest.fixture(scope="module")
def demo_path():
    from app.demo import demo_part

    return str(demo_part())
