"""The main window on the demo scene: render, materials, relight, probe, display, export."""

from __future__ import annotations

import time

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt, QTimer

from app.core import render_jobs
from app.viewport.viewport import PREVIEW_GREY
from tests.app.conftest import FRAME_TIMEOUT_MS, assert_loop_turned, wait_full_frame, worker_counters

pytestmark = pytest.mark.gui

#: a pixel's colour counts as changed above this (8-bit levels, any channel)
CHANGE_LEVELS = 2
#: the event loop's gaps during a render are a benchmark figure (54-108 ms on a quiet machine,
#: 187-268 ms beside a CPU-heavy process); the test checks only that the loop kept turning
IDLE_GAP_MS = 200
#: consecutive on-time timer ticks that count as an idle event loop
IDLE_TICKS = 5
#: PNG export is lossless; 16-bit signals quantise to 1/65535
SIGNAL_TOL = 1.0 / 65535


def _select(combo, text: str) -> None:
    """What a user choosing ``text`` in a combo box does."""
    i = combo.findText(text)
    assert i >= 0, f"{text!r} not offered"
    combo.setCurrentIndex(i)
    combo.activated.emit(i)


def _part_ids(window) -> tuple[np.ndarray, tuple]:
    gb = window.session.worker.service.call(render_jobs.gbuffer)
    return gb.part_id.copy() * gb.hit + (~gb.hit) * -1, gb.part_names


def test_open_part_shows_spectral_render(opened):
    w = opened
    frame = w.session.frame
    shot = w.viewport.screenshot()
    assert w.viewport.image_shown
    assert shot.shape[:2] == frame.srgb.shape[:2]
    hit = frame.hit
    assert 0.05 < hit.mean() < 0.95, "the part fills part of the view"
    # the viewport shows the spectral frame pixel for pixel, and the part is not background
    assert np.abs(shot.astype(int) - frame.srgb).max() <= CHANGE_LEVELS
    assert np.abs(shot[hit].mean(axis=0) - shot[~hit].mean(axis=0)).max() > 20
    assert w.scene_tree.topLevelItemCount() == len(w.session.state.scene.parts) == 5
    assert w.recent_files()[0] == w.session.state.scene.part  # persisted in the injected QSettings


def test_material_of_one_part_changes_only_its_pixels(opened, qtbot):
    w = opened
    before = w.session.frame.srgb.astype(int)
    ids, names = _part_ids(w)
    wait_full_frame(qtbot, w, lambda: w.scene_tree.set_material("body", "matte-paint"))
    after = w.session.frame.srgb.astype(int)
    changed = np.abs(after - before).max(axis=2) > CHANGE_LEVELS
    body = ids == names.index("body")
    assert changed[body].mean() > 0.5
    assert not changed[~body].any()
    assert w.session.state.scene.material_of("body") == "matte-paint"


def _preview_rgb(w, part: str) -> np.ndarray:
    """The preview's cell colours (8-bit) of ``part``."""
    poly = w.viewport.plotter.actors["preview"].mapper.dataset
    mine = poly.cell_data["part"] == w.viewport.part_names.index(part)
    return np.unique(poly.cell_data["rgb"][mine], axis=0)


def test_the_preview_takes_each_parts_rendered_colour(opened, qtbot):
    w = opened
    wait_full_frame(qtbot, w, lambda: w.scene_tree.set_material("body", "metal"))
    metal = _preview_rgb(w, "body")
    expected = np.round(np.array(w.session.frame.stats["part_colors"]["body"]) * 255)
    assert metal.shape == (1, 3) and np.array_equal(metal[0], expected)  # one colour: the render's
    grey = np.round(np.array(PREVIEW_GREY) * 255)
    assert np.abs(metal[0] - grey).max() > 10  # not the grey preview of an unrendered part
    wait_full_frame(qtbot, w, lambda: w.scene_tree.set_material("body", "matte-paint"))
    assert not np.array_equal(_preview_rgb(w, "body"), metal)  # it follows the material


def test_hiding_a_part_removes_it_from_render_and_preview(opened, qtbot):
    w = opened
    ids, names = _part_ids(w)
    item = w.scene_tree.topLevelItem(names.index("body"))
    assert item.text(0) == "body"
    wait_full_frame(qtbot, w, lambda: item.setCheckState(0, Qt.Unchecked))
    assert w.session.request.settings.hidden_parts == ("body",)
    new_ids, new_names = _part_ids(w)
    body = new_names.index("body") if "body" in new_names else -2
    assert not (new_ids == body).any() and (new_ids >= 0).sum() < (ids >= 0).sum()
    preview = w.viewport.plotter.actors["preview"].mapper.dataset
    assert 0 < preview.n_cells < w.viewport.mesh.n_cells
    wait_full_frame(qtbot, w, lambda: item.setCheckState(0, Qt.Checked))
    assert w.session.request.settings.hidden_parts == ()
    assert w.viewport.plotter.actors["preview"].mapper.dataset.n_cells == \
        w.viewport.mesh.n_cells


def test_illuminant_change_relights_without_ray_casting(opened, qtbot):
    w = opened
    before = w.session.frame.srgb.astype(int)
    counters = worker_counters(w)
    wait_full_frame(qtbot, w, lambda: _select(w.spectral_panel.illuminant, "A"))
    after = w.session.frame.srgb.astype(int)
    hit = w.session.frame.hit
    assert np.abs(after - before).max(axis=2)[hit].mean() > CHANGE_LEVELS
    # warmer light: red rises relative to blue on the lit part
    def ratio(img):
        return img[hit][:, 0].mean() / max(img[hit][:, 2].mean(), 1)
    assert ratio(after) > ratio(before)
    now = worker_counters(w)
    assert now["raycast"] == counters["raycast"] and now["tessellate"] == counters["tessellate"]
    assert now["relight"] == counters["relight"] + 1
    assert w.session.request.settings.illuminant == "A"


def test_probe_gives_the_pipeline_spectrum(opened, qtbot):
    from app.core.pipeline import Pipeline
    from app.core.settings import RenderSettings

    w = opened
    frame, request = w.session.frame, w.session.request
    ys, xs = np.nonzero(frame.hit)
    x, y = int(xs[len(xs) // 2]), int(ys[len(ys) // 2])
    with qtbot.waitSignal(w.session.state.probe.events.result, timeout=FRAME_TIMEOUT_MS):
        qtbot.mouseClick(w.viewport.plotter.interactor, Qt.LeftButton, pos=QPoint(x, y))
    got = w.session.state.probe.result
    assert (got["x"], got["y"]) == (x, y) and got["hit"]
    # the view as File ▸ Export ▸ settings writes it: the CLI's pipeline renders the same image
    reference = Pipeline.from_settings(RenderSettings.from_json(request.settings.to_json()))
    assert np.array_equal(reference.render().srgb, frame.srgb)
    expected = reference.probe(x, y)
    assert got["part"] == expected["part"]
    np.testing.assert_allclose(got["spectrum"], expected["spectrum"], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(w.probe_panel.spectrum(), expected["spectrum"], rtol=1e-6)
    np.testing.assert_allclose(got["XYZ"], expected["XYZ"], rtol=1e-6)


def test_switch_display_profile(opened, qtbot):
    w = opened
    before = w.session.frame
    wait_full_frame(qtbot, w, lambda: _select(w.display_panel.profile, "six-primary"))
    after = w.session.frame
    assert w.session.request.settings.display.profile == "six-primary"
    assert after.signals.shape == before.srgb.shape[:2] + (6,)
    assert before.signals is None or before.signals.shape[-1] == 3  # a monitor: RGB at most
    w.dock("Display").raise_()  # the display dock draws its diagram when shown
    qtbot.waitUntil(lambda: len(w.display_panel.overlays) > 3)  # gamuts, pixels, legend


def test_export_each_format_and_read_back(opened, qtbot, tmp_path):
    from app.core.settings import RenderSettings
    from app.qt.exports import EXPORTERS
    from spectral import images

    w = opened
    if w.session.request.settings.display.profile != "six-primary":
        wait_full_frame(qtbot, w, lambda: _select(w.display_panel.profile, "six-primary"))
    frame, settings = w.session.frame, w.session.request.settings
    written = {}
    for kind, (*_, suffix, _fn) in EXPORTERS.items():
        with qtbot.waitSignal(w.session.exported, timeout=FRAME_TIMEOUT_MS) as blocker:
            w.export(kind, tmp_path / f"view_{kind}{suffix}")
        written[kind] = blocker.args[1]
    assert np.array_equal(images.read_png(written["png"][0]), frame.srgb)
    bands, centers = images.read_band_tiff(written["bands"][0])
    frame_bands = w.session.worker.service.call(render_jobs.frame_bands, frame)  # the renderer's copy
    np.testing.assert_allclose(bands, sum(frame_bands.values()), rtol=1e-6)
    assert len(centers) == bands.shape[-1]
    v, wl = images.read_spectral_exr(written["exr"][0])
    assert v.shape == frame.srgb.shape[:2] + (wl.size,) and wl[0] == 380
    np.testing.assert_allclose(images.read_signals_tiff(written["signals"][0]), frame.signals,
                               atol=SIGNAL_TOL)
    assert len(written["signals"]) == 3  # TIFF + the two projectors' PNGs
    assert images.read_rgb16_png(written["signals"][1]).shape == frame.srgb.shape
    assert RenderSettings.from_json(written["settings"][0]) == settings


def test_output_window_shows_the_projector_outputs(opened, qtbot):
    from app.qt.qt_output_window import SOURCES

    w = opened
    if w.session.request.settings.display.profile != "six-primary":
        wait_full_frame(qtbot, w, lambda: _select(w.display_panel.profile, "six-primary"))
    w.show_output()
    out = w.output_window
    assert np.array_equal(out.shown, w.session.frame.srgb)
    out.source.setCurrentText(SOURCES[1])
    a = out.shown.copy()
    out.source.setCurrentText(SOURCES[2])
    assert a.shape == out.shown.shape == w.session.frame.srgb.shape
    assert not np.array_equal(a, out.shown)  # the two projectors get different primaries
    out.close()


def test_gui_thread_never_stalls_during_a_full_render(opened, qtbot):
    """Event-loop latency while the worker renders: a 10 ms timer's largest gap.

    The window is from the first tick after the user's action (its slots and repaints
    have run) to the moment the worker hands the frame over; showing the frame
    afterwards is GUI work, not render time (reported separately).
    """
    w = opened
    ticks: list[float] = []
    timer = QTimer(interval=10)
    timer.timeout.connect(lambda: ticks.append(time.perf_counter()))
    done: list[float] = []
    # runs in the worker thread at hand-over: the render's end, before the GUI sees it
    w.session.worker.frame_ready.connect(lambda r, f: done.append((r.serial, time.perf_counter())),
                                         Qt.DirectConnection)
    qtbot.waitUntil(lambda: w.session.worker.busy == 0, timeout=FRAME_TIMEOUT_MS)
    timer.start()
    # start from an idle event loop: earlier tests' pending paints are not this render's stall
    qtbot.waitUntil(lambda: len(ticks) > IDLE_TICKS
                    and np.diff(ticks[-IDLE_TICKS:]).max() * 1e3 < IDLE_GAP_MS,
                    timeout=FRAME_TIMEOUT_MS)
    counters = worker_counters(w)
    # the light moves: ray casting (shadows), shading, relight and display all run again
    w.lights_panel.set_direction(0, 60.0, 35.0)
    n, serial = len(ticks), w.session.worker.service.latest_serial
    qtbot.waitUntil(lambda: any(s == serial for s, _ in done), timeout=FRAME_TIMEOUT_MS)
    timer.stop()
    end = next(t for s, t in done if s == serial)
    assert worker_counters(w)["raycast"] == counters["raycast"] + 1
    # from the first tick after the action (its own repaints are done) to the hand-over
    start = ticks[n]
    inside = [t for t in ticks if start <= t < end] + [end]
    gaps_ms = np.diff(inside) * 1e3
    assert len(gaps_ms) > 5, "the render was too short to measure anything"
    print(f"render {(end - start) * 1e3:.0f} ms, event-loop gaps max {gaps_ms.max():.0f} ms")
    assert_loop_turned(ticks, start, end)


def test_broken_files_report_errors_and_the_window_keeps_working(opened, qtbot, data_dir):
    w = opened
    for path in sorted((data_dir / "cad_broken").iterdir()):
        if path.suffix.lower() not in (".stp", ".step"):
            continue
        with qtbot.waitSignal(w.notifier.notified, timeout=FRAME_TIMEOUT_MS) as blocker:
            w.open_file(path)
        level, title, text = blocker.args
        assert path.name in title + text and level in ("error", "warning")
        qtbot.waitUntil(lambda: w.session.worker.busy == 0, timeout=FRAME_TIMEOUT_MS)
    # the window still renders: relight whatever is open now
    wait_full_frame(qtbot, w, lambda: _select(w.spectral_panel.illuminant, "D50"))
    assert w.session.frame.hit.any()


def test_unknown_files_and_unconfirmed_scripts_are_refused(opened, tmp_path):
    w = opened
    n = len(w.notifier.messages)
    assert not w.open_file(tmp_path / "notes.txt")
    assert w.notifier.messages[n][0] == "error"
    script = tmp_path / "part.py"
    script.write_text("raise SystemExit('must not run')\n")
    assert not w.open_file(script)  # the test window's confirmation says no
