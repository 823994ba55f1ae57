"""The Lights dock's environment, floor and sampling controls on the demo scene (real window).

Choosing a map lights the part with its groups env:R|G|B beside the key light; the rotation
ray casts again; the intensity is the groups' factor (a relight); a bad file is refused with
one line through the notifier; the floor and sampling boxes set their settings; and every
control follows settings changed elsewhere (a booth, a saved view).
"""

from __future__ import annotations

import numpy as np
import pytest

from app.core.environments import bundled_environments, environment_of, environment_spec
from app.core.settings_fields import LIGHT_SAMPLING
from app.core.stages import FLOOR
from spectral.io.environment_maps import write_exr_rgb
from tests.app.conftest import GUI_SIZE, main_window, wait_full_frame

pytestmark = pytest.mark.gui

ENV_GROUPS = ("env:R", "env:G", "env:B")
#: share of the metal ring's band signal the studio map gives beside the key light
MIN_RING_ENV_SHARE = 0.3


@pytest.fixture(scope="module")
def gui_window(qapp, tmp_path_factory):
    """The thread worker: these tests read frames' band images (a render process keeps them)."""
    yield from main_window(qapp, tmp_path_factory, thread_worker=True, dialogs=False, size=GUI_SIZE,
                           confirm_script=lambda path: False)


def _studio(w, qtbot):
    """The studio map chosen (a render if it was not), the key light beside it."""
    if w.environment_panel.map.currentText() != "studio":
        wait_full_frame(qtbot, w, lambda: w.environment_panel.choose("studio"))
    return w.session.request, w.session.frame


def _ring(w) -> np.ndarray:
    gb = w.session.worker.service.call(lambda pipe: pipe.gbuffer())
    return gb.hit & (gb.part_id == gb.part_names.index("lens_ring"))


def _env_signal(frame, mask) -> np.ndarray:
    """(K,) summed band signal of the environment's groups at the pixels of ``mask``."""
    return sum(frame.bands[g][mask].sum(axis=-1) for g in ENV_GROUPS)


def _errors(w) -> list:
    return [m for m in w.notifier.messages if m[0] == "error"]


def test_the_combo_offers_none_the_bundled_maps_and_another_file(opened):
    items = opened.environment_panel.items()
    assert items[0] == "None" and items[-1] == "Other file…"
    assert set(bundled_environments()) <= set(items) and "studio" in items
    assert not opened.environment_panel.intensity.isEnabled()  # no environment yet


def test_choosing_studio_lights_the_part_and_the_metal_ring_reflects_it(opened, qtbot):
    w = opened
    request, frame = wait_full_frame(qtbot, w, lambda: w.environment_panel.choose("studio"))
    lights = request.settings.lights.sources
    assert [s.kind for s in lights] == ["directional", "environment"]  # the key light kept
    assert environment_of(lights).file == str(bundled_environments()["studio"])
    assert set(ENV_GROUPS) <= set(frame.bands) and "key" in frame.bands
    ring = _ring(w)
    env = _env_signal(frame, ring)
    total = sum(frame.bands[g][ring].sum(axis=-1) for g in frame.bands)
    assert ring.sum() > 20 and env.sum() > MIN_RING_ENV_SHARE * total.sum()
    assert env.max() > 2 * np.median(env)  # highlights: the softbox in the ring, not a flat glow
    panel = w.environment_panel
    assert panel.map.currentText() == "studio" and panel.intensity.value() == 1.0
    assert not w.booth_panel.checks and w.lights_panel.light_count() == 1  # no tube or row for it


def test_rotating_the_environment_ray_casts_and_moves_the_reflection(opened, qtbot):
    w = opened
    _, before_frame = _studio(w, qtbot)
    ring = _ring(w)
    before = dict(w.session.pipeline.counters)
    request, frame = wait_full_frame(qtbot, w, lambda: w.environment_panel.set_rotation(90))
    assert environment_of(request.settings.lights.sources).rotation_deg == 90.0
    assert w.session.pipeline.counters["raycast"] > before["raycast"]
    assert not np.allclose(_env_signal(frame, ring), _env_signal(before_frame, ring), rtol=0.05)
    assert w.environment_panel.rotation.value() == 90 and w.environment_panel.rotation_box.value() == 90
    wait_full_frame(qtbot, w, lambda: w.environment_panel.set_rotation(0))


def test_environment_intensity_is_a_relight(opened, qtbot):
    w = opened
    _, before_frame = _studio(w, qtbot)
    before = dict(w.session.pipeline.counters)
    request, frame = wait_full_frame(qtbot, w, lambda: w.environment_panel.intensity.setValue(2.0))
    assert all(request.settings.lights.scale_of(g) == 2.0 for g in ENV_GROUPS)
    assert environment_of(request.settings.lights.sources).intensity == 1.0  # the spec: unchanged
    counters = w.session.pipeline.counters
    assert counters["raycast"] == before["raycast"] and counters["shade"] == before["shade"]
    assert counters["relight"] > before["relight"]
    assert frame.XYZ[..., 1].sum() > before_frame.XYZ[..., 1].sum()
    wait_full_frame(qtbot, w, lambda: w.environment_panel.intensity.setValue(1.0))


@pytest.mark.parametrize("content", ["junk", "square"])
def test_a_bad_map_is_refused_with_one_line_and_the_lights_stay(opened, qtbot, tmp_path, monkeypatch,
                                                                 content):
    w = opened
    _studio(w, qtbot)
    lights = w.session.state.lights.sources
    bad = tmp_path / f"{content}.exr"
    if content == "junk":
        bad.write_bytes(b"not an OpenEXR file")
    else:  # readable, not lat-long
        write_exr_rgb(bad, np.ones((16, 16, 3), np.float32))
    monkeypatch.setattr(w, "_choose_file", lambda *a: str(bad))
    with qtbot.waitSignal(w.notifier.notified, timeout=60_000) as blocker:
        w.environment_panel.choose("Other file…")
    level, title, text = blocker.args
    assert (level, title) == ("error", "Environment") and "\n" not in text and bad.name in text
    assert ("lat-long" if content == "square" else "OpenEXR") in text
    assert w.session.state.lights.sources == lights
    assert w.environment_panel.map.currentText() == "studio"
    assert not [m for m in _errors(w) if m[1] == "Render failed"]


def test_another_file_is_offered_by_its_name(opened, qtbot, tmp_path, monkeypatch):
    w = opened
    grey = write_exr_rgb(tmp_path / "grey.exr", np.full((16, 32, 3), 0.2, np.float32))
    monkeypatch.setattr(w, "_choose_file", lambda *a: str(grey))
    request, frame = wait_full_frame(qtbot, w, lambda: w.environment_panel.choose("Other file…"))
    assert environment_of(request.settings.lights.sources).file == str(grey)
    assert w.environment_panel.map.currentText() == "grey.exr" and set(ENV_GROUPS) <= set(frame.bands)
    monkeypatch.setattr(w, "_choose_file", lambda *a: "")  # cancelled: nothing changes
    w.environment_panel.choose("Other file…")
    assert w.environment_panel.map.currentText() == "grey.exr"


def test_none_removes_the_environment(opened, qtbot):
    w = opened
    _studio(w, qtbot)
    request, frame = wait_full_frame(qtbot, w, lambda: w.environment_panel.choose("None"))
    assert [s.kind for s in request.settings.lights] == ["directional"]
    assert not set(ENV_GROUPS) & set(frame.bands)
    assert not w.environment_panel.rotation.isEnabled()


def test_the_floor_box_adds_the_floor_part_and_the_albedo_reshades(opened, qtbot):
    w = opened
    request, _ = wait_full_frame(qtbot, w, lambda: w.floor_panel.floor.setChecked(True))
    assert request.settings.scene.floor
    gb = w.session.worker.service.call(lambda pipe: pipe.gbuffer())
    assert FLOOR in gb.part_names and (gb.part_id[gb.hit] == gb.part_names.index(FLOOR)).any()
    before = dict(w.session.pipeline.counters)
    request, _ = wait_full_frame(qtbot, w, lambda: w.floor_panel.albedo.setValue(0.8))
    assert request.settings.scene.floor_albedo == 0.8
    assert w.session.pipeline.counters["raycast"] == before["raycast"]
    wait_full_frame(qtbot, w, lambda: w.floor_panel.floor.setChecked(False))
    assert not w.floor_panel.albedo.isEnabled()


def test_the_sampling_combo_comes_from_the_registry_and_sets_the_setting(opened, qtbot):
    w = opened
    _studio(w, qtbot)
    combo = w.booth_panel.sampling
    assert [combo.itemText(i) for i in range(combo.count())] == list(LIGHT_SAMPLING)
    assert combo.itemData(1, 3) == f"mis: {LIGHT_SAMPLING['mis']}" and "auto" in combo.toolTip()
    request, frame = wait_full_frame(qtbot, w, lambda: w.booth_panel.set_sampling("mis"))
    assert request.settings.quality.sampling == "mis" and frame.stats["sampling"] == "mis"
    request, frame = wait_full_frame(qtbot, w, lambda: w.booth_panel.set_sampling("auto"))
    assert frame.stats["sampling"] == "light"  # auto: light samples for an environment (bench.mis)


def test_the_light_boxes_leave_the_environment_to_its_box_and_count_it(opened, qtbot):
    w = opened
    _studio(w, qtbot)
    model, panel = w.session.state.lights, w.lights_panel
    assert [s.kind for s in model.sources] == ["directional", "environment"]
    assert panel.light_count() == 1 and panel.editor(0).remove_button.isEnabled()  # it counts
    request, frame = wait_full_frame(qtbot, w, lambda: panel.add_light("rect"))
    assert [s.kind for s in request.settings.lights] == ["directional", "rect", "environment"]
    assert panel.light_count() == 2 and panel.editor(1).title().startswith("Light 2:")
    with pytest.raises(KeyError):
        panel.editor(2)  # the environment: no box in the list
    assert w.environment_panel.map.currentText() == "studio" and set(ENV_GROUPS) <= set(frame.bands)
    request, _ = wait_full_frame(qtbot, w, lambda: panel.editor(1).remove_button.click())
    assert [s.kind for s in request.settings.lights] == ["directional", "environment"]


def test_the_environment_alone_is_the_last_light(opened, qtbot):
    w = opened
    _studio(w, qtbot)
    model, panel, none = w.session.state.lights, w.lights_panel, w.environment_panel.map.model().item(0)
    assert none.isEnabled()
    request, _ = wait_full_frame(qtbot, w, lambda: panel.remove_light(0))
    assert [s.kind for s in request.settings.lights] == ["environment"] and panel.light_count() == 0
    assert not none.isEnabled()  # as a last light's Remove
    with qtbot.waitSignal(w.notifier.notified, timeout=10_000) as blocker:
        w.environment_panel.choose("None")
    level, title, text = blocker.args
    assert (level, title) == ("error", "Environment") and "last light" in text
    assert [s.kind for s in model.sources] == ["environment"]
    request, _ = wait_full_frame(qtbot, w, lambda: panel.add_light("directional"))
    assert [s.kind for s in request.settings.lights] == ["directional", "environment"]
    assert none.isEnabled() and panel.light_count() == 1


def test_a_spectral_map_has_its_components_as_groups_and_the_intensity_scales_them(opened, qtbot):
    w = opened
    panel = w.environment_panel
    _studio(w, qtbot)
    wait_full_frame(qtbot, w, lambda: panel.intensity.setValue(2.0))
    request, frame = wait_full_frame(qtbot, w, lambda: panel.choose("studio_spectral"))
    groups = w.session.environment_groups(environment_of(request.settings.lights.sources))
    assert groups[0] == "env:S0" and set(groups) <= set(frame.bands)
    assert not set(ENV_GROUPS) & (set(frame.bands) | set(request.settings.lights.group_scale))
    assert all(request.settings.lights.scale_of(g) == 2.0 for g in groups)  # the intensity carried over
    assert panel.intensity.value() == 2.0 and "env:S0" in panel.intensity.toolTip()
    before = dict(w.session.pipeline.counters)
    request, _ = wait_full_frame(qtbot, w, lambda: panel.intensity.setValue(1.0))
    assert all(request.settings.lights.scale_of(g) == 1.0 for g in groups)
    assert w.session.pipeline.counters["raycast"] == before["raycast"]  # a relight
    request, _ = wait_full_frame(qtbot, w, lambda: panel.choose("studio"))
    assert all(request.settings.lights.scale_of(g) == 1.0 for g in ENV_GROUPS)
    assert not set(groups) & set(request.settings.lights.group_scale)


def test_a_saved_views_spectral_map_has_its_groups_read_for_the_intensity(opened, qtbot, tmp_path):
    w = opened
    copy = tmp_path / "copy_spectral.exr"  # a file the session has not read
    copy.write_bytes(bundled_environments()["studio_spectral"].read_bytes())
    spec = environment_spec(copy)
    saved = w.session.state.to_settings().with_(lights=(w.session.state.lights.sources[0], spec),
                                                group_scale={"env:S0": 1.5, "env:S1": 1.5, "env:S2": 1.5})
    wait_full_frame(qtbot, w, lambda: w.session.state.apply_settings(saved))
    qtbot.waitUntil(lambda: w.session.environment_groups(spec)[0] == "env:S0", timeout=180_000)
    assert w.environment_panel.map.currentText() == copy.name
    assert w.environment_panel.intensity.value() == pytest.approx(1.5)
    wait_full_frame(qtbot, w, lambda: w.environment_panel.choose("studio"))


def test_the_controls_follow_settings_changed_elsewhere(opened, qtbot):
    w = opened
    wait_full_frame(qtbot, w, lambda: w.booth_panel.choose("textile"))  # lights, floor replaced
    env, floor = w.environment_panel, w.floor_panel
    assert env.map.currentText() == "None" and floor.floor.isChecked()
    assert floor.albedo.value() == pytest.approx(0.5)
    saved = w.session.state.to_settings().with_(
        lights=(environment_spec(bundled_environments()["studio"], 45.0),),
        group_scale={g: 1.5 for g in ENV_GROUPS}, floor=False, sampling="light")
    wait_full_frame(qtbot, w, lambda: w.session.state.apply_settings(saved))  # a saved view opened
    assert env.map.currentText() == "studio" and env.rotation.value() == 45
    assert env.rotation_box.value() == 45 and env.intensity.value() == pytest.approx(1.5)
    assert not floor.floor.isChecked() and w.booth_panel.sampling.currentText() == "light"
    wait_full_frame(qtbot, w, lambda: w.booth_panel.choose(None))
    assert env.map.currentText() == "None"
    assert not [m for m in _errors(w) if m[1] == "Render failed"]
