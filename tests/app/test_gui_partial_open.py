"""A CAD file refused as truncated or damaged is offered for a partial read in the window
(issue 14): yes opens what it holds with a warning saying so, no leaves the window as it was."""

from __future__ import annotations

import pytest

from tests.app.conftest import FRAME_TIMEOUT_MS, wait_full_frame
from tests.conftest import DATA

pytestmark = pytest.mark.gui

DAMAGED = DATA / "fuzz" / "iges_section_short.igs"


def test_no_keeps_the_window_and_says_why(gui_window, qtbot):
    w = gui_window
    asked = []
    w.session.confirm_partial = lambda path, reason: asked.append((path, reason)) or False
    with qtbot.waitSignal(w.notifier.notified, timeout=FRAME_TIMEOUT_MS) as blocker:
        w.open_file(str(DAMAGED))
    level, title, text = blocker.args
    assert (level, title) == ("error", f"Open {DAMAGED.name}")
    assert "not opened" in text and "--allow-partial" not in text
    assert [p for p, _ in asked] == [str(DAMAGED)]
    assert "P section has 87 lines" in asked[0][1] and "--allow-partial" not in asked[0][1]
    assert w.session.state.scene.part != str(DAMAGED)


def test_yes_opens_what_the_file_holds_with_a_warning(gui_window, qtbot):
    w = gui_window
    w.session.confirm_partial = lambda path, reason: True
    warnings = []
    w.notifier.notified.connect(lambda level, title, text: warnings.append((level, title, text)))
    wait_full_frame(qtbot, w, lambda: w.open_file(str(DAMAGED)))
    assert w.session.state.scene.part == str(DAMAGED) and w.session.state.scene.parts
    qtbot.waitUntil(lambda: any(lv == "warning" for lv, _, _ in warnings), timeout=FRAME_TIMEOUT_MS)
    level, title, text = next(m for m in warnings if m[0] == "warning")
    assert "Read partially at your request" in text and DAMAGED.name in title


def test_a_sound_file_is_not_asked_about(gui_window, qtbot, demo_path):
    w = gui_window
    w.session.confirm_partial = lambda path, reason: pytest.fail("asked about a sound file")
    wait_full_frame(qtbot, w, lambda: w.open_file(demo_path))
    assert w.session.state.scene.part == str(demo_path)
