"""Compare mode in the window: enter it, give side B another illuminant, and check the map and
statistics it shows against two independent renders of the view's settings."""

from __future__ import annotations

import colour
import numpy as np
import pytest
from PySide6.QtGui import QKeySequence

import spectral
from app.core import compare, compare_export
from app.core.pipeline import Pipeline
from spectral import colorimetry
from tests.app.conftest import FRAME_TIMEOUT_MS

#: the map is ΔE00 in float64 of the same float32 XYZ as the independent renders
DE_ATOL = 1e-4
#: pixels of the shown false-colour map that may fall in the neighbouring colour-map entry
#: (a ΔE within DE_ATOL of an entry's boundary)
MAP_MISMATCH_FRACTION = 1e-3


def _settled(qtbot, w, done=lambda cmp: True):
    """Wait until a comparison for which ``done(comparison)`` holds is shown and nothing is queued."""
    ctrl = w.compare
    qtbot.waitUntil(lambda: (not ctrl.model.busy and w.session.worker.busy == 0
                             and ctrl.comparison is not None and done(ctrl.comparison)
                             and ctrl.shown_rgb is not None), timeout=FRAME_TIMEOUT_MS)
    return ctrl.comparison


def reference(s_a, s_b):
    """ΔE00 map (NaN off the part) of two independent renders, through colour-science, in
    side A's white (the comparison's default)."""
    frames = [Pipeline.from_settings(s).render() for s in (s_a, s_b)]
    S = spectral.illuminant(s_a.illuminant, spectral.WAVELENGTHS)
    white = colorimetry.illuminant_white_XYZ(S, spectral.WAVELENGTHS) * s_a.exposure
    xy = colour.XYZ_to_xy(white / 100.0)
    labs = [colour.XYZ_to_Lab(f.XYZ.astype(float) / white[1], xy) for f in frames]
    mask = frames[0].hit & frames[1].hit
    return np.where(mask, colour.delta_E(labs[0], labs[1], method="CIE 2000"), np.nan), mask


@pytest.mark.gui
def test_compare_mode_map_and_stats_equal_two_independent_renders(opened, qtbot):
    w = opened
    ctrl, panel, action = w.compare, w.compare_panel, w.compare_action
    assert action.shortcut() == QKeySequence("Ctrl+K") and not w.compare_dock.isVisible()
    action.trigger()  # View ▸ Compare
    cmp = _settled(qtbot, w)
    view = w.session.request.settings
    assert ctrl.model.active and w.compare_dock.isVisible()
    assert ctrl.model.b == compare.copied_side(view)  # side B entered as a copy of A
    assert cmp.settings_b == cmp.settings_a == view and ctrl.model.stats["max"] == 0.0
    np.testing.assert_array_equal(ctrl.shown_rgb, compare_export.split_image(
        w.session.frame.srgb, w.session.frame.srgb, 0.5))  # the split view of two equal sides

    panel.choose(panel.illuminant, "A")  # side B's illuminant, as the user picks it
    cmp = _settled(qtbot, w, lambda c: str(c.settings_b.illuminant) == "A")
    s_a, s_b = view, view.with_(illuminant="A", group_illuminants={})
    assert cmp.settings_a == s_a and cmp.settings_b == s_b
    ref, mask = reference(s_a, s_b)
    np.testing.assert_array_equal(cmp.mask, mask)
    np.testing.assert_allclose(cmp.delta_E[mask], ref[mask], atol=DE_ATOL)
    ref_stats = compare.statistics(ref, mask)
    assert ref_stats["max"] > 1.0  # illuminant A against D65: a real difference is compared
    for k in ("mean", "p95", "max"):  # the dock's figures
        assert ctrl.model.stats[k] == pytest.approx(ref_stats[k], abs=DE_ATOL)
        assert f"{k} {ref_stats[k]:.3f}" in panel.stats_label.text()
    assert f"{ref_stats['pixels']} part pixels" in panel.stats_label.text()

    panel.choose(panel.show_combo, "dE")  # the viewport shows the map
    expected = compare_export.false_colour(ref, compare_export.scale_max(ref_stats))
    differs = (ctrl.shown_rgb != expected).any(axis=-1)
    assert differs.mean() <= MAP_MISMATCH_FRACTION
    shot = w.viewport.screenshot()
    assert shot.shape == expected.shape
    assert (shot != ctrl.shown_rgb).any(axis=-1).mean() <= MAP_MISMATCH_FRACTION  # what is on screen
    assert panel.bar_max.text() == f"{compare_export.scale_max(ref_stats):g}"


@pytest.mark.gui
def test_pixel_probes_and_export(opened, qtbot, tmp_path):
    w = opened
    ctrl, panel = w.compare, w.compare_panel
    if not ctrl.model.active:
        w.compare_action.trigger()
        panel.choose(panel.illuminant, "A")
    cmp = _settled(qtbot, w, lambda c: str(c.settings_b.illuminant) == "A")
    (y, x), (y2, x2) = np.argwhere(cmp.mask)[[0, -1]]
    w.viewport.clicked.emit(int(x), int(y))  # a click on the viewport: the same pixel, A vs B
    assert ctrl.model.probe["delta_E"] == pytest.approx(float(cmp.delta_E[y, x]), abs=DE_ATOL)
    assert "ΔE00" in panel.probe_label.text()
    panel.choose(panel.show_combo, "dE")
    panel.choose(panel.probe_mode, "pair")  # in the map: a pixel of A, then one of B
    w.viewport.clicked.emit(int(x), int(y))
    assert "click a second pixel" in panel.probe_label.text()
    w.viewport.clicked.emit(int(x2), int(y2))
    lab_a, lab_b = cmp.Lab_a[y, x], cmp.Lab_b[y2, x2]
    assert ctrl.model.probe["delta_E"] == pytest.approx(
        float(colour.delta_E(lab_a, lab_b, method="CIE 2000")), abs=1e-9)

    panel.choose(panel.show_combo, "side")  # side by side: each click probes the side under it
    h, wd = cmp.mask.shape
    both = compare_export.side_by_side(cmp.frame_a.srgb, cmp.frame_b.srgb)
    np.testing.assert_array_equal(ctrl.shown_rgb, both)
    w.viewport.clicked.emit(wd * 3 // 4, h // 2)  # B's half first
    w.viewport.clicked.emit(wd // 4, h // 2)
    first, second = ctrl.model.probe["first"], ctrl.model.probe["second"]
    assert (first["side"], second["side"]) == ("B", "A") and (first["x"], second["x"]) == (
        2 * (wd * 3 // 4 - (wd - wd // 2)), 2 * (wd // 4))

    with qtbot.waitSignal(w.session.exported, timeout=FRAME_TIMEOUT_MS) as blocker:
        ctrl.export(tmp_path / "cmp.json")
    assert sorted(p.name for p in blocker.args[1]) == sorted(
        ["cmp_dE.png", "cmp_dE.exr", "cmp_dE.npy", "cmp_A.png", "cmp_B.png", "cmp_stats.csv", "cmp.json"])

    w.compare_action.trigger()  # leave compare mode: the view's own image is back
    qtbot.waitUntil(lambda: not ctrl.model.active and ctrl.comparison is None)
    assert not w.compare_dock.isVisible() and ctrl.model.stats is None


def test_the_panel_sets_side_b_and_shows_the_model(qtbot):
    from app.core.settings import RenderSettings
    from app.qt.qt_compare import COPIED, QtCompare

    model = compare.CompareModel(b=compare.copied_side(RenderSettings(material_map={"grip": "metal"})))
    panel = QtCompare(model)
    qtbot.addWidget(panel)
    assert panel.material.currentData() == COPIED and panel.illuminant.currentData() == "D65"
    panel.choose(panel.material, "matte-paint")  # one material on every part
    assert model.b["material"] == "matte-paint" and "material_map" not in model.b
    assert panel.material.findData(COPIED) < 0  # nothing left to choose "as copied" from
    panel.choose(panel.illuminant, None)  # same as A: follows the view
    assert "illuminant" not in model.b and model.b["display"] == "sRGB"
    model.show = "dE"
    assert panel.show_combo.currentData() == "dE" and not panel.split.isEnabled()
    model.stats = {"mean": 1.25, "p95": 2.5, "max": 3.0, "pixels": 7, "basis": "shown"}
    assert panel.stats_label.text() == "ΔE00 over 7 part pixels (shown): mean 1.250 · p95 2.500 · max 3.000"
    assert panel.bar_max.text() == "5"
    panel.disconnect_model()
