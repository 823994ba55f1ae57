"""Quality dock: Auto runs the chooser off the GUI thread and the next render uses its choice."""

from __future__ import annotations

import time

import numpy as np
import pytest
from PySide6.QtCore import QTimer

from app.core import render_jobs
from app.core.settings import FLAT, RenderSettings
from app.core.state import AppState
from tests.app.conftest import FRAME_TIMEOUT_MS, assert_loop_turned, wait_full_frame

#: the chooser runs in the worker: the GUI's event loop keeps running (its longest gap was
#: 26-37 ms during a ~0.7 s choice on a quiet machine; a benchmark figure, not a test bound)
#: typical event-loop gaps while the worker chooses (10 ms timer; a loaded 2-core box)
#: a choice renders ~10 probes of the view and up to 256 passes of one: generous on a
#: loaded 2-core box
CHOICE_TIMEOUT_MS = 240_000
#: the booth test's target: the booth takes 2 passes, a directional light 1 (the full-size
#: renders stay short)
LOOSE_TARGET = 10.0


# ---------------------------------------------------------------- Qt-free state
def test_quality_changes_apply_generically_over_the_models():
    state = AppState()
    state.spectral.illuminant = "A"
    # any settings field, including knobs the chooser may add later, goes through as is
    changes = {"pixel_fraction": 4.0, "interpolation": "nearest", "group_illuminants": {"key": "FL2"}}
    state.quality.changes = changes
    s = state.to_settings()
    assert {k: getattr(s, k) for k in changes} == changes
    assert s.illuminant == "A"
    assert state.base_settings() == s.with_(**{k: getattr(RenderSettings(), k) for k in changes})


def test_every_section_is_mirrored_so_applied_settings_need_no_quality_changes():
    s = RenderSettings(part="x.step", illuminant="FL11", pixel_fraction=2.0, interpolation="nearest",
                       wavelength_step=10)
    state = AppState()
    state.apply_settings(s)
    assert state.quality.changes == {}
    assert state.render_quality.pixel_fraction == 2.0 and state.spectral.wavelength_step == 10
    assert state.to_settings() == s
    state.apply_settings(RenderSettings(part="x.step"))
    assert state.quality.changes == {}


def test_the_chooser_refuses_a_view_with_nothing_rendered():
    from app.qt.qt_quality import choose_job

    with pytest.raises(RuntimeError, match="open a part first"):
        choose_job(None, RenderSettings(part="x.step"), 1.0)


def test_settings_text_lists_each_change():
    from app.qt.qt_quality import settings_text

    assert settings_text({}) == "default settings"
    assert settings_text({"pixel_fraction": 8.0, "interpolation": "nearest"}) == \
        "interpolation = nearest\npixel_fraction = 8"


# ---------------------------------------------------------------- GUI
@pytest.fixture(scope="module")
def opened(gui_window, demo_path, request):
    from pytestqt.qtbot import QtBot

    qtbot = QtBot(request)
    wait_full_frame(qtbot, gui_window, lambda: gui_window.open_file(demo_path))
    return gui_window


def _idle(qtbot, w):
    qtbot.waitUntil(lambda: w.session.worker.busy == 0 and not w.session.state.quality.busy,
                    timeout=CHOICE_TIMEOUT_MS)


def _in_auto(qtbot, w):
    """The window in Auto mode with its choice made; (model, panel)."""
    q, panel = w.session.state.quality, w.quality_panel
    _idle(qtbot, w)
    if q.mode != "auto":
        panel.set_mode("auto")
        _idle(qtbot, w)
    return q, panel


def _ticker():
    ticks: list[float] = []
    timer = QTimer(interval=10)
    timer.timeout.connect(lambda: ticks.append(time.perf_counter()))
    return timer, ticks


def _uses(settings, changes: dict) -> bool:
    return bool(changes) and all(getattr(settings, k) == v for k, v in changes.items())


@pytest.mark.gui
def test_auto_chooses_shows_the_report_and_the_next_render_uses_it(opened, qtbot):
    w = opened
    q, panel = w.session.state.quality, w.quality_panel
    _idle(qtbot, w)
    assert q.mode == "manual" and q.changes == {} and not panel.target.isEnabled()
    timer, ticks = _ticker()
    chosen_at: list[float] = []
    on_busy = lambda busy: None if busy else chosen_at.append(time.perf_counter())  # noqa: E731
    q.events.busy.connect(on_busy)
    timer.start()
    qtbot.waitUntil(lambda: len(ticks) > 2, timeout=FRAME_TIMEOUT_MS)
    n = len(ticks)
    panel.set_mode("auto")
    assert q.busy and not panel.busy.isHidden()  # the choice runs in the worker
    qtbot.waitUntil(lambda: bool(chosen_at), timeout=CHOICE_TIMEOUT_MS)
    q.events.busy.disconnect(on_busy)
    # the event loop kept ticking while the worker chose (from the action to the hand-over)
    inside = [t for t in ticks[n:] if t < chosen_at[0]] + chosen_at[:1]
    gaps_ms, choice_ms = np.diff(inside) * 1e3, (chosen_at[0] - ticks[n]) * 1e3
    print(f"choice {choice_ms:.0f} ms, event-loop gaps: max {gaps_ms.max():.0f} ms, "
          f"median {np.median(gaps_ms):.0f} ms")
    # no wall-clock bound: the loop turned more than a few times (gap figures are bench.gui_latency's)
    assert len(gaps_ms) > 5
    assert_loop_turned(ticks, ticks[n], chosen_at[0])
    # the next full frame shown is rendered with the chosen settings
    qtbot.waitUntil(lambda: _uses(w.session.request.settings, q.changes), timeout=FRAME_TIMEOUT_MS)
    timer.stop()
    assert _uses(w.session.worker.service.call(render_jobs.settings), q.changes)
    assert panel.busy.isHidden() and panel.target.isEnabled()
    assert set(q.changes) <= set(FLAT)
    assert "wavelength step" in q.report and "combined" in q.report
    assert panel.report.toPlainText() == q.report
    for key in q.changes:
        assert f"{key} = " in panel.settings_label.text()
    # the passes are a knob like the others: chosen, shown, rendered
    assert "spp" in q.changes and "spp = " in q.report
    assert w.session.request.settings.spp == q.changes["spp"]
    box = w.booth_panel.spp
    assert box.value() == q.changes["spp"] and not box.isEnabled()  # auto's count, not the manual one


@pytest.mark.gui
def test_a_stricter_target_chooses_finer_settings(opened, qtbot):
    w = opened
    q, panel = _in_auto(qtbot, w)
    loose = dict(q.changes)
    panel.target.setValue(0.1)
    assert q.target_de == pytest.approx(0.1)
    qtbot.waitUntil(lambda: q.busy, timeout=CHOICE_TIMEOUT_MS)
    _idle(qtbot, w)
    # pixel_fraction is the chord error in pixels: never coarser under a stricter target
    assert q.changes["pixel_fraction"] <= loose["pixel_fraction"]
    assert "target 0.1" in panel.report.toPlainText()


@pytest.mark.gui
def test_another_illuminant_chooses_again_and_manual_restores_defaults(opened, qtbot):
    w = opened
    q, panel = _in_auto(qtbot, w)
    assert "for D65" in q.report or "D65 needs" in q.report
    w.session.state.spectral.illuminant = "A"
    qtbot.waitUntil(lambda: q.busy, timeout=CHOICE_TIMEOUT_MS)
    _idle(qtbot, w)
    assert "for A" in q.report or "A needs" in q.report
    request, _frame = wait_full_frame(qtbot, w, lambda: panel.set_mode("manual"))
    assert q.changes == {} and panel.report.toPlainText() == ""
    assert panel.settings_label.text() == "default settings"
    default = RenderSettings()
    assert request.settings.pixel_fraction == default.pixel_fraction
    assert request.settings.interpolation == default.interpolation
    assert request.settings.spp == default.spp and w.booth_panel.spp.isEnabled()
    wait_full_frame(qtbot, w, lambda: setattr(w.session.state.spectral, "illuminant", "D65"))


def _choose_booth(w, name: str) -> None:
    combo = w.booth_panel.booth  # as a user's pick: the combo's own signal
    combo.setCurrentText(name)
    combo.activated.emit(combo.currentIndex())


@pytest.mark.gui
def test_a_booth_chooses_again_with_more_passes(opened, qtbot):
    w = opened
    q, panel = _in_auto(qtbot, w)
    if q.target_de != LOOSE_TARGET:  # loose: few passes in the full-size renders
        panel.target.setValue(LOOSE_TARGET)
        qtbot.waitUntil(lambda: q.busy, timeout=CHOICE_TIMEOUT_MS)
        _idle(qtbot, w)
    directional = q.changes["spp"]
    _choose_booth(w, "iso3664-p1")  # the lights changed: Auto chooses again
    qtbot.waitUntil(lambda: q.busy, timeout=CHOICE_TIMEOUT_MS)
    _idle(qtbot, w)
    assert q.changes["spp"] > directional  # the area light's samples need passes
    assert "against 256 passes" in q.report
    assert w.booth_panel.spp.value() == q.changes["spp"] and not w.booth_panel.spp.isEnabled()
    assert w.session.state.render_quality.spp == RenderSettings().spp  # not copied into the models
    qtbot.waitUntil(lambda: _uses(w.session.request.settings, q.changes), timeout=FRAME_TIMEOUT_MS)
    assert w.session.request.settings.lights.sources[0].kind == "rect"
    _choose_booth(w, "(none)")
    _idle(qtbot, w)
    wait_full_frame(qtbot, w, lambda: panel.set_mode("manual"))
    assert w.booth_panel.spp.isEnabled() and w.booth_panel.spp.value() == RenderSettings().spp
