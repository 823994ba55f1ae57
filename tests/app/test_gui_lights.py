"""The Lights dock edits emitters: add, remove, group, position, rect size; each action sets
the model once and one render follows; the boxes follow the model without committing back."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from PySide6.QtCore import Qt

from app.core.light_edits import ADDABLE_KINDS, rect_edges
from app.qt.qt_lights import ADD_ACTIONS
from tests.app.conftest import GUI_SIZE, main_window, wait_full_frame

pytestmark = pytest.mark.gui

#: mm, through spin boxes of 1 decimal (values set here are whole numbers)
MM_TOL = 1e-9


@pytest.fixture(scope="module")
def gui_window(qapp, tmp_path_factory):
    """The thread worker: these tests read frames' band images (a render process keeps them)."""
    yield from main_window(qapp, tmp_path_factory, thread_worker=True, dialogs=False, size=GUI_SIZE,
                           confirm_script=lambda path: False)


class Changes:
    """The model's ``sources`` events while in the ``with`` block."""

    def __init__(self, model):
        self.model, self.seen = model, []

    def __enter__(self):
        self.model.events.sources.connect(self.seen.append)
        return self.seen

    def __exit__(self, *exc):
        self.model.events.sources.disconnect(self.seen.append)


def _menu_action(w, kind: str):
    labels = dict(ADD_ACTIONS)
    return next(a for a in w.lights_panel.add_button.menu().actions() if a.text() == labels[kind])


def _add(qtbot, w, kind: str):
    """Add a light of ``kind`` through the "Add light" menu; (its index, request, frame)."""
    with Changes(w.session.state.lights) as seen:
        request, frame = wait_full_frame(qtbot, w, _menu_action(w, kind).trigger)
    assert len(seen) == 1
    return len(request.settings.lights) - 1, request, frame


def _type(qtbot, box, text: str) -> None:
    """Type ``text`` into a spin box or editable combo as a user does, then Enter."""
    edit = box.lineEdit()
    edit.selectAll()
    qtbot.keyClicks(edit, text)
    qtbot.keyClick(edit, Qt.Key_Return)


def test_a_rect_outline_is_its_rectangle_and_a_tick_on_its_lit_side():
    from app.viewport.emitter_outlines import rect_outline

    outline = rect_outline((0.0, 0.0, 100.0), (0.0, 40.0, 0.0), (20.0, 0.0, 0.0), tick=5.0)
    corners, centre, tip = outline.points[:4], outline.points[4], outline.points[5]
    np.testing.assert_allclose(np.abs(corners - centre), [(10.0, 20.0, 0.0)] * 4, atol=MM_TOL)
    np.testing.assert_allclose(tip - centre, (0.0, 0.0, -5.0), atol=MM_TOL)  # u × v: down


@pytest.mark.parametrize("kind", ADDABLE_KINDS)
def test_adding_a_light_renders_it_and_removing_it_takes_it_away(opened, qtbot, kind):
    w = opened
    model, panel = w.session.state.lights, w.lights_panel
    before = model.sources
    lit = w.session.frame.XYZ[..., 1].sum()
    i, request, frame = _add(qtbot, w, kind)
    light = request.settings.lights[i]
    assert light.kind == kind and model.sources[:i] == before
    assert light.group in frame.bands and panel.light_count() == len(before) + 1
    assert frame.XYZ[..., 1].sum() > lit, "the new light adds light to the part"
    assert w.viewport.emitters.count == sum(s.kind in ("point", "rect", "sphere") for s in model.sources)
    with Changes(model) as seen:
        request, _ = wait_full_frame(qtbot, w, panel.editor(i).remove_button.click)
    assert len(seen) == 1 and model.sources == before == request.settings.lights.sources
    assert panel.light_count() == len(before)


def test_the_only_light_cannot_be_removed(opened):
    w = opened
    model, panel = w.session.state.lights, w.lights_panel
    assert len(model.sources) == 1
    assert not panel.editor(0).remove_button.isEnabled()
    with Changes(model) as seen:
        panel.remove_light(0)
    assert not seen and len(model.sources) == 1
    assert "last light" in panel.message.text()


def test_typing_a_rect_width_sets_u_once_on_enter(opened, qtbot):
    w = opened
    i, request, _ = _add(qtbot, w, "rect")
    model, editor = w.session.state.lights, w.lights_panel.editor(i)
    old = request.settings.lights[i]
    with Changes(model) as seen:
        edit = editor.width.lineEdit()
        edit.selectAll()
        qtbot.keyClicks(edit, "150")
        assert not seen, "no commit per keystroke"
        request, _ = wait_full_frame(qtbot, w, lambda: qtbot.keyClick(edit, Qt.Key_Return))
    assert len(seen) == 1
    new = request.settings.lights[i]
    assert np.linalg.norm(new.u) == pytest.approx(150.0, abs=MM_TOL)
    np.testing.assert_allclose(np.cross(new.u, old.u), 0.0, atol=MM_TOL)  # same direction
    assert new.v == old.v and new.vector == old.vector


def test_editing_the_position_moves_the_light(opened, qtbot):
    w = opened
    model = w.session.state.lights
    i = next(k for k, s in enumerate(model.sources) if s.kind == "rect")
    old = model.sources[i]
    z = round(old.vector[2]) + 20.0  # a value the box (0.1 mm) holds exactly
    request, _ = wait_full_frame(qtbot, w, lambda: w.lights_panel.editor(i).position[2].setValue(z))
    assert request.settings.lights[i].vector == (*old.vector[:2], z)


def test_the_group_combo_assigns_a_new_group_that_the_render_keeps_apart(opened, qtbot):
    w = opened
    model = w.session.state.lights
    i = next(k for k, s in enumerate(model.sources) if s.kind == "rect")
    group = w.lights_panel.editor(i).group
    assert group.currentText() == "key" and [group.itemText(k) for k in range(group.count())] == ["key"]
    with Changes(model) as seen:
        request, frame = wait_full_frame(qtbot, w, lambda: _type(qtbot, group, "fill"))
    assert len(seen) == 1 and request.settings.lights[i].group == "fill"
    assert set(frame.bands) == {"key", "fill"}
    other = w.lights_panel.editor(0).group  # the new group is offered to every light
    assert [other.itemText(k) for k in range(other.count())] == ["key", "fill"]


def test_the_boxes_follow_the_model_without_committing_back(opened, qtbot):
    w = opened
    model, panel = w.session.state.lights, w.lights_panel
    i = next(k for k, s in enumerate(model.sources) if s.kind == "rect")
    u, v = rect_edges(80.0, 40.0, 30.0, 60.0)
    moved = replace(model.sources[i], vector=(10.0, -20.0, 150.0), u=u, v=v, intensity=2.5, group="key")
    sources = tuple(moved if k == i else s for k, s in enumerate(model.sources))
    with Changes(model) as seen:
        wait_full_frame(qtbot, w, lambda: setattr(model, "sources", sources))
    assert len(seen) == 1, "the boxes' update set nothing back"
    e = panel.editor(i)
    assert [b.value() for b in e.position] == [10.0, -20.0, 150.0]
    assert (e.width.value(), e.height.value()) == (80.0, 40.0)
    assert [b.value() for b in e.facing] == [30.0, 60.0]
    assert e.intensity.value() == 2.5 and e.group.currentText() == "key"
    assert model.sources == sources
