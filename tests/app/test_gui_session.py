"""Sessions, undo/redo and camera bookmarks in the main window.

Undo of a material, a light, an illuminant change renders the previous frame again, pixel
for pixel; a saved session opened in a fresh window renders the saved frame pixel for
pixel; autosave writes the recovery file a crash leaves behind, and the next start restores it.
"""

from __future__ import annotations

import contextlib
import json
import shutil

import numpy as np
import pytest

from app.core.settings import CameraSpec
from tests.app.conftest import GUI_SIZE, _flush_deletes, wait_full_frame

pytestmark = pytest.mark.gui


@contextlib.contextmanager
def fresh_window(ini):
    """A new main window whose QSettings (and recovery file) are at ``ini``; closed after."""
    from app.qt.application import make_main_window

    window = make_main_window(settings_path=ini, dialogs=False, size=GUI_SIZE,
                              confirm_script=lambda path: False)
    try:
        yield window
    finally:
        window.close()
        window.deleteLater()
        _flush_deletes()


def _select(combo, text: str) -> None:
    i = combo.findText(text)
    assert i >= 0, f"{text!r} not offered"
    combo.setCurrentIndex(i)
    combo.activated.emit(i)


def _action(w, method: str):
    return w.actions_by_name[(method, None)]


def _shown(w):
    """(the settings rendered, the shown frame's sRGB) of the newest full frame."""
    return w.session.request.settings, w.session.frame.srgb.copy()


def _undo_redo_restores(qtbot, w, change, undo_text: str) -> None:
    """``change()`` renders something else; Edit ▸ Undo renders the frame before it again,
    pixel for pixel, and Edit ▸ Redo the changed one."""
    before, before_px = _shown(w)
    wait_full_frame(qtbot, w, change)
    after, after_px = _shown(w)
    assert after != before and not np.array_equal(after_px, before_px)
    qtbot.waitUntil(lambda: _action(w, "history.undo").isEnabled())
    assert _action(w, "history.undo").text() == f"&Undo {undo_text}"
    wait_full_frame(qtbot, w, _action(w, "history.undo").trigger)
    settings, px = _shown(w)
    assert settings == before and np.array_equal(px, before_px)
    assert _action(w, "history.redo").isEnabled()
    wait_full_frame(qtbot, w, _action(w, "history.redo").trigger)
    settings, px = _shown(w)
    assert settings == after and np.array_equal(px, after_px)


def test_menus_and_shortcuts(opened):
    w = opened
    shortcut = {m: _action(w, m).shortcut().toString() for m in (
        "session_files.save", "session_files.save_as", "history.undo", "history.redo", "bookmarks.add")}
    assert shortcut == {"session_files.save": "Ctrl+S", "session_files.save_as": "Ctrl+Shift+S",
                        "history.undo": "Ctrl+Z", "history.redo": "Ctrl+Shift+Z", "bookmarks.add": "Ctrl+B"}
    titles = [a.text() for a in w.menuBar().actions()]
    assert titles.index("&Edit") == titles.index("&File") + 1
    assert not _action(w, "history.undo").isEnabled()  # nothing done since the part opened


def test_undo_of_a_material_change(opened, qtbot):
    w = opened
    _undo_redo_restores(qtbot, w, lambda: w.scene_tree.set_material("body", "matte-paint"),
                        "material of body")
    assert w.session.state.scene.material_of("body") == "matte-paint"


def test_undo_of_a_light_change(opened, qtbot):
    w = opened
    _undo_redo_restores(qtbot, w, lambda: w._light_moved(0, (0.6, 0.2, -0.8)), "light 1")


def test_undo_of_an_illuminant_change(opened, qtbot):
    w = opened
    _undo_redo_restores(qtbot, w, lambda: _select(w.spectral_panel.illuminant, "A"), "illuminant")
    assert w.session.state.spectral.illuminant == "A"


def test_undo_of_a_light_group_change(opened, qtbot):
    w = opened
    lights = w.session.state.lights
    _undo_redo_restores(qtbot, w, lambda: setattr(lights, "group_scale", {"key": 0.4}), "intensity of key")


def test_undo_of_a_display_change(opened, qtbot):
    w = opened
    _undo_redo_restores(qtbot, w, lambda: _select(w.display_panel.profile, "P3"), "display profile")
    assert w.display_panel.profile.currentText() == "P3"


def test_camera_moves_are_not_undone(opened, qtbot):
    w = opened
    text = _action(w, "history.undo").text()
    wait_full_frame(qtbot, w, lambda: w.standard_view("top"))
    qtbot.wait(10)  # past the history's zero-delay recording
    assert _action(w, "history.undo").text() == text


def test_bookmarks_add_go_to_delete_and_undo(opened, qtbot):
    w = opened
    wait_full_frame(qtbot, w, lambda: w.standard_view("front"))
    front = w.session.state.view.camera
    w.bookmarks.ask_name = lambda default: "front"
    _action(w, "bookmarks.add").trigger()
    assert [m.name for m in w.bookmarks.bookmarks] == ["front"]
    go_to = next(a for a in w.menus["&View/&Bookmarks"].actions() if a.text() == "front")
    assert go_to.shortcut().toString() == "Ctrl+1"
    wait_full_frame(qtbot, w, lambda: w.standard_view("iso"))
    request, _frame = wait_full_frame(qtbot, w, go_to.trigger)
    assert request.settings.camera == front
    w.bookmarks.ask_name = lambda default: ""  # cancelled: nothing added
    _action(w, "bookmarks.add").trigger()
    assert len(w.bookmarks.bookmarks) == 1
    qtbot.waitUntil(lambda: _action(w, "history.undo").text() == "&Undo add bookmark front")
    w.bookmarks.delete(0)
    assert w.bookmarks.bookmarks == () and not any(
        a.text() == "front" for a in w.menus["&View/&Bookmarks"].actions())
    qtbot.waitUntil(lambda: _action(w, "history.undo").text() == "&Undo delete bookmark front")
    _action(w, "history.undo").trigger()
    assert [m.name for m in w.bookmarks.bookmarks] == ["front"]


def _review(qtbot, w):
    """Change a material, the illuminant, a light, bookmark a view and look from a custom camera."""
    wait_full_frame(qtbot, w, lambda: w.scene_tree.set_material("lens", "metal"))
    wait_full_frame(qtbot, w, lambda: _select(w.spectral_panel.illuminant, "FL2"))
    wait_full_frame(qtbot, w, lambda: w._light_moved(0, (-0.3, 0.5, -0.8)))
    w.bookmarks.add("mine")
    cam = w.session.state.view.camera
    eye = tuple(t + 0.8 * (e - t) for e, t in zip(cam.eye, cam.target, strict=True))  # closer
    wait_full_frame(qtbot, w, lambda: w.session.set_camera(CameraSpec(
        view="custom", eye=eye, target=cam.target, up=cam.up, fov_deg=cam.fov_deg)))


def test_a_saved_session_reopens_pixel_equal_in_a_fresh_window(opened, qtbot, tmp_path, monkeypatch):
    w = opened
    _review(qtbot, w)
    saved, saved_px = _shown(w)
    path = tmp_path / "review.scsession"
    monkeypatch.setattr(w, "_choose_file", lambda *a: str(tmp_path / "review"))  # suffix added
    _action(w, "session_files.save").trigger()  # no file yet: Save asks for one
    assert path.is_file() and w.session_files.path == path
    data = json.loads(path.read_text())
    assert data["format"] == "spectracad-session" and data["bookmarks"][-1]["name"] == "mine"
    assert data["settings"]["spectral"]["illuminant"] == "FL2"
    monkeypatch.setattr(w, "_choose_file", lambda *a: pytest.fail("Save asked again"))
    w.session_files.path.unlink()
    _action(w, "session_files.save").trigger()  # the second time: the same file, no question
    assert json.loads(path.read_text()) == data
    with fresh_window(tmp_path / "fresh.ini") as fresh:
        asked = []
        monkeypatch.setattr(fresh, "_choose_file", lambda *a: asked.append(a) or str(path))
        wait_full_frame(qtbot, fresh, lambda: _action(fresh, "open_dialog").trigger())  # File ▸ Open
        assert "*.scsession" in asked[0][3].split(";;")[0]
        settings, px = _shown(fresh)
        assert settings == saved
        assert np.array_equal(px, saved_px)
        assert fresh.bookmarks.bookmarks == w.bookmarks.bookmarks and len(w.bookmarks.bookmarks) >= 1
        assert fresh.recent_files()[0] == str(path) and fresh.windowTitle().endswith("review.scsession")
        assert fresh.session_files.path == path
        assert not fresh.history.stack.canUndo()  # a new history starts at the opened session


def test_an_invalid_session_is_refused_with_one_line_and_the_scene_stays(opened, tmp_path):
    w = opened
    bad = tmp_path / "bad.scsession"
    bad.write_text(json.dumps({"format": "spectracad-session", "version": 7}))
    part = w.session.state.scene.part
    assert not w.open_file(bad)
    level, _title, text = w.notifier.messages[-1]
    assert level == "error" and text == f"{bad}: version: expected an integer 1..1, got 7"
    assert w.session.state.scene.part == part


def test_autosave_and_recovery_after_a_crash(qtbot, tmp_path, demo_path):
    ini = tmp_path / "spectracad.ini"
    ini.write_text("[General]\nautosave_s=0.05\n")  # the autosave delay (30 s by default)
    with fresh_window(ini) as w:
        files = w.session_files
        wait_full_frame(qtbot, w, lambda: w.open_file(demo_path))
        files.recovery_path.unlink(missing_ok=True)
        wait_full_frame(qtbot, w, lambda: _select(w.spectral_panel.illuminant, "A"))
        qtbot.waitUntil(files.recovery_path.is_file)
        assert files.recovery_path.parent == tmp_path
        saved, saved_px = _shown(w)
        left = shutil.copy(files.recovery_path, tmp_path / "left.scsession")
    assert not (tmp_path / "recovery.scsession").exists()  # a clean exit removes it
    with fresh_window(ini) as w:
        assert not w.session_files.offer_recovery()  # nothing to restore after a clean exit
    shutil.copy(left, tmp_path / "recovery.scsession")  # what a crash leaves: newer than the exit
    with fresh_window(ini) as w:
        asked = []
        w._ask = lambda title, text: asked.append(title) or True
        request, _frame = wait_full_frame(qtbot, w, lambda: w.session_files.offer_recovery())
        assert asked == ["Restore the last session?"]
        assert request.settings == saved and np.array_equal(w.session.frame.srgb, saved_px)
        assert w.session_files.path is None  # Save asks for a name, never writes the recovery file
