"""The demo scene description (app/demo.py): which file it is and what its parts wear."""

from __future__ import annotations

import os

import pytest

import cad
from app.demo import DEMO, DEMO_MATERIALS, DemoScene, scene_materials


@pytest.fixture(scope="module")
def demo_parts():
    return cad.load(DEMO.part).part_names


def test_the_demo_part_is_the_demo_scene(tmp_path):
    link = tmp_path / "linked.step"
    os.symlink(DEMO.part, link)
    assert DEMO.is_scene(DEMO.part) and DEMO.is_scene(str(DEMO.part)) and DEMO.is_scene(link)
    assert not DEMO.is_scene(DEMO.part.with_suffix(".py"))


def test_the_demo_opens_with_its_per_part_materials(demo_parts):
    materials = scene_materials(DEMO.part, demo_parts)
    assert materials == {k: v for k, v in DEMO_MATERIALS.items() if k in demo_parts}
    assert materials, "the demo part has none of the parts DEMO_MATERIALS names"


def test_other_files_open_without_per_part_materials(demo_parts, tmp_path):
    assert scene_materials(tmp_path / "demo_part.step", demo_parts) == {}


def test_materials_for_keeps_only_present_parts_and_is_read_only():
    scene = DemoScene(DEMO.part, {"a": "metal", "b": "matte-paint"})
    assert scene.materials_for(["b", "c"]) == {"b": "matte-paint"}
    with pytest.raises(TypeError):
        scene.part_materials["a"] = "x"
