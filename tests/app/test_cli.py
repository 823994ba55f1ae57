"""The command line: every real part renders, every broken file gives one clean line."""

import json

import numpy as np
import pytest
from PIL import Image

from app.cli import main
from app.core.settings import RenderSettings
from tests.conftest import DATA

CAD_FILES = sorted(p for p in (DATA / "cad").iterdir() if p.suffix.lower() in
                   {".step", ".stp", ".igs", ".iges", ".brep"})
BROKEN = sorted((DATA / "cad_broken").iterdir())


def _render(tmp_path, part, *extra):
    out, js = tmp_path / "x.png", tmp_path / "x.json"
    code = main(["render", str(part), "--out", str(out), "--json", str(js),
                 "--width", "96", "--height", "72", *extra])
    return code, out, js


@pytest.mark.parametrize("part", CAD_FILES, ids=lambda p: p.name)
def test_every_cad_file_renders_a_visible_part(tmp_path, part):
    code, out, js = _render(tmp_path, part)
    assert code == 0
    img = np.asarray(Image.open(out))
    lit = img.reshape(-1, 3)[img.reshape(-1, 3).any(axis=1)]
    assert len(lit) > 50, "the part covers some pixels"
    assert np.unique(lit, axis=0).shape[0] > 10, "not all one colour"
    report = json.loads(js.read_text())
    assert report["triangles"] > 0 and report["rays"] > 0
    assert {"load", "raycast", "shade", "relight"} <= set(report["timings_ms"])


@pytest.mark.parametrize("part", BROKEN, ids=lambda p: p.name)
def test_broken_files_fail_cleanly_or_warn(tmp_path, part, capsys):
    code, out, _ = _render(tmp_path, part)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if code == 0:
        assert "warning:" in err and out.exists()
    else:
        assert code == 2
        lines = [line for line in err.splitlines() if line.startswith("error:")]
        assert len(lines) == 1 and part.name in lines[0]


def test_illuminants_give_different_images(tmp_path, demo_path):
    images = {}
    for illum in ("D65", "A", "FL11"):
        code, out, _ = _render(tmp_path, demo_path, "--illuminant", illum)
        assert code == 0
        images[illum] = np.asarray(Image.open(out)).astype(int)
    assert np.abs(images["D65"] - images["A"]).mean() > 2
    assert np.abs(images["A"] - images["FL11"]).mean() > 1


def test_lambert_geometry_check(tmp_path, demo_path):
    code, out, _ = _render(tmp_path, demo_path, "--shading", "lambert")
    assert code == 0 and np.asarray(Image.open(out)).std() > 5


def test_script_needs_allow_scripts(tmp_path, capsys):
    import resources

    script = resources.path("demo", "demo_part.py")
    code, _, _ = _render(tmp_path, script)
    assert code == 2 and "--allow-scripts" in capsys.readouterr().err
    code, out, _ = _render(tmp_path, script, "--allow-scripts")
    assert code == 0 and out.exists()


def test_bad_option_values_are_one_line_errors(tmp_path, demo_path, capsys):
    code, _, _ = _render(tmp_path, demo_path, "--illuminant", "not-a-light")
    assert code == 2 and "Traceback" not in capsys.readouterr().err
    code, _, _ = _render(tmp_path, demo_path, "--camera", "1,2,3")
    assert code == 2 and "10 comma-separated" in capsys.readouterr().err


def test_every_subcommand_has_help(capsys):
    from app.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name in sub.choices:
        with pytest.raises(SystemExit) as exc:
            main([name, "--help"])
        assert exc.value.code == 0
    assert "render" in sub.choices and "demo" in sub.choices


def test_a_material_map_naming_a_missing_part_is_refused(tmp_path, demo_path, capsys):
    from app.core.pipeline import Pipeline

    part = Pipeline.from_settings(RenderSettings(part=str(demo_path))).scene.part_names[0]
    code, out, _ = _render(tmp_path, demo_path, "--material-map", f"{part}x=metal")
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert f"scene.material_map.{part}x: no part of that name" in err and f"did you mean {part!r}" in err
