"""The Lights dock's booth controls: a preset lights the part, a tube switch is a relight."""

from __future__ import annotations

import pytest

from app.core.booths import BOOTHS
from tests.app.conftest import wait_full_frame, worker_counters

pytestmark = pytest.mark.gui


def _choose_booth(w, name: str) -> None:
    combo = w.booth_panel.booth  # as a user's pick: the combo's own signal
    combo.setCurrentText(name)
    combo.activated.emit(combo.currentIndex())
    assert w.booth_panel.booth.currentText() == name


def test_choosing_the_textile_booth_lights_the_part_with_its_tubes(opened, qtbot):
    w = opened
    request, frame = wait_full_frame(qtbot, w, lambda: _choose_booth(w, "textile"))
    s = request.settings
    assert {spec.kind for spec in s.lights} == {"rect"} and s.scene.floor
    assert set(w.booth_panel.checks) == set(BOOTHS["textile"].groups)
    assert w.booth_panel.checks["D65"].isChecked() and not w.booth_panel.checks["TL84"].isChecked()
    assert frame.XYZ.max() > 0
    assert w.lights_panel.light_count() == len(BOOTHS["textile"].groups)  # one box per tube


def test_switching_a_tube_is_a_relight(opened, qtbot):
    w = opened
    if w.session.request.settings.lights.sources[0].kind != "rect":
        wait_full_frame(qtbot, w, lambda: _choose_booth(w, "textile"))
    before = worker_counters(w)

    def switch():
        w.booth_panel.checks["TL84"].setChecked(True)

    request, frame = wait_full_frame(qtbot, w, switch)
    assert request.settings.lights.scale_of("TL84") == 1.0
    assert worker_counters(w)["raycast"] == before["raycast"]
    assert worker_counters(w)["shade"] == before["shade"]
    assert worker_counters(w)["relight"] > before["relight"]


def test_no_booth_returns_to_one_directional_light(opened, qtbot):
    w = opened
    request, _ = wait_full_frame(qtbot, w, lambda: _choose_booth(w, "(none)"))
    assert [spec.kind for spec in request.settings.lights] == ["directional"]
    assert not request.settings.scene.floor and not w.booth_panel.checks


def test_the_spectral_panel_sets_one_tubes_illuminant_as_a_relight(opened, qtbot):
    """"Applies to" a booth group: the illuminant goes to that group only, with no ray cast."""
    w = opened
    wait_full_frame(qtbot, w, lambda: _choose_booth(w, "textile"))
    panel = w.spectral_panel
    assert panel.group_names() == list(BOOTHS["textile"].groups)
    panel.select_group("TL84")
    assert panel.illuminant.currentText() == "FL11"  # the tube's own spectrum is shown
    before = worker_counters(w)

    def choose():
        panel.illuminant.setCurrentText("FL2")
        panel.illuminant.activated.emit(panel.illuminant.currentIndex())

    request, _ = wait_full_frame(qtbot, w, choose)
    s = request.settings
    assert s.group_illuminants["TL84"] == "FL2" and s.group_illuminants["D65"] == "D65"
    assert worker_counters(w)["raycast"] == before["raycast"]
    panel.select_group(None)
    assert panel.illuminant.currentText() == s.illuminant


def test_the_terminator_box_sets_the_knob_and_casts_again(opened, qtbot):
    """Unticked: the next frame is ray cast with the flat-triangle shadows; ticked again: back."""
    w = opened
    box = w.booth_panel.terminator
    assert box.isChecked() and w.session.state.render_quality.terminator
    before = worker_counters(w)
    request, _ = wait_full_frame(qtbot, w, lambda: box.setChecked(False))
    assert request.settings.terminator is False and not w.session.state.render_quality.terminator
    assert worker_counters(w)["raycast"] > before["raycast"]
    request, _ = wait_full_frame(qtbot, w, lambda: box.setChecked(True))
    assert request.settings.terminator is True
    w.session.state.render_quality.terminator = False  # the model drives the box too
    assert not box.isChecked()
    wait_full_frame(qtbot, w, lambda: setattr(w.session.state.render_quality, "terminator", True))
