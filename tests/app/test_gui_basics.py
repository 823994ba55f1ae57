"""Basics of the main window at its default size (1280×800): Fit, standard-view shortcuts,
the Help menu, and messages in the user's words."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QObject, Qt, QUrl, Slot
from PySide6.QtGui import QDesktopServices, QKeySequence

import cad
from app.qt import qt_help
from tests.app.conftest import main_window, wait_full_frame, worker_counters
from tests.app.tooltips import actions_without_tips, controls_without_tips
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
def gui_window(window):
    """This module's window is the one conftest's ``opened`` opens the demo part in."""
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
    off = not np.all((row >= 0) & (row <= vh))
    assert off or max(np.ptp(col) / vw, np.ptp(row) / vh) < FRAMED_SPAN / 2, "panned away and small"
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
    said = "the filter wheel did not answer on /dev/ttyUSB1"
    window.notifier.error("Connect", RigError(said))
    assert window.notifier.messages[n] == ("error", "Connect", said)


# ---------------------------------------------------------------------- tooltips
def test_every_control_and_menu_action_says_what_it_does(opened):
    """Every button, combo, slider, spin box and line edit of the window and its docks (the
    hidden Measurement dock too, and the scene tree's per-part combos) has a tooltip; every
    menu action a status tip."""
    assert opened.scene_tree.topLevelItemCount() >= 2
    assert controls_without_tips(opened) == []
    assert actions_without_tips(opened) == []


# ---------------------------------------------------------------------- illuminant chooser
def test_illuminant_popup_is_grouped_by_family(window):
    from app.core.illuminant_families import FAMILIES

    chooser = window.spectral_panel.illuminant
    model = chooser.model()
    headers = [model.item(r).text() for r in range(model.rowCount()) if not model.item(r).isSelectable()]
    assert headers == [f for f, _ in FAMILIES]
    rows = [model.item(r).text() for r in range(model.rowCount())]
    daylight, led = rows.index(headers[0]), rows.index("LED")
    assert rows.index("D65") > daylight and rows.index("LED-B3") > led > rows.index("FL11")
    assert chooser.count() == len(chooser.names) + len(headers)


def _search(qtbot, chooser, text: str) -> list[str]:
    chooser.lineEdit().clear()
    qtbot.keyClicks(chooser.lineEdit(), text)
    popup = chooser.search.popup()
    qtbot.waitUntil(popup.isVisible, timeout=5000)
    found = chooser.search.completionModel()
    return [found.index(r, 0).data() for r in range(found.rowCount())]


def test_typing_searches_names_and_families_and_picks_one(opened, qtbot):
    w = opened
    chooser = w.spectral_panel.illuminant
    led = _search(qtbot, chooser, "led")
    assert "LED-B3" in led and "4-LED Yellow" in led and "Luxeon WW 2880" in led  # by family, too
    assert all(chooser.families()["LED"].count(n) for n in led)
    fluorescent = _search(qtbot, chooser, "fluor")
    assert "FL11" in fluorescent and "Philips TL-84" in fluorescent and "D65" not in fluorescent
    picked = _search(qtbot, chooser, "tl-84")
    assert picked == ["Philips TL-84"]
    popup = chooser.search.popup()
    popup.setCurrentIndex(chooser.search.completionModel().index(0, 0))
    wait_full_frame(qtbot, w, lambda: qtbot.keyClick(popup, Qt.Key_Return))
    assert w.session.state.spectral.illuminant == "Philips TL-84"
    assert w.session.request.settings.illuminant == "Philips TL-84"
    assert chooser.currentText() == "Philips TL-84"


# ---------------------------------------------------------------------- CCT slider
def test_cct_slider_works_from_any_illuminant_and_relights_while_dragged(opened, qtbot):
    w = opened
    panel, model = w.spectral_panel, w.session.state.spectral
    wait_full_frame(qtbot, w, lambda: setattr(model, "illuminant", "FL2"))  # not a formula
    assert panel.cct.isEnabled()
    relit = worker_counters(w)["relight"]
    panel.cct.setSliderDown(True)  # the user holds the handle
    try:
        for kelvin in (2800, 3100, 3400):
            request, _frame = wait_full_frame(qtbot, w, lambda k=kelvin: panel.cct.setValue(k))
            assert request.settings.illuminant == f"blackbody:{kelvin}"  # a frame while still held
            assert panel.cct_label.text() == f"{kelvin} K"
    finally:
        panel.cct.setSliderDown(False)
    assert worker_counters(w)["relight"] >= relit + 3
    # a daylight illuminant stays daylight: D65's slider starts at its CCT, moves along CIE daylight
    wait_full_frame(qtbot, w, lambda: setattr(model, "illuminant", "D65"))
    assert panel.cct.value() == 6504
    wait_full_frame(qtbot, w, lambda: panel.cct.setValue(7500))
    assert model.illuminant == "D:7500"


def test_cct_label_shows_the_widest_temperature_whole(window):
    panel = window.spectral_panel
    label = panel.cct_label
    width = label.fontMetrics().horizontalAdvance(f"{panel.cct.maximum()} K")
    assert label.width() >= width
    window.dock("Spectral").raise_()
    scroll = window.dock("Spectral").widget()
    right = label.mapTo(scroll.viewport(), label.rect().topRight()).x()
    assert right <= scroll.viewport().width()


# ---------------------------------------------------------------------- layout at 1280×800
def test_a_narrow_combo_opens_a_popup_with_every_name_whole_on_screen(window, qtbot):
    chooser = window.spectral_panel.illuminant
    window.dock("Spectral").raise_()
    chooser.showPopup()
    view = chooser.view()
    try:
        qtbot.waitUntil(view.isVisible, timeout=5000)
        popup = view.window().geometry()
        assert view.width() >= view.sizeHintForColumn(0) > chooser.width()  # wider than the box
        assert popup.right() <= chooser.screen().availableGeometry().right()
    finally:
        chooser.hidePopup()


def test_docks_fit_1280x800_without_sideways_scrolling(opened, qtbot):
    from PySide6.QtWidgets import QScrollArea

    w = opened
    assert (w.width(), w.height()) == DEFAULT_SIZE
    for title in ("Scene", "Lights", "Quality", "Spectral", "Probe", "Display"):
        dock = w.dock(title)
        dock.raise_()
        qtbot.waitUntil(dock.isVisible, timeout=5000)
        scroll = dock.findChild(QScrollArea)
        qtbot.wait(50)
        assert not scroll.horizontalScrollBar().isVisible(), f"{title} scrolls sideways"
    tree = w.scene_tree
    assert not tree.horizontalScrollBar().isVisible()
    for i in range(tree.topLevelItemCount()):
        item = tree.topLevelItem(i)
        fits = tree.fontMetrics().horizontalAdvance(item.text(0)) <= tree.columnWidth(0)
        assert fits or item.text(0) in item.toolTip(0)
        assert item.text(0) in item.toolTip(0)


# ---------------------------------------------------------------------- last: opens another file
def test_load_warnings_are_shown_in_user_words(window, qtbot, data_dir):
    path = data_dir / "cad_broken" / "dodgy_Tsh010_reversed_face_normal.stp"
    with qtbot.waitSignal(window.notifier.notified, timeout=120_000,
                          check_params_cb=lambda level, title, text: level == "warning") as blocker:
        window.open_file(path)
    _level, title, text = blocker.args
    assert path.name in title
    assert "outwards" in text and "ShapeFix" not in text and "oriented in the shell" not in text
    qtbot.waitUntil(lambda: window.session.worker.busy == 0, timeout=120_000)
