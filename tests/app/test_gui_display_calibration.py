"""Display ▸ Calibrate… against the simulated six-primary display (pytest-qt, under Xvfb).

Patches go to the output window, full-screen on the chosen screen, from the worker
thread; the simulated PR-655 behind a pty measures the simulated display showing them.
Waits use qtbot.waitSignal/waitUntil.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.qt.qt_display_calibration import COLUMNS, QtDisplayCalibration, patch_rgb
from rig.display_calibration import N_TEST
from rig.simulate_display import WIRING

pytestmark = pytest.mark.gui

#: ms for one check (up to 40 fit + 30 test patches through the pty, on a busy 2-core box)
CHECK_MS = 180_000
PATCHES = 40


@pytest.fixture
def dialog(qtbot):
    from app.qt.qt_output_window import QtOutputWindow

    out = QtOutputWindow()
    qtbot.addWidget(out)
    d = QtDisplayCalibration(lambda: out, choose_file=lambda *a: "")
    qtbot.addWidget(d)
    d.patches.setValue(PATCHES)
    seen = []  # after each measured patch: its phase, the colour shown, full-screen or not
    d.progressed.connect(lambda done, total, phase: seen.append(
        (phase, tuple(out.shown[0, 0]), out.isFullScreen(), out.source.isHidden())))
    d.show()
    yield d, out, seen
    d.close()


def _cell(d, row: int, header: str) -> str:
    col = [c[0] for c in COLUMNS].index(header)
    return d.table.item(row, col).text()


def test_calibrate_recheck_after_drift_and_refit(qtbot, dialog):
    d, out, seen = dialog
    with qtbot.waitSignal(d.finished_check, timeout=CHECK_MS) as done:
        d.buttons["Calibrate"].click()
        assert not d.buttons["Calibrate"].isEnabled() and d.buttons["Stop"].isEnabled()
    assert done.args == ["calibration"]
    assert [s[0] for s in seen] == ["fit"] * PATCHES + ["verify"] * N_TEST
    assert all(full and no_controls for _p, _rgb, full, no_controls in seen)
    assert len({rgb for _p, rgb, _f, _c in seen}) > PATCHES            # patches, not one colour
    assert not out.isFullScreen() and not out.source.isHidden()        # the frame is back
    assert d.screen.painted == PATCHES + N_TEST
    assert float(_cell(d, 0, "ΔE00 mean")) <= 1.0
    assert d.progress.value() == d.progress.maximum() == N_TEST

    d.drift_hours.setValue(3000)
    with qtbot.waitSignal(d.finished_check, timeout=CHECK_MS) as done:
        d.buttons["Re-check"].click()
    assert done.args == ["after 3000 h"]
    assert _cell(d, 1, "advice") == "recalibrate" and "Refit" in d.message.text()
    assert float(_cell(d, 1, "ΔE00 mean")) > float(_cell(d, 0, "ΔE00 mean"))

    with qtbot.waitSignal(d.finished_check, timeout=CHECK_MS):
        d.buttons["Refit"].click()
    assert d.table.rowCount() == 3 and float(_cell(d, 2, "ΔE00 mean")) <= 1.0


def test_stop_ends_the_run_and_brings_the_frame_back(qtbot, dialog):
    d, out, seen = dialog
    d.progressed.connect(lambda done, total, phase: done == 3 and d.stop())
    with qtbot.waitSignal(d.failed, timeout=CHECK_MS) as failed:
        d.buttons["Calibrate"].click()
    assert "stopped after" in failed.args[0] and d.message.text().startswith("stopped")
    assert d.calibration is None and d.buttons["Calibrate"].isEnabled()
    assert not d.buttons["Refit"].isEnabled() and not out.isFullScreen()
    # the stop reaches the worker through the GUI thread: before the 4th patch or after it
    assert len(seen) in (3, 4) and f"after {len(seen)} of {PATCHES}" in failed.args[0]
    assert not out.source.isHidden()


def test_patch_colour_follows_the_projector_map():
    s = np.array([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    np.testing.assert_array_equal(patch_rgb(s, WIRING, 0), np.round(s[[4, 2, 0]] * 255))
    np.testing.assert_array_equal(patch_rgb(s, WIRING, 1), np.round(s[[5, 3, 1]] * 255))


def test_menu_opens_the_dialog_in_the_main_window(qtbot, gui_window):
    gui_window.display_calibration_action.trigger()
    d = gui_window.display_calibration_dialog()
    qtbot.waitUntil(d.isVisible)
    assert d.parent() is gui_window and d.buttons["Calibrate"].isEnabled()
    d.close()
    assert gui_window.display_calibration_dialog() is None                   # closed: gone
    gui_window.display_calibration_action.trigger()                          # a new one
    again = gui_window.display_calibration_dialog()
    assert again is not None and again.isVisible()
    again.reject()                                                           # Escape
    assert gui_window.display_calibration_dialog() is None
