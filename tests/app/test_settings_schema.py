"""The one settings schema: sections, typed specs, migration, rejections (issue 11)."""

from __future__ import annotations

import json

import pytest

from app.core.settings import SECTIONS, VERSION, RenderSettings, SettingsError, Stage
from spectral.core.specs import ILLUMINANT_FORMULAS, IlluminantSpec, NoiseSpec, PriorSpec

#: a view exported by the flat schema of version 1 (before the consolidation)
V1_DOC = {
    "format": "spectracad-settings", "version": 1, "part": "x.step", "width": 320, "height": 240,
    "camera": {"view": "custom", "eye": [1.0, 2.0, 3.0], "target": [0.0, 0.0, 0.0], "up": [0, 0, 1],
               "fov_deg": 25.0},
    "lights": [{"kind": "point", "vector": [1, 2, 3], "intensity": 2.0, "group": "key"}],
    "material": "metal", "material_map": {"lens": "glossy-plastic"}, "illuminant": "blackbody:3200",
    "group_illuminants": {}, "prior": "markov:0.95", "estimator": "pinv", "noise": 0.001, "exposure": 0.5,
    "interpolation": "nearest", "pixel_fraction": 1.0, "display": "six-primary", "display_method": "lut",
    "hidden_parts": ["grip", "body"], "wavelength_step": 10.0,
}


def test_version_1_file_is_migrated(tmp_path):
    path = tmp_path / "v1.json"
    path.write_text(json.dumps(V1_DOC))
    s = RenderSettings.from_json(path)
    assert (s.view.width, s.lights.sources[0].kind, s.display.profile, s.display.method) == (
        320, "point", "six-primary", "lut")
    assert s.spectral.illuminant.kelvin == 3200 and s.spectral.prior.rho == 0.95
    assert s.scene.hidden_parts == ("body", "grip")  # canonical: sorted
    again = RenderSettings.from_json(s.to_json())
    assert again == s and json.loads(s.to_json())["version"] == VERSION


def test_every_problem_is_one_line_naming_file_and_field(tmp_path):
    doc = {**V1_DOC, "width": "160", "display_method": "bogus", "noise": "loud"}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(SettingsError) as err:
        RenderSettings.from_json(path)
    lines = str(err.value).splitlines()
    assert len(lines) == 3 and all(line.startswith(str(path)) for line in lines)
    assert any("view.width" in line and "whole number" in line for line in lines)
    assert any("display.method" in line and "spectral" in line for line in lines)
    assert any("spectral.noise" in line for line in lines)


@pytest.mark.parametrize("doc", [[], "x", None, 3, {"format": "other"},
                                 {"format": "spectracad-settings", "version": "2"},
                                 {"format": "spectracad-settings", "version": 99}])
def test_documents_that_are_not_settings_are_refused(doc):
    with pytest.raises(SettingsError):
        RenderSettings.from_dict(doc)


def test_unknown_key_suggests_the_nearest():
    doc = json.loads(RenderSettings().to_json())
    doc["spectral"]["iluminant"] = "A"
    with pytest.raises(SettingsError, match="did you mean 'illuminant'"):
        RenderSettings.from_dict(doc)


def test_flat_and_section_access_agree():
    s = RenderSettings(illuminant="A", display="P3", width=100)
    assert s.illuminant == s.spectral.illuminant == "A"
    assert s.display.profile == "P3" and s.width == s.view.width == 100
    t = s.with_(display_method="lut", lights=())
    assert t.display.method == "lut" and tuple(t.lights) == () and t.illuminant == "A"


def test_first_stage_follows_the_schema():
    s = RenderSettings()
    assert s.first_stage(s) is None
    assert s.with_(illuminant="A").first_stage(s) is Stage.RELIGHT
    assert s.with_(display="P3").first_stage(s) is Stage.DISPLAY
    assert s.with_(interpolation="nearest", illuminant="A").first_stage(s) is Stage.SHADE
    assert s.with_(width=10).first_stage(s) is Stage.RAYCAST


def test_schema_rows_cover_every_field():
    rows = RenderSettings.schema_rows()
    assert len(rows) == sum(len(cls.__dataclass_fields__) for cls in SECTIONS.values())
    assert all(row["invalidates"] in {str(st) for st in Stage} for row in rows)


def test_specs_parse_once_and_check_ranges():
    assert IlluminantSpec("D65").kind == "named"
    bb = IlluminantSpec("blackbody:3200")
    assert bb.kind == "formula" and bb.formula is ILLUMINANT_FORMULAS["blackbody"] and bb.kelvin == 3200
    with pytest.raises(ValueError, match=r"\[100, 100000\]"):
        IlluminantSpec("blackbody:50")
    assert PriorSpec("markov:0.9").rho == 0.9
    with pytest.raises(ValueError, match="rho"):
        PriorSpec("markov:1.5")
    assert NoiseSpec.parse("1e-4") == NoiseSpec("variance", 1e-4)
    assert NoiseSpec.parse("camera").to_json() == "camera"
    with pytest.raises(ValueError):
        NoiseSpec.parse("-1")


def test_docs_settings_table_is_current():
    from pathlib import Path

    from app.core.settings_doc import document

    doc = Path(__file__).resolve().parents[2] / "docs" / "settings.md"
    assert doc.read_text() == document(), "regenerate: python -m app.core.settings_doc > docs/settings.md"


def test_memo_entries_keep_their_owner_alive():
    """An id-keyed entry holds its owner, so another object cannot reuse the id and hit it."""
    import gc

    from app.core.memo import Memo

    memo, calls = Memo(size=4), []

    class Owner:
        pass

    first = Owner()
    assert memo.get("k", 1, lambda: calls.append(1) or "a", owner=first) == "a"
    del first
    gc.collect()
    for _ in range(50):  # new objects: none may share the live entry's id
        assert memo.get("k", 1, lambda: calls.append(1) or "b", owner=Owner()) == "b"
    assert len(calls) == 51


def test_an_image_side_beyond_the_limit_is_refused():
    with pytest.raises(SettingsError, match="at most 32768 pixels, got 1000000000"):
        RenderSettings(width=10**9)
    assert RenderSettings(height=32768).height == 32768
