"""Light gizmo: dragging a handle in the viewport moves the light in the model, once, on release."""

from __future__ import annotations

import numpy as np
import pytest

from app.core.settings import LightSpec
from app.core.state import LightModel
from tests.app.conftest import wait_full_frame, worker_counters

#: direction agreement (unit vectors; float64 through VTK and back)
DIR_TOL = 1e-9
#: a drag this far (display pixels) turns the light by a clearly visible angle
DRAG_PX = (60, 40)
MIN_TURN_DEG = 5.0
#: share of the drag the handle follows on screen (the snap back onto the sphere takes some)
MIN_FOLLOW = 0.5


# ---------------------------------------------------------------- Qt-free helpers
def test_set_light_direction_counts_directional_lights_only():
    m = LightModel(sources=(LightSpec(kind="point", vector=(1.0, 2.0, 3.0)), LightSpec()))
    seen = []
    m.events.sources.connect(seen.append)
    from app.viewport.light_gizmo import set_light_direction

    set_light_direction(m, 0, (0.0, 0.0, -1.0))
    assert m.sources[1].vector == (0.0, 0.0, -1.0) and m.sources[0].vector == (1.0, 2.0, 3.0)
    assert len(seen) == 1  # one model value


def test_direction_points_from_the_handle_to_the_centre():
    from app.viewport.light_gizmo import direction_from

    np.testing.assert_allclose(direction_from((0, 0, 5), (0, 0, 1)), (0, 0, -1), atol=DIR_TOL)
    assert direction_from((1, 1, 1), (1, 1, 1)) is None


# ---------------------------------------------------------------- GUI
def _angle_deg(a, b) -> float:
    a, b = (np.asarray(v, float) / np.linalg.norm(v) for v in (a, b))
    return float(np.degrees(np.arccos(np.clip(a @ b, -1, 1))))


def _drag(viewport, start, end) -> None:
    """Left-button drag through the VTK interactor, as the user's mouse does (display pixels)."""
    iren = viewport.plotter.iren.interactor
    x0, y0 = (int(round(v)) for v in start)
    x1, y1 = (int(round(v)) for v in end)
    iren.SetEventInformation(x0, y0, 0, 0)
    iren.InvokeEvent("MouseMoveEvent")
    iren.InvokeEvent("LeftButtonPressEvent")
    for t in np.linspace(0.25, 1.0, 4):
        iren.SetEventInformation(int(x0 + t * (x1 - x0)), int(y0 + t * (y1 - y0)), 0, 0)
        iren.InvokeEvent("MouseMoveEvent")
    iren.InvokeEvent("LeftButtonReleaseEvent")


@pytest.mark.gui
def test_handle_sits_at_the_arrow_tip_and_shows_over_the_image(opened):
    w = opened
    gizmo, light = w.viewport.light_gizmo, w.session.state.lights.sources[0]
    d = np.asarray(light.vector) / np.linalg.norm(light.vector)
    np.testing.assert_allclose(gizmo.handle_position(0), gizmo.tip(d), atol=DIR_TOL)
    np.testing.assert_allclose(gizmo.direction(0), d, atol=DIR_TOL)
    assert w.viewport.image_shown
    x, y = gizmo.display_position(0)
    width, height = w.viewport.pixel_size()
    assert 0 <= x < width and 0 <= y < height, "the handle is in view"
    row, col = height - 1 - int(round(y)), int(round(x))  # VTK rows go up
    with_gizmo, image = w.viewport.screenshot(gizmo=True), w.viewport.screenshot()
    # the handle covers the spectral image at its place; without the gizmo the image is exact
    assert np.abs(with_gizmo[row, col].astype(int) - image[row, col]).max() > 40
    assert np.abs(image.astype(int) - w.session.frame.srgb).max() <= 2


@pytest.mark.gui
def test_dragging_the_handle_moves_the_light_the_sliders_follow_and_a_render_runs(opened, qtbot):
    from app.qt.qt_lights import light_angles

    w = opened
    gizmo, model = w.viewport.light_gizmo, w.session.state.lights
    before = model.sources[0].vector
    changes = []
    model.events.sources.connect(changes.append)
    raycasts = worker_counters(w)["raycast"]
    start = gizmo.display_position(0)
    end = (start[0] + DRAG_PX[0], start[1] + DRAG_PX[1])
    request, frame = wait_full_frame(qtbot, w, lambda: _drag(w.viewport, start, end))
    model.events.sources.disconnect(changes.append)
    after = model.sources[0].vector
    assert len(changes) == 1, "the model is set once, on release"
    assert _angle_deg(before, after) > MIN_TURN_DEG
    np.testing.assert_allclose(after, gizmo.direction(0), atol=DIR_TOL)  # snapped to the new tip
    # the handle followed the pointer (then snapped radially onto the arrows' sphere)
    moved, drag = np.subtract(gizmo.display_position(0), start), np.asarray(DRAG_PX, float)
    assert moved @ drag / (drag @ drag) > MIN_FOLLOW
    az, el, _ = w.lights_panel.controls(0)
    assert (az.value(), el.value()) == tuple(int(round(a)) for a in light_angles(after))
    assert request.settings.lights[0].vector == after
    assert worker_counters(w)["raycast"] == raycasts + 1  # shadows of the new light


@pytest.mark.gui
def test_moving_the_sliders_moves_the_handle(opened, qtbot):
    from app.qt.qt_lights import light_vector

    w = opened
    wait_full_frame(qtbot, w, lambda: w.lights_panel.set_direction(0, -120.0, 40.0))
    np.testing.assert_allclose(w.viewport.light_gizmo.direction(0), light_vector(-120.0, 40.0),
                               atol=DIR_TOL)


@pytest.mark.gui
def test_a_drag_away_from_the_handles_still_orbits_the_camera(opened, qtbot):
    w = opened
    lights, camera = w.session.state.lights.sources, w.viewport.camera_spec()
    width, height = w.viewport.pixel_size()
    start = (width * 0.5, height * 0.15)  # empty background, away from the arrow
    hx, hy = w.viewport.light_gizmo.display_position(0)
    assert np.hypot(start[0] - hx, start[1] - hy) > 100
    wait_full_frame(qtbot, w, lambda: _drag(w.viewport, start, (start[0] + 80, start[1])))
    assert w.viewport.camera_spec() != camera
    assert w.session.state.lights.sources == lights
