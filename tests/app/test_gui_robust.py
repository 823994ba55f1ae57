"""Robustness: a bad imported file is refused and the previous choice stays; a render that
fails puts the models back to the last settings that rendered, and later renders succeed."""

from __future__ import annotations

import shutil

import pytest

from tests.app.conftest import FRAME_TIMEOUT_MS, wait_full_frame

pytestmark = pytest.mark.gui

#: bad SPD files: name -> content (each one the pipeline's reader refuses)
BAD_SPDS = {
    "non_numeric.csv": "wavelength,value\n380,1\n480,abc\n780,1\n",
    "negative.csv": "380,1\n580,-2\n780,1\n",
    "too_few.csv": "550,1\n",
    "out_of_range.csv": "1000,1\n1200,1\n1500,2\n",
    "empty.csv": "",
    "all_zero.csv": "380,0\n580,0\n780,0\n",
    "broken.json": "{not json",
}
VIEWS = ("front", "top", "right", "iso")


@pytest.fixture(scope="module")
def opened(gui_window, demo_path, request):
    from pytestqt.qtbot import QtBot

    wait_full_frame(QtBot(request), gui_window, lambda: gui_window.open_file(demo_path))
    return gui_window


def _move_camera(qtbot, w, step: int):
    """A camera change that must render (a new standard view each time)."""
    return wait_full_frame(qtbot, w, lambda: w.standard_view(VIEWS[step % len(VIEWS)]))


def _errors(w) -> list[tuple[str, str]]:
    return [(title, text) for level, title, text in w.notifier.messages if level == "error"]


@pytest.mark.parametrize("name", sorted(BAD_SPDS))
def test_bad_spd_is_refused_and_the_next_camera_move_renders(opened, qtbot, tmp_path, name):
    w = opened
    path = tmp_path / name
    path.write_text(BAD_SPDS[name])
    before = w.session.state.spectral.illuminant
    shown_before = w.spectral_panel.illuminant.currentText()
    w.spectral_panel.pick_file = lambda: str(path)
    with qtbot.waitSignal(w.notifier.notified, timeout=FRAME_TIMEOUT_MS) as blocker:
        w.spectral_panel.import_button.click()
    level, title, text = blocker.args
    assert (level, title) == ("error", "Import illuminant")
    assert text.startswith(f"{name}: ") and "\n" not in text and str(tmp_path) not in text
    assert w.session.state.spectral.illuminant == before
    assert w.spectral_panel.illuminant.currentText() == shown_before
    errors = len(_errors(w))
    request, frame = _move_camera(qtbot, w, len(name))
    assert frame.hit.any() and request.settings.illuminant == before
    assert len(_errors(w)) == errors, "no render failed after the refusal"


def test_good_spd_is_taken(opened, qtbot, tmp_path):
    w = opened
    path = tmp_path / "warm.csv"
    path.write_text("380,0.2\n580,1\n780,1.5\n")
    w.spectral_panel.pick_file = lambda: str(path)
    request, _frame = wait_full_frame(qtbot, w, w.spectral_panel.import_button.click)
    assert request.settings.illuminant == str(path) == w.session.state.spectral.illuminant
    wait_full_frame(qtbot, w, lambda: w.session.state.spectral.__setattr__("illuminant", "D65"))


def test_bad_material_file_is_refused_in_the_scene_tree(opened, qtbot, tmp_path):
    w = opened
    path = tmp_path / "garbage.h5"
    path.write_bytes(b"not an HDF5 file")
    before = w.session.state.scene.material_of("body")
    w.scene_tree.pick_file = lambda: str(path)
    with qtbot.waitSignal(w.notifier.notified, timeout=FRAME_TIMEOUT_MS) as blocker:
        w.scene_tree.set_material("body", "Load material file…")
    level, title, text = blocker.args
    assert (level, title) == ("error", "Import material") and text.startswith("garbage.h5: ")
    assert w.session.state.scene.material_of("body") == before
    assert w.scene_tree._combos["body"].currentText() == before


def test_bad_display_profile_is_refused(opened, qtbot, tmp_path):
    w = opened
    path = tmp_path / "monitor.json"
    path.write_text('{"format": "something else"}')
    before = w.session.state.display.profile
    w.display_panel.pick_file = lambda: str(path)
    combo = w.display_panel.profile
    with qtbot.waitSignal(w.notifier.notified, timeout=FRAME_TIMEOUT_MS) as blocker:
        i = combo.findText("Load profile file…")
        combo.setCurrentIndex(i)
        combo.activated.emit(i)
    level, title, text = blocker.args
    assert (level, title) == ("error", "Import display profile") and text.startswith("monitor.json: ")
    assert w.session.state.display.profile == before == combo.currentText()


def test_material_broken_between_import_and_render_reverts(opened, qtbot, tmp_path):
    """The file passes the import check, then becomes unreadable before the render reads it."""
    from spectral.brdf.library import material_path

    w, s = opened, opened.session
    _move_camera(qtbot, w, 0)
    path = tmp_path / "soon_broken.h5"
    shutil.copy(material_path("matte-paint"), path)
    before = s.state.scene.material_of("body")
    good_frame = s.frame

    def take_broken(value: str) -> None:
        path.write_bytes(b"truncated")  # between the check and the render
        w.scene_tree._loaded("body", value)

    at_revert = []  # what the viewport shows as the models go back
    s.reverted.connect(lambda _t: at_revert.append((w.viewport.image_shown, s.frame is good_frame)))
    with qtbot.waitSignal(s.reverted, timeout=FRAME_TIMEOUT_MS) as blocker:
        s.check_import("material", str(path), take_broken, part="body")
    s.reverted.disconnect()
    text = blocker.args[0]
    assert "soon_broken.h5" in text and "back to the last settings that rendered (material map)" in text
    title, message = _errors(w)[-1]
    assert title == "Render failed" and message == text and "Auto quality" not in message
    assert s.state.scene.material_of("body") == before
    assert at_revert == [(True, True)]  # the last good frame is on screen
    qtbot.waitUntil(lambda: s.frame is not good_frame and s.request.final, timeout=FRAME_TIMEOUT_MS)
    assert s.request.settings.material_map.get("body", s.request.settings.material) == before
    errors = len(_errors(w))
    _move_camera(qtbot, w, 1)
    assert len(_errors(w)) == errors


def test_bad_illuminant_set_without_import_reverts(opened, qtbot):
    """A value that reaches the model by another road (a script, a typed name) fails one
    render, then the models go back and renders succeed."""
    w, s = opened, opened.session
    before = s.state.spectral.illuminant
    with qtbot.waitSignal(s.reverted, timeout=FRAME_TIMEOUT_MS) as blocker:
        s.state.spectral.illuminant = "no-such-lamp"
    assert "no-such-lamp" in blocker.args[0] and "illuminant" in blocker.args[0]
    assert s.state.spectral.illuminant == before
    assert w.spectral_panel.illuminant.currentText() == before
    qtbot.waitUntil(lambda: s.request.final and s.request.settings.illuminant == before
                    and s.worker.busy == 0, timeout=FRAME_TIMEOUT_MS)
    request, _frame = _move_camera(qtbot, w, 2)
    assert request.settings.illuminant == before
