"""Session files: round trip, relative paths, validation lines, and missing referenced files."""

from __future__ import annotations

import json
import shutil

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.core.session_file import (
    DEFAULT_MATERIAL,
    Bookmark,
    SessionDoc,
    SessionError,
    load_session,
    save_session,
    session_from_dict,
    session_to_dict,
)
from app.core.settings import CameraSpec, LightSpec, RenderSettings


@pytest.fixture
def review(tmp_path):
    """A folder with a part and a material file beside the session's own folder."""
    from app.demo import demo_part
    from spectral.brdf.library import material_path

    parts = tmp_path / "parts"
    parts.mkdir()
    part = shutil.copy(demo_part(), parts / "demo.step")
    material = shutil.copy(material_path("metal"), parts / "my-metal.h5")
    (tmp_path / "sessions").mkdir()
    return tmp_path, str(part), str(material)


def _doc(part, material) -> SessionDoc:
    cam = CameraSpec(view="custom", eye=(100.0, -200.0, 50.0), target=(0.0, 0.0, 0.0), fov_deg=25.0)
    s = RenderSettings(part=part, material_map={"button": material, "lens": "metal"}, illuminant="A",
                       lights=(LightSpec(vector=(0.2, 0.3, -1.0), intensity=1.5),), camera=cam,
                       hidden_parts=("grip",), display="P3", spp=4, width=320, height=200)
    return SessionDoc(s, "auto", 0.5, (Bookmark("front", CameraSpec(view="front")), Bookmark("mine", cam)))


def test_round_trip_with_paths_relative_to_the_session(review):
    root, part, material = review
    doc = _doc(part, material)
    path = save_session(doc, root / "sessions" / "r.scsession")
    data = json.loads(path.read_text())
    assert data["format"] == "spectracad-session" and data["version"] == 1
    assert data["settings"]["scene"]["part"] == "../parts/demo.step"
    assert data["settings"]["scene"]["material_map"] == {"button": "../parts/my-metal.h5", "lens": "metal"}
    back, missing = load_session(path)
    assert missing == [] and back == doc
    # the whole folder moved elsewhere: the relative paths still find the files
    moved = shutil.copytree(root, root.parent / "moved")
    back, missing = load_session(moved / "sessions" / "r.scsession")
    assert missing == [] and back.settings.scene.part == str(moved / "parts" / "demo.step")


def test_missing_files_are_named_and_the_rest_opens(review):
    root, part, material = review
    path = save_session(_doc(part, material), root / "sessions" / "r.scsession")
    (root / "parts" / "demo.step").unlink()
    (root / "parts" / "my-metal.h5").unlink()
    doc, missing = load_session(path)
    assert len(missing) == 2
    assert "settings.scene.part" in missing[0] and "demo.step" in missing[0] and str(path) in missing[0]
    assert "material_map.button" in missing[1] and "my-metal.h5" in missing[1]
    assert doc.settings.scene.material_map == {"lens": "metal"}  # the button takes the default
    assert doc.settings.illuminant == "A" and doc.quality_mode == "auto" and len(doc.bookmarks) == 2


def test_a_missing_default_material_falls_back(tmp_path):
    doc = SessionDoc(RenderSettings(material=str(tmp_path / "gone.h5")))
    back, missing = session_from_dict(session_to_dict(doc, tmp_path / "s.scsession"), "s", tmp_path)
    assert back.settings.scene.material == DEFAULT_MATERIAL and "gone.h5" in missing[0]


@pytest.mark.parametrize("edit, expected", [
    (lambda d: d.update(format="spectracad-settings"), "format: expected 'spectracad-session'"),
    (lambda d: d.update(version=9), "version: expected an integer 1..1, got 9"),
    (lambda d: d.update(extra=1), "extra: unknown field"),
    (lambda d: d["quality"].update(mode="fast"), "quality.mode: expected one of manual, auto"),
    (lambda d: d["quality"].update(target_de=-1), "quality.target_de: expected a positive"),
    (lambda d: d["bookmarks"][0].update(name=""), "bookmarks[0]: expected a non-empty name"),
    (lambda d: d["bookmarks"][1]["camera"].update(fov_deg=200),
     "bookmarks[1]: camera.fov_deg: expected (0, 180) degrees"),
    (lambda d: d["settings"]["spectral"].update(exposure=0), "settings: spectral.exposure"),
    (lambda d: d.update(settings=[]), "settings: expected an object, got list"),
])
def test_each_rejection_is_one_line_naming_file_field_and_expectation(tmp_path, edit, expected):
    data = session_to_dict(_doc(None, "metal"), tmp_path / "s.scsession")
    edit(data)
    path = tmp_path / "s.scsession"
    path.write_text(json.dumps(data))
    with pytest.raises(SessionError) as info:
        load_session(path)
    lines = str(info.value).splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{path}: {expected}"), lines


def test_several_problems_give_one_line_each(tmp_path):
    data = session_to_dict(_doc(None, "metal"), tmp_path / "s.scsession")
    data["quality"]["mode"] = "fast"
    data["bookmarks"] = [{"name": "x"}]
    with pytest.raises(SessionError) as info:
        session_from_dict(data, "s.scsession", tmp_path)
    assert len(str(info.value).splitlines()) == 2


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
                    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids,
                                                                              max_size=4), max_leaves=20))
def test_any_json_document_is_read_or_refused_with_a_session_error(tmp_path, value):
    for data in (value, {"format": "spectracad-session", "version": 1, "bookmarks": value},
                 {"format": "spectracad-session", "version": 1, "quality": value, "settings": value}):
        try:
            doc, missing = session_from_dict(data, "s", tmp_path)
        except SessionError as exc:
            assert str(exc).startswith("s: ")
        else:
            assert isinstance(doc, SessionDoc)
