"""The Qt-free application state: events, and the round trip to render settings."""

from __future__ import annotations

import pytest

from app.core.settings import CameraSpec, LightSpec, RenderSettings
from app.core.state import AppState, SceneModel


def test_setting_a_value_emits_once_and_only_on_change():
    m = SceneModel(parts=("a", "b"))
    seen = []
    m.events.material_map.connect(seen.append)
    m.set_material("a", "metal")
    m.set_material("a", "metal")
    assert seen == [{"a": "metal"}]
    assert m.material_of("a") == "metal" and m.material_of("b") == m.material


def test_visibility_keeps_part_order_and_round_trips():
    m = SceneModel(parts=("a", "b", "c"))
    m.set_visible("c", False)
    m.set_visible("a", False)
    assert m.hidden_parts == ("a", "c")
    m.set_visible("a", True)
    assert m.hidden_parts == ("c",)


def test_state_to_settings_round_trip():
    s = RenderSettings(part="x.step", width=320, height=240,
                       camera=CameraSpec(view="custom", eye=(1.0, 2.0, 3.0), target=(0.0, 0.0, 0.0)),
                       lights=(LightSpec(vector=(0.0, 0.0, -1.0), intensity=2.0),),
                       material="metal", material_map={"lens": "glossy-plastic"}, illuminant="A",
                       prior="markov:0.95", estimator="pinv", noise=1e-3, exposure=0.5,
                       display="six-primary", display_method="lut", hidden_parts=("grip",))
    state = AppState()
    state.apply_settings(s)
    assert state.to_settings() == s
    assert RenderSettings.from_json(state.to_settings().to_json()) == s


def test_models_mirror_the_schema_sections():
    """Every settings section has a model with exactly its fields (plus GUI-only extras)."""
    from dataclasses import fields

    from app.core.settings import SECTIONS

    state = AppState()
    for name, section in SECTIONS.items():
        model_fields = {f.name for f in fields(state.sections[name])}
        assert {f.name for f in fields(section)} <= model_fields
    assert {f.name for f in fields(state.scene)} - {f.name for f in fields(SECTIONS["scene"])} == {
        "parts", "part_colors"}


def test_unknown_field_is_an_error():
    with pytest.raises(ValueError, match="did you mean 'illuminant'"):
        RenderSettings(illuminat="A")
