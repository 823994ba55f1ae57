"""--spectral-groups: the EXR's light-group bands relight to the render's own spectral channels,
and relighting them outside equals the pipeline's relight (a new factor, a new illuminant)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import spectral
from app.cli import main
from app.core.pipeline import Pipeline
from app.core.settings import RenderSettings
from spectral.io.images import read_spectral_exr, read_spectral_exr_groups, write_spectral_exr

SIZE = (64, 48)
#: float32 rounding of a float64 sum (the file holds float32 bands, the relight sums in float64)
RELIGHT_RTOL = 2 * np.finfo(np.float32).eps

#: the two-group settings of docs/formats.md ("Light groups in a settings file")
TWO_GROUPS = {
    "format": "spectracad-settings", "version": 3,
    "lights": {"sources": [
        {"kind": "directional", "vector": [-0.4, 0.5, -0.77], "intensity": 1.0, "group": "key"},
        {"kind": "directional", "vector": [0.5, -0.3, -0.8], "intensity": 0.7, "group": "rim:A"}],
        "group_scale": {"rim:A": 0.5}},
    "spectral": {"illuminant": "D65", "group_illuminants": {"rim:A": "A"}, "exposure": 1.0},
}


def assert_float32_close(got, want):
    np.testing.assert_allclose(got, want, rtol=RELIGHT_RTOL, atol=RELIGHT_RTOL * np.abs(want).max())


@pytest.fixture(scope="module")
def settings_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("settings") / "two_groups.json"
    path.write_text(json.dumps(TWO_GROUPS))
    return path


@pytest.fixture(scope="module")
def pipe(demo_path, settings_file):
    s = RenderSettings.from_json(settings_file).with_(part=demo_path, width=SIZE[0], height=SIZE[1])
    p = Pipeline.from_settings(s)
    p.render()
    return p


def _relit(pipe, tmp_path):
    path = write_spectral_exr(tmp_path / "g.exr", pipe.spectral_image(), pipe.wavelengths,
                              groups=pipe.spectral_groups())
    return read_spectral_exr_groups(path), read_spectral_exr(path)[0]


def test_relighting_the_stored_bands_reproduces_the_spectral_channels(pipe, tmp_path):
    sg, v = _relit(pipe, tmp_path)
    assert [g.name for g in sg.groups] == ["key", "rim:A"]
    for g in sg.groups:
        np.testing.assert_array_equal(g.bands, pipe.band_images()[g.name])
        assert (g.factor, g.illuminant) == (pipe.group_factor(g.name), pipe.illuminant_of(g.name))
    np.testing.assert_array_equal(sg.G, pipe.G())
    assert sg.exposure == pipe.settings.exposure and v.any()
    assert_float32_close(sg.spectral_radiance(), v)


def test_an_outside_relight_equals_the_pipelines_relight(pipe, tmp_path):
    sg, _ = _relit(pipe, tmp_path)
    key, rim = sg.groups
    d65 = spectral.illuminant("D65", sg.wavelengths)
    changed = dataclasses.replace(sg, groups=(dataclasses.replace(key, factor=0.25),
                                              dataclasses.replace(rim, illuminant="D65", spd=d65)))
    p = pipe.derive(group_scale={"key": 0.25, "rim:A": 0.5}, group_illuminants={"rim:A": "D65"})
    assert_float32_close(changed.spectral_radiance(), p.spectral_image())
    assert p.counters["raycast"] == 0 and p.counters["shade"] == 0  # a relight of the same bands


def test_cli_writes_the_groups(demo_path, settings_file, tmp_path):
    exr, js = tmp_path / "s.exr", tmp_path / "r.json"
    code = main(["render", demo_path, "--settings", str(settings_file), "--width", str(SIZE[0]),
                 "--height", str(SIZE[1]), "--out", str(tmp_path / "x.png"), "--json", str(js),
                 "--spectral-out", str(exr), "--spectral-groups"])
    assert code == 0
    assert json.loads(js.read_text())["written"]["spectral_groups"] == ["key", "rim:A"]
    sg = read_spectral_exr_groups(exr)
    assert [(g.illuminant, g.factor) for g in sg.groups] == [("D65", 1.0), ("A", 0.5)]
    assert_float32_close(sg.spectral_radiance(), read_spectral_exr(exr)[0])


def test_spectral_groups_without_spectral_out_is_a_one_line_error(demo_path, tmp_path, capsys):
    code = main(["render", demo_path, "--width", "16", "--height", "12",
                 "--out", str(tmp_path / "x.png"), "--spectral-groups"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--spectral-out" in err
