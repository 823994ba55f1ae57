"""The Library dock in the main window: swatches, drag and drop onto parts, the CAD file's
colours as first materials, Ctrl+click picking and the wheel over an unfocused combo."""

from __future__ import annotations

from pathlib import Path

import pytest
from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtGui import QDragEnterEvent, QDropEvent, QWheelEvent
from PySide6.QtWidgets import QApplication

from app.core import cad_materials
from tests.app.conftest import FRAME_TIMEOUT_MS, GUI_SIZE, main_window, wait_full_frame

pytestmark = pytest.mark.gui

DATA = Path(__file__).resolve().parents[1] / "data"
AS1 = DATA / "cad" / "as1-oc-214-mat.stp"
#: one notch of a mouse wheel (Qt's angle delta, eighths of a degree)
NOTCH = 120


@pytest.fixture(scope="module")
def window(qapp, tmp_path_factory):
    yield from main_window(qapp, tmp_path_factory, dialogs=False, size=GUI_SIZE)


@pytest.fixture(scope="module")
def assembly(window, request):
    """The window with the AS1 assembly open and rendered."""
    from pytestqt.qtbot import QtBot

    wait_full_frame(QtBot(request), window, lambda: window.open_file(AS1))
    return window


def _cards_shown(panel) -> bool:
    return all(panel.list.item(i).data(Qt.UserRole) in panel.shown for i in range(panel.list.count()))


def _row(panel, name: str):
    item = panel.list.item_of(name)
    assert item is not None, f"{name} not listed"
    return item


def _drag_to(window, widget, local: QPoint, name: str) -> bool:
    """Drag library material ``name`` over ``widget`` at ``local`` and drop it, through the
    top-level window as the window system does; returns whether the drop was accepted."""
    mime = window.library_panel.list.mimeData([_row(window.library_panel, name)])
    pos = QPointF(widget.mapTo(window, local))
    handle = window.windowHandle()
    enter = QDragEnterEvent(pos.toPoint(), Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier)
    QApplication.sendEvent(handle, enter)
    drop = QDropEvent(pos, Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier)
    QApplication.sendEvent(handle, drop)
    return drop.isAccepted()


def _part_pixel(window, part: str | None = None) -> tuple[str, QPoint]:
    """A part and a viewport point (logical px) on it, found with the viewport's own picker."""
    vp = window.viewport
    ratio = vp.plotter.interactor.devicePixelRatioF()
    w, h = vp.width(), vp.height()
    for y in range(h // 8, h, h // 16):
        for x in range(w // 8, w, w // 16):
            found = vp.part_at(int(x * ratio), int(y * ratio))
            if found is not None and (part is None or found == part):
                return found, QPoint(x, y)
    raise AssertionError(f"no pixel of {part or 'any part'} in view")


def test_library_lists_materials_with_swatches(window, qtbot):
    panel = window.library_panel
    assert window.dock("Library").widget() is panel
    qtbot.waitUntil(lambda: _cards_shown(panel), timeout=FRAME_TIMEOUT_MS)
    names = [panel.list.item(i).data(Qt.UserRole) for i in range(panel.list.count())]
    assert {"metal", "matte-paint", "red-satin"} <= set(names)
    metal = _row(panel, "metal")
    assert not metal.icon().isNull() and metal.icon().availableSizes()
    assert metal.text().splitlines()[:2] == ["metal", "built-in · grid 5° · 16 bands"]
    assert "⚠" not in metal.text()
    satin = _row(panel, "red-satin")
    assert "⚠ grid too coarse for this lobe" in satin.text() and "θ step 20°" in satin.toolTip()
    # the swatch is our render: a lit sphere on black
    image = panel.shown["metal"][1].image
    assert image[0, 0].tolist() == [0, 0, 0] and image[image.shape[0] // 2, image.shape[1] // 2].max() > 30


def test_swatches_follow_the_illuminant(window, qtbot):
    panel = window.library_panel
    qtbot.waitUntil(lambda: _cards_shown(panel), timeout=FRAME_TIMEOUT_MS)
    d65 = panel.shown["matte-paint"][1].patch_XYZ
    with qtbot.waitSignal(panel.cards_shown, timeout=FRAME_TIMEOUT_MS):
        window.session.state.spectral.illuminant = "A"
    assert panel.spec.illuminant == "A"
    a = panel.shown["matte-paint"][1].patch_XYZ
    assert a[2] < 0.5 * d65[2]  # tungsten: far less blue
    with qtbot.waitSignal(panel.cards_shown, timeout=FRAME_TIMEOUT_MS):
        window.session.state.spectral.illuminant = "D65"


def test_an_added_file_shows_its_stem_and_its_path_in_the_tooltip(window, qtbot):
    panel = window.library_panel
    path = str(DATA / "brdf" / "carpaint_red.mbsdf")
    panel.add_file(path)
    qtbot.waitUntil(lambda: path in panel.shown, timeout=FRAME_TIMEOUT_MS)
    row = _row(panel, path)
    assert row.text().splitlines()[0] == "carpaint_red" and path not in row.text()
    assert path in row.toolTip() and "MDL file" in row.text() and "⚠ grid too coarse" in row.text()
    assert path in window.scene_tree.materials()  # the scene tree's combos offer it too


def test_an_rgl_file_shows_its_adaptive_grid(window, qtbot):
    panel = window.library_panel
    path = str(DATA / "brdf" / "satin_rosaline_rgb.bsdf")
    panel.add_file(path)
    qtbot.waitUntil(lambda: path in panel.shown, timeout=FRAME_TIMEOUT_MS)
    row = _row(panel, path)
    assert row.text().splitlines()[1] == "RGL file · adaptive grid · 16 bands"
    assert "Grid: half-vector 3D (adaptive), θh 0.48° at the peak" in row.toolTip()


def test_a_material_the_rig_measured_joins_the_library(window, qtbot, tmp_path):
    import shutil

    from spectral.brdf.library import material_path

    path = str(tmp_path / "measured_metal.h5")
    shutil.copy(material_path("metal"), path)
    panel = window.library_panel
    window.measurement_tab.material_added.emit(path)
    qtbot.waitUntil(lambda: path in panel.shown, timeout=FRAME_TIMEOUT_MS)
    row = _row(panel, path)
    assert row.text().splitlines()[:2] == ["measured_metal", "measured .h5 · grid 5° · 16 bands"]
    assert path in row.toolTip()


def test_assembly_opens_in_the_materials_its_cad_colours_match(assembly):
    scene = assembly.session.state.scene
    parts = next(iter(assembly.session._scenes.values())).parts
    expected = cad_materials.first_choices(parts, assembly.library_panel.library)  # the files added too
    assert scene.material_map == cad_materials.material_map(expected)
    assert len(set(scene.material_map.values())) >= 3  # not everything in red satin
    assert scene.material_of("l-bracket-assembly_1/nut-bolt-assembly_1/bolt_1") == "glossy-plastic"
    text = assembly.library_panel.assignment.text()
    nut = next(c for c in expected if c.part == "nut_1")
    assert f"part nut_1: CAD colour #ff0000 → '{nut.display_name}' (ΔE {nut.delta_e:.1f})" in text
    assert assembly.session.first_material_lines == [c.line() for c in expected]
    assert assembly.scene_tree._combos["nut_1"].currentText() == nut.material
    assert assembly.scene_tree.topLevelItem(list(scene.parts).index("nut_1")).toolTip(0) == nut.line()
    assert assembly.scene_tree._combos["nut_1"].toolTip() == nut.line()


def test_dropping_a_material_on_a_scene_tree_row_assigns_it(assembly, qtbot):
    tree, scene = assembly.scene_tree, assembly.session.state.scene
    assembly.dock("Scene").raise_()
    part = scene.parts[1]
    item = tree.topLevelItem(1)
    tree.scrollToItem(item)
    rect = tree.visualItemRect(item)
    assert scene.material_of(part) != "matte-paint"
    assert _drag_to(assembly, tree.viewport(), QPoint(rect.left() + 10, rect.center().y()), "matte-paint")
    assert scene.material_of(part) == "matte-paint"
    assert tree._combos[part].currentText() == "matte-paint"


def test_dropping_a_material_on_a_part_in_the_viewport_assigns_it(assembly, qtbot):
    scene = assembly.session.state.scene
    part, point = _part_pixel(assembly)
    assert scene.material_of(part) != "metal"
    with qtbot.waitSignal(assembly.session.frame_shown, timeout=FRAME_TIMEOUT_MS):
        assert _drag_to(assembly, assembly.viewport, point, "metal")
    assert scene.material_of(part) == "metal"
    # off the parts (a corner of the background): refused, nothing changes
    before = dict(scene.material_map)
    assert not _drag_to(assembly, assembly.viewport, QPoint(2, 2), "matte-paint")
    assert scene.material_map == before


def test_ctrl_click_picks_a_part_and_a_plain_click_probes(assembly, qtbot):
    tree, interactor = assembly.scene_tree, assembly.viewport.plotter.interactor
    part, point = _part_pixel(assembly, assembly.session.state.scene.parts[-1])
    probes = []
    assembly.viewport.clicked.connect(lambda x, y: probes.append((x, y)))
    with qtbot.waitSignal(assembly.viewport.part_clicked, timeout=5000):
        qtbot.mouseClick(interactor, Qt.LeftButton, Qt.ControlModifier, point)
    assert tree.currentItem() is not None and tree.currentItem().text(0) == part
    assert probes == []  # Ctrl+click does not probe
    with qtbot.waitSignal(assembly.session.state.probe.events.result, timeout=FRAME_TIMEOUT_MS):
        qtbot.mouseClick(interactor, Qt.LeftButton, Qt.NoModifier, point)
    assert len(probes) == 1 and assembly.session.state.probe.result["part"] == part


def _wheel(widget, notches: int) -> QWheelEvent:
    pos = QPointF(widget.rect().center())
    event = QWheelEvent(pos, QPointF(widget.mapToGlobal(pos.toPoint())), QPoint(0, 0),
                        QPoint(0, -NOTCH * notches), Qt.NoButton, Qt.NoModifier, Qt.NoScrollPhase, False)
    QApplication.sendEvent(widget, event)
    return event


def test_wheel_over_an_unfocused_combo_scrolls_the_tree_not_the_material(assembly, qtbot):
    tree, scene = assembly.scene_tree, assembly.session.state.scene
    assembly.dock("Scene").raise_()
    tree.scrollToTop()
    bar = tree.verticalScrollBar()
    assert bar.maximum() > 0, "the assembly's parts overflow the Scene dock"
    part = scene.parts[0]
    combo = tree._combos[part]
    assert combo.focusPolicy() == Qt.StrongFocus and not combo.hasFocus()
    before, top = scene.material_of(part), bar.value()
    _wheel(combo, 2)
    assert combo.currentText() == before and scene.material_of(part) == before
    assert bar.value() > top  # the tree scrolled instead
    # once the user has clicked it (focus), the wheel steps through its materials
    assembly.activateWindow()
    combo.setFocus(Qt.MouseFocusReason)
    qtbot.waitUntil(combo.hasFocus, timeout=5000)
    _wheel(combo, 1)
    assert scene.material_of(part) != before and combo.currentText() == scene.material_of(part)


def test_a_cad_file_dragged_over_the_scene_tree_is_still_the_window_s_to_open(assembly):
    from PySide6.QtCore import QMimeData, QUrl

    tree = assembly.scene_tree
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(AS1))])
    pos = QPointF(tree.viewport().mapTo(assembly, tree.viewport().rect().center()))
    enter = QDragEnterEvent(pos.toPoint(), Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier)
    QApplication.sendEvent(assembly.windowHandle(), enter)
    assert enter.isAccepted()  # the tree takes only library materials; files reach the window
