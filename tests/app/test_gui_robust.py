"""Robustness: a bad imported file is refused and the previous choice stays; a render that
fails puts the models back to the last settings that rendered, and later renders succeed;
exports are written atomically, at any size, with progress and the last folder remembered."""

from __future__ import annotations

import shutil

import numpy as np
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
    assert w.status.currentMessage() == f"Render failed: {blocker.args[0]}"  # the real cause
    assert "Auto quality" not in w.status.currentMessage()
    assert s.state.spectral.illuminant == before
    assert w.spectral_panel.illuminant.currentText() == before
    qtbot.waitUntil(lambda: s.request.final and s.request.settings.illuminant == before
                    and s.worker.busy == 0, timeout=FRAME_TIMEOUT_MS)
    request, _frame = _move_camera(qtbot, w, 2)
    assert request.settings.illuminant == before


# ---------------------------------------------------------------------- exports
def _export(qtbot, w, kind, path, size=None):
    """Export and wait for it; returns the paths written."""
    with qtbot.waitSignal(w.session.exported, timeout=FRAME_TIMEOUT_MS) as blocker:
        w.export(kind, path, size)
    return blocker.args[1]


def _idle(qtbot, w) -> None:
    qtbot.waitUntil(lambda: w.session.worker.busy == 0 and not w.export_runner.running,
                    timeout=FRAME_TIMEOUT_MS)


def test_png_export_at_1600x1200_is_rendered_at_that_size(opened, qtbot, tmp_path):
    from spectral import images

    w, s = opened, opened.session
    _move_camera(qtbot, w, 3)
    _idle(qtbot, w)
    shown, request = s.frame, s.request
    target = tmp_path / "big.png"
    target.write_bytes(b"old")  # an earlier export: replaced only once the new one is whole
    seen = []
    progress = w.export("png", target, (1600, 1200))  # the old file stays while the view renders
    task = w.export_runner.running[-1]
    task.progressed.connect(lambda f: seen.append((f, target.read_bytes())))
    assert task.dialog.labelText() == "Exporting big.png…" and not progress.cancelled
    with qtbot.waitSignal(s.exported, timeout=FRAME_TIMEOUT_MS) as blocker:
        pass
    assert blocker.args[1] == [target]
    img = images.read_png(target)
    assert img.shape == (1200, 1600, 3) and img.max() > 0
    assert seen and all(old == b"old" for _f, old in seen)
    assert [f for f, _ in seen] == sorted(f for f, _ in seen)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.png"]  # no temporary left
    assert s.frame is shown and s.request is request  # the viewport's frame is untouched
    _idle(qtbot, w)
    assert w.export_runner.running == []


def test_export_at_a_size_equals_the_pipeline_render_at_that_size(opened, qtbot, tmp_path):
    """Not an upscale of the viewport: the same pixels as a new pipeline at that size."""
    from app.core.pipeline import Pipeline
    from spectral import images

    w, s = opened, opened.session
    _idle(qtbot, w)
    settings = s.request.settings
    (png,) = _export(qtbot, w, "png", tmp_path / "small.png", (320, 240))
    (exr,) = _export(qtbot, w, "exr", tmp_path / "small.exr", (160, 120))
    # the part read again here: with the render process this side holds only its outline
    expected = Pipeline.from_settings(settings.with_(width=320, height=240)).render().srgb
    assert np.abs(images.read_png(png).astype(int) - expected).max() <= 1
    v, wl = images.read_spectral_exr(exr)
    assert v.shape == (120, 160, wl.size) and v.max() > 0


def test_a_failed_export_leaves_no_temporary(opened, qtbot, tmp_path):
    w = opened
    _idle(qtbot, w)
    taken = tmp_path / "taken.png"
    taken.mkdir()  # the file is written, the rename onto the target fails
    with qtbot.waitSignal(w.notifier.notified, timeout=FRAME_TIMEOUT_MS) as blocker:
        w.export("png", taken, (64, 48))
    assert blocker.args[:2] == ["error", "Export png"]
    assert blocker.args[2] == "taken.png: cannot be replaced (Is a directory)"
    _idle(qtbot, w)
    assert [p.name for p in tmp_path.iterdir()] == ["taken.png"] and not any(taken.iterdir())


def test_a_cancelled_export_writes_nothing(opened, qtbot, tmp_path):
    w = opened
    _idle(qtbot, w)
    progress = w.export("png", tmp_path / "never.png", (800, 600))
    from PySide6.QtWidgets import QPushButton

    w.export_runner.running[-1].dialog.findChild(QPushButton).click()  # the dialog's Cancel button
    assert progress.cancelled
    _idle(qtbot, w)
    assert list(tmp_path.iterdir()) == []
    assert w.status.timings.text() == "export of never.png cancelled: nothing written"


def test_export_dialogs_start_in_the_last_folder(opened, qtbot, tmp_path, monkeypatch):
    from PySide6.QtCore import QSettings

    from app.qt.qt_export import LAST_FOLDER

    w = opened
    _idle(qtbot, w)
    folder = tmp_path / "renders"
    asked, sizes = [], []
    monkeypatch.setattr(w, "_choose_file", lambda *a: asked.append(a) or str(folder / f"v{len(asked)}.json"))
    monkeypatch.setattr(w, "ask_export_size", lambda default: sizes.append(default) or default)
    with qtbot.waitSignal(w.session.exported, timeout=FRAME_TIMEOUT_MS):
        w.export_dialog("settings")
    assert (folder / "v1.json").is_file() and sizes == []  # a view JSON has no size to ask
    with qtbot.waitSignal(w.session.exported, timeout=FRAME_TIMEOUT_MS):
        w.export_dialog("settings")
    assert asked[1][2] == str(folder / "view.json")
    assert QSettings(w.qsettings.fileName(), QSettings.IniFormat).value(LAST_FOLDER) == str(folder)
    monkeypatch.setattr(w, "ask_export_size", lambda default: None)  # size dialog cancelled
    w.export_dialog("png")
    assert asked[2][2] == str(folder / "view.png") and not (folder / "v3.json").exists()
    assert w.export_runner.running == []
    assert sorted(p.name for p in folder.iterdir()) == ["v1.json", "v2.json"]


def test_auto_quality_leaves_a_render_failure_to_the_render(opened, qtbot, tmp_path):
    """The issue: a bad file was reported as an "Auto quality" failure (the chooser ran on the
    settings that broke the render). After the revert the chooser runs again quietly."""
    from spectral.brdf.library import material_path

    w, s = opened, opened.session
    quality = s.state.quality
    w.quality_panel.target.setValue(10.0)  # a loose target: a short choice
    w.quality_panel.set_mode("auto")
    try:
        qtbot.waitUntil(lambda: not quality.busy and bool(quality.report), timeout=FRAME_TIMEOUT_MS)
        errors = len(_errors(w))
        path = tmp_path / "soon_broken.h5"
        shutil.copy(material_path("matte-paint"), path)

        def take_broken(value: str) -> None:
            path.write_bytes(b"truncated")
            w.scene_tree._loaded("body", value)

        with qtbot.waitSignal(s.reverted, timeout=FRAME_TIMEOUT_MS):
            s.check_import("material", str(path), take_broken, part="body")
        qtbot.waitUntil(lambda: not quality.busy and s.worker.busy == 0 and s.request.final
                        and "failed" not in quality.report, timeout=FRAME_TIMEOUT_MS)
        titles = [title for title, _text in _errors(w)[errors:]]
        assert titles == ["Render failed"]
    finally:
        w.quality_panel.set_mode("manual")


def test_the_export_size_dialog_starts_at_the_viewport_size_with_presets(qtbot):
    from app.qt.qt_export import ExportSizeDialog

    dialog = ExportSizeDialog((640, 480))
    qtbot.addWidget(dialog)
    assert dialog.chosen() == (640, 480) and dialog.preset.currentText() == "Viewport (640×480)"
    dialog.preset.setCurrentText("3840×2160 (4K UHD)")
    assert dialog.chosen() == (3840, 2160)
    dialog.preset.setCurrentText("1920×1080 (Full HD)")
    dialog.width_box.setValue(1234)
    assert dialog.chosen() == (1234, 1080)
