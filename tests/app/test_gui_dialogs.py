"""The window's user-facing paths: drag and drop, File dialogs, error dialog, scripts, output screen.

The file chooser and the yes/no question are the window's ``_choose_file`` and ``_ask``
hooks (stubs here, Qt's modal dialogs in the app); the notifier shows its real
non-modal dialog.
"""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QMimeData, QPointF, Qt, QUrl
from PySide6.QtGui import QDragEnterEvent, QDropEvent, QGuiApplication
from PySide6.QtWidgets import QApplication

from tests.app.conftest import FRAME_TIMEOUT_MS, GUI_SIZE, main_window, wait_full_frame

pytestmark = [pytest.mark.gui,
              # PySide6 marks QDragEnterEvent's only constructor deprecated (no replacement)
              pytest.mark.filterwarnings("ignore:Function.*QDragEnterEvent:DeprecationWarning")]

#: a pixel counts as lit above this 8-bit level (any channel)
LIT_LEVEL = 16
#: at least this share of the output's pixels must be lit (the part covers a good part of it)
MIN_LIT_SHARE = 0.02
SCRIPT = '''import cadquery as cq
result = cq.Workplane("XY").box(10, 8, 4)
'''


@pytest.fixture(scope="module")
def window(qapp, tmp_path_factory):
    """A window with real notifier dialogs and the window's own script confirmation."""
    yield from main_window(qapp, tmp_path_factory, dialogs=True, size=GUI_SIZE)


def _mime(*paths) -> QMimeData:
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(p)) for p in paths])
    return mime


def _drop_on_viewport(window, mime: QMimeData) -> bool:
    """Drag ``mime`` over the middle of the viewport and drop it, as the window system does.

    The events go to the top-level window, which hands them to the widget under the
    cursor that accepts drops. Returns whether the drag was accepted.
    """
    handle = window.windowHandle()
    pos = QPointF(window.viewport.mapTo(window, window.viewport.rect().center()))
    enter = QDragEnterEvent(pos.toPoint(), Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier)
    QApplication.sendEvent(handle, enter)
    if not enter.isAccepted():
        return False
    drop = QDropEvent(pos, Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier)
    QApplication.sendEvent(handle, drop)
    return True


def _scene_file(window) -> str:
    return str(window.session.state.scene.part)


def _idle(qtbot, window) -> None:
    """Wait until the worker has no job of ours left (loads, spectral info, exports)."""
    qtbot.waitUntil(lambda: window.session.worker.busy == 0, timeout=FRAME_TIMEOUT_MS)


def test_dropping_a_step_file_on_the_viewport_opens_it(window, qtbot, data_dir):
    path = data_dir / "cad" / "red_cube_blue_cylinder.step"
    assert not window.viewport.plotter.interactor.acceptDrops()  # pyvistaqt's own reader is off
    request, frame = wait_full_frame(qtbot, window, lambda: _drop_on_viewport(window, _mime(path)))
    assert _scene_file(window) == str(path)
    assert frame.hit.any() and window.viewport.image_shown
    assert window.scene_tree.topLevelItemCount() == len(window.session.state.scene.parts) >= 2


def test_dropping_other_files_is_refused_quietly(window, qtbot, tmp_path):
    _idle(qtbot, window)
    before, n = _scene_file(window), len(window.notifier.messages)
    note = tmp_path / "notes.txt"
    note.write_text("not CAD")
    assert not _drop_on_viewport(window, QMimeData())  # no urls: not even accepted
    _drop_on_viewport(window, _mime(note))
    assert window.session.worker.busy == 0 and _scene_file(window) == before
    assert len(window.notifier.messages) == n


def test_file_open_dialog_opens_the_chosen_file(window, qtbot, data_dir, monkeypatch):
    path = data_dir / "cad" / "screw.step"
    _idle(qtbot, window)
    asked = []
    monkeypatch.setattr(window, "_choose_file", lambda *a: asked.append(a) or str(path))
    wait_full_frame(qtbot, window, window.actions_by_name[("open_dialog", None)].trigger)
    _idle(qtbot, window)
    assert asked[0][0] == "open" and "*.step" in asked[0][3]
    assert _scene_file(window) == str(path) and window.session.frame.hit.any()
    # cancelled: nothing happens
    monkeypatch.setattr(window, "_choose_file", lambda *a: "")
    window.actions_by_name[("open_dialog", None)].trigger()
    assert window.session.worker.busy == 0 and _scene_file(window) == str(path)


def test_export_dialog_writes_the_chosen_file(window, qtbot, tmp_path, monkeypatch):
    from spectral import images

    target = tmp_path / "chosen.png"
    _idle(qtbot, window)
    asked = []
    sizes = []  # the export-size question: its default is the viewport's size (the shown frame)
    monkeypatch.setattr(window, "_choose_file", lambda *a: asked.append(a) or str(target))
    monkeypatch.setattr(window, "ask_export_size", lambda default: sizes.append(default) or default)
    with qtbot.waitSignal(window.session.exported, timeout=FRAME_TIMEOUT_MS):
        window.actions_by_name[("export_dialog", "png")].trigger()
    assert asked[0][0] == "save" and asked[0][2].endswith(".png")
    assert sizes == [window.session.frame.size]
    assert np.array_equal(images.read_png(target), window.session.frame.srgb)
    monkeypatch.setattr(window, "_choose_file", lambda *a: "")
    window.actions_by_name[("export_dialog", "png")].trigger()
    assert window.session.worker.busy == 0 and sorted(tmp_path.iterdir()) == [target]


def test_broken_file_shows_an_error_dialog_and_the_app_keeps_working(window, qtbot, data_dir,
                                                                     tmp_path):
    broken = tmp_path / "broken.step"
    broken.write_text("ISO-10303-21;\nHEADER;\nthis is not a STEP file\n")
    _idle(qtbot, window)
    with qtbot.waitSignal(window.notifier.notified, timeout=FRAME_TIMEOUT_MS) as blocker:
        window.open_file(broken)
    level, title, text = blocker.args
    box = window.notifier.box
    assert level == "error" and box is not None and box.isVisible() and not box.isModal()
    assert broken.name in box.windowTitle() + box.text()
    box.close()
    good = data_dir / "cad" / "red_cube_blue_cylinder.step"
    wait_full_frame(qtbot, window, lambda: window.open_file(good))
    assert _scene_file(window) == str(good) and window.session.frame.hit.any()


def test_script_runs_only_when_the_user_says_yes(window, qtbot, tmp_path, monkeypatch):
    marker = tmp_path / "ran"
    script = tmp_path / "block.py"
    script.write_text(f"open({str(marker)!r}, 'w').close()\n" + SCRIPT)
    _idle(qtbot, window)
    before, frame = _scene_file(window), window.session.frame
    questions = []
    monkeypatch.setattr(window, "_ask", lambda title, text: questions.append(text) or False)
    assert not window.open_file(script)
    assert script.name in questions[0]
    assert not marker.exists() and window.session.worker.busy == 0
    assert _scene_file(window) == before and window.session.frame is frame
    monkeypatch.setattr(window, "_ask", lambda title, text: True)
    wait_full_frame(qtbot, window, lambda: window.open_file(script))
    assert marker.exists() and _scene_file(window) == str(script)
    assert window.session.frame.hit.any()


def _lit_share(widget) -> float:
    img = widget.grab().toImage().convertToFormat(widget.grab().toImage().Format.Format_RGB888)
    w, h = img.width(), img.height()
    arr = np.frombuffer(img.constBits(), np.uint8).reshape(h, img.bytesPerLine())[:, :3 * w]
    return float((arr.reshape(h, w, 3).max(axis=2) > LIT_LEVEL).mean())


def test_output_window_full_screen_on_the_chosen_screen(window, qtbot, data_dir):
    from app.qt.qt_output_window import SOURCES
    from tests.app.test_gui_window import _select

    if window.session.request is None:
        part = data_dir / "cad" / "red_cube_blue_cylinder.step"
        wait_full_frame(qtbot, window, lambda: window.open_file(part))
    if window.session.request.settings.display.profile != "six-primary":
        wait_full_frame(qtbot, window, lambda: _select(window.display_panel.profile, "six-primary"))
    window.show_output()
    out = window.output_window
    screens = QGuiApplication.screens()
    out.screen_choice.setCurrentIndex(len(screens) - 1)
    chosen = screens[-1]
    out.toggle_full_screen()
    qtbot.waitUntil(lambda: out.isFullScreen() and out.geometry() == chosen.geometry())
    assert out.screen() is chosen
    for source in SOURCES:  # sRGB, then the two projectors' RGB outputs of the six signals
        out.source.setCurrentText(source)
        qtbot.waitUntil(lambda: _lit_share(out.image) > MIN_LIT_SHARE)
    out.toggle_full_screen()
    qtbot.waitUntil(lambda: not out.isFullScreen())
    out.close()
