"""app.core.environments: the bundled maps, the environment of a light list, its intensity as a relight."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from app.core import environments as env
from app.core.pipeline import Pipeline
from app.core.settings import LightSpec
from app.demo import DEMO

KEY = LightSpec()
FILL = LightSpec(kind="point", vector=(0.0, 0.0, 300.0), group="fill")
#: float32 relight rounding between a factor in the spec and one in the groups' scale
RELIGHT_RTOL = 1e-4


def test_the_studio_map_is_bundled():
    maps = env.bundled_environments()
    assert "studio" in maps and maps["studio"].suffix == ".exr" and maps["studio"].is_file()


def test_environment_spec_is_checked_by_the_schema():
    spec = env.environment_spec("sky.hdr", 30)
    assert (spec.kind, spec.file, spec.rotation_deg, spec.group) == ("environment", "sky.hdr", 30.0, "env")
    assert spec.groups == ("env:R", "env:G", "env:B")
    with pytest.raises(ValueError, match=r"\.exr"):
        env.environment_spec("sky.png")


def test_with_environment_adds_replaces_and_removes_keeping_the_other_lights():
    a, b = env.environment_spec("a.exr"), env.environment_spec("b.exr", 90)
    assert env.with_environment((KEY, FILL), a) == (KEY, FILL, a)
    assert env.with_environment((KEY, a, FILL), b) == (KEY, b, FILL)
    assert env.with_environment((KEY, a, FILL), None) == (KEY, FILL)
    assert env.with_environment((KEY,), None) == (KEY,)
    assert env.environment_of((KEY, a, b)) == a and env.environment_of((KEY,)) is None


def test_intensity_is_the_spec_intensity_times_the_groups_factor():
    spec = env.environment_spec("a.exr")
    scale = env.scaled_groups(spec, {"key": 0.5}, 2.5)
    assert scale == {"key": 0.5, "env:R": 2.5, "env:G": 2.5, "env:B": 2.5}
    brighter = replace(spec, intensity=2.0)
    assert env.environment_intensity(brighter, env.scaled_groups(brighter, {}, 3.0)) == pytest.approx(3.0)
    dark = replace(spec, intensity=0.0)
    with pytest.raises(ValueError, match="own intensity is 0"):
        env.scaled_groups(dark, {}, 1.0)


def test_a_spectral_maps_groups_take_the_factor_and_another_map_keeps_the_intensity():
    spec = env.environment_spec("s.exr")
    spectral_groups = ("env:S0", "env:S1")
    scale = env.scaled_groups(spec, {"key": 0.5}, 2.0, spectral_groups)
    assert scale == {"key": 0.5, "env:S0": 2.0, "env:S1": 2.0}
    assert env.environment_intensity(spec, scale, spectral_groups) == 2.0
    assert env.environment_intensity(spec, scale) == 1.0  # the RGB names: not this map's groups
    rgb = env.moved_groups(scale, spectral_groups, spec.groups)
    assert rgb == {"key": 0.5, "env:R": 2.0, "env:G": 2.0, "env:B": 2.0}
    assert env.moved_groups({"key": 0.5}, spec.groups, spectral_groups) == {"key": 0.5}  # no factor set
    assert env.moved_groups(scale, (), spec.groups) == scale  # no environment before


def test_a_bad_map_fails_the_load_job_with_its_reason(tmp_path):
    square = tmp_path / "square.exr"
    from spectral.io.environment_maps import write_exr_rgb

    write_exr_rgb(square, np.ones((8, 8, 3), np.float32))
    with pytest.raises(ValueError, match="lat-long"):
        env.load_job(None, env.environment_spec(square))


def test_the_groups_factor_renders_as_the_spec_intensity_without_ray_casting():
    """Light samples, BRDF samples and their MIS weights do not depend on the scale: exact."""
    studio = env.bundled_environments()["studio"]
    p = Pipeline.from_file(DEMO.part, size=(48, 36), spp=2, material_map=dict(DEMO.part_materials),
                           sampling="mis")
    p.update(lights=(KEY, env.environment_spec(studio)))
    spec = env.environment_of(p.settings.lights.sources)
    assert p.uses_mis()
    p.render()
    before = dict(p.counters)
    p.update(group_scale=env.scaled_groups(spec, {}, 2.0))
    by_groups = p.render().XYZ
    assert p.counters["raycast"] == before["raycast"] and p.counters["shade"] == before["shade"]
    in_spec = p.derive(lights=(KEY, replace(spec, intensity=2.0)), group_scale={})
    np.testing.assert_allclose(by_groups, in_spec.render().XYZ, rtol=RELIGHT_RTOL, atol=1e-4)
