"""Basics of the main window at its default size (1280×800): Fit, standard-view shortcuts,
the Help menu, and messages in the user's words."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QObject, Qt, QUrl, Slot
from PySide6.QtGui import QDesktopServices, QKeySequence

import cad
from app.qt import qt_help
from tests.app.conftest import main_window, wait_full_frame
from tests.cad.test_views import corners, project

pytestmark = pytest.mark.gui

DEFAULT_SIZE = (1280, 800)
#: share of the viewport's width or height the framed part spans after Fit (cad.views.FILL = 0.9)
FRAMED_SPAN = 0.6


@pytest.fixture(scope="module")
def window(qapp, tmp_path_factory):
    yield from main_window(qapp, tmp_path_factory, dialogs=False, size=DEFAULT_SIZE,
                           confirm_script=lambda path: False)


@pytest.fixture(scope="module")
def opened(window, demo_path, request):
    from pytestqt.qtbot import QtBot

    wait_full_frame(QtBot(request), window, lambda: window.open_file(demo_path))
    return window


def _action(window, method, arg=None):
    return window.actions_by_name[(method, arg)]


def _in_view(window) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the part's bounding-box corners fall in the viewport now (column, row, depth)."""
    spec = window.viewport.camera_spec()
    w, h = window.viewport.pixel_size()
    cam = cad.Camera(eye=spec.eye, target=spec.target, up=spec.up, fov_deg=spec.fov_deg, width=w, height=h)
    return project(cam, corners(window.session.scene_bounds()))


def _direction(window) -> np.ndarray:
    spec = window.viewport.camera_spec()
    d = np.subtract(spec.target, spec.eye)
    return d / np.linalg.norm(d)


# ---------------------------------------------------------------------- Fit and views
def test_fit_frames_the_part_again_after_a_pan_and_a_zoom_out(opened, qtbot):
    w = opened
    cam = w.viewport.plotter.camera
    size = np.ptp(np.asarray(w.session.scene_bounds()), axis=0).max()
    wait_full_frame(qtbot, w, lambda: (cam.Azimuth(40), cam.Elevation(15), cam.OrthogonalizeViewUp(),
                                       w.viewport.refresh()))
    looking = _direction(w)
    eye, target = np.asarray(cam.GetPosition()), np.asarray(cam.GetFocalPoint())
    shift = np.asarray(cam.GetViewUp()) * size * 3  # pan the part out of view, then zoom far out
    wait_full_frame(qtbot, w, lambda: (cam.SetFocalPoint(*(target + shift)),
                                       cam.SetPosition(*(target + shift + (eye - target) * 6)),
                                       w.viewport.refresh()))
    col, row, _ = _in_view(w)
    vw, vh = w.viewport.pixel_size()
    assert not np.all((row >= 0) & (row <= vh)), "the pan moved the part (partly) out of view"
    wait_full_frame(qtbot, w, lambda: _action(w, "fit_view").trigger())
    np.testing.assert_allclose(_direction(w), looking, atol=1e-6)  # Fit keeps the direction
    col, row, depth = _in_view(w)
    assert np.all(depth > 0) and np.all((col >= -1) & (col <= vw + 1) & (row >= -1) & (row <= vh + 1))
    assert max(np.ptp(col) / vw, np.ptp(row) / vh) > FRAMED_SPAN
    assert w.session.frame.hit.mean() > 0.05  # and the spectral render shows it


def test_f_key_fits_and_standard_views_have_their_shortcuts(opened, qtbot):
    w = opened
    assert _action(w, "fit_view").shortcut() == QKeySequence("F")
    for name, keys in (("front", "Alt+1"), ("top", "Alt+5"), ("iso", "Alt+0")):
        action = _action(w, "standard_view", name)
        assert action.shortcut() == QKeySequence(keys)
        wait_full_frame(qtbot, w, action.trigger)
        expected = cad.standard_view(w.session.scene_bounds(), name, *w.viewport.pixel_size())
        np.testing.assert_allclose(w.viewport.camera_spec().eye, expected.eye, rtol=1e-9, atol=1e-6)


def test_no_two_actions_share_a_shortcut(window):
    seen: dict[str, str] = {}
    for path, label, keys in qt_help.action_rows(window):
        for key in filter(None, keys.split(", ")):
            assert key not in seen, f"{key} is both {seen[key]} and {path} ▸ {label}"
            seen[key] = f"{path} ▸ {label}"
    assert len(seen) >= 12


# ---------------------------------------------------------------------- Help menu
def _help_labels(window) -> list[str]:
    menu = next(a.menu() for a in window.menuBar().actions() if a.text() == "&Help")
    return [a.text().replace("&", "") for a in menu.actions()]


def test_help_menu_is_the_last_menu(window):
    assert window.menuBar().actions()[-1].text() == "&Help"
    assert _help_labels(window) == ["Keyboard shortcuts", "Documentation", "About SpectraCAD"]


def test_shortcuts_dialog_lists_every_menu_action_with_its_shortcut(window, qtbot):
    _action(window, "show_shortcuts").trigger()
    dialog = window.shortcuts_dialog
    assert dialog.isVisible()
    table = dialog.table
    shown = {(table.item(r, 0).text(), table.item(r, 1).text()): table.item(r, 2).text()
             for r in range(table.rowCount())}
    # every action of every menu, the Window menu's dock toggles included
    for path, label, keys in qt_help.action_rows(window):
        assert shown[(path, label)] == keys
    assert shown[("View", "Fit")] == "F"
    assert shown[("File", "Open")] == QKeySequence(QKeySequence.Open).toString(QKeySequence.NativeText)
    assert ("Window", "Measurement") in shown
    qtbot.keyClicks(dialog.filter, "view")
    visible = [r for r in range(table.rowCount()) if not table.isRowHidden(r)]
    assert 7 <= len(visible) < table.rowCount()
    assert all("view" in " ".join(dialog.rows[r]).casefold() for r in visible)
    dialog.close()


def test_about_names_the_version_and_every_bundled_licence(window):
    from app.core import about

    _action(window, "show_about").trigger()
    box = window.about_box
    text = box.text()
    assert about.version() in text and "studio.exr" in text and "CC0" in text and "MIT" in text
    assert len(about.bundled_data()) >= 6
    box.close()


class _UrlCatcher(QObject):
    """Qt's own hook for QDesktopServices: receives the URLs the app asks the desktop to open."""

    def __init__(self):
        super().__init__()
        self.urls: list[QUrl] = []

    @Slot(QUrl)
    def open(self, url):
        self.urls.append(url)


def test_documentation_opens_the_readme(window, tmp_path):
    from app.core import about

    catcher = _UrlCatcher()
    QDesktopServices.setUrlHandler("file", catcher, "open")
    try:
        _action(window, "open_documentation").trigger()
        assert [u.toLocalFile() for u in catcher.urls] == [str(about.ROOT / "README.md")]
        n = len(window.notifier.messages)
        assert not qt_help.open_documentation(window.notifier, root=tmp_path)  # not installed
        assert window.notifier.messages[n][0] == "warning" and "README.md" in window.notifier.messages[n][2]
        assert len(catcher.urls) == 1
    finally:
        QDesktopServices.unsetUrlHandler("file")


# ---------------------------------------------------------------------- messages
def test_errors_reach_the_user_without_class_names(window):
    from rig.errors import RigError

    n = len(window.notifier.messages)
    window.notifier.error("Connect", RigError("the filter wheel did not answer on /dev/ttyUSB1"))
    assert window.notifier.messages[n] == ("error", "Connect", "the filter wheel did not answer on /dev/ttyUSB1")


def test_load_warnings_are_shown_in_user_words(window, qtbot, data_dir):
    path = data_dir / "cad_broken" / "dodgy_Tsh010_reversed_face_normal.stp"
    with qtbot.waitSignal(window.notifier.notified, timeout=120_000,
                          check_params_cb=lambda level, title, text: level == "warning") as blocker:
        window.open_file(path)
    _level, title, text = blocker.args
    assert path.name in title
    assert "outwards" in text and "ShapeFix" not in text and "oriented in the shell" not in text
    qtbot.waitUntil(lambda: window.session.worker.busy == 0, timeout=120_000)
    assert Qt  # noqa: B018 (keep the Qt import for later tests)
