"""``spectracad import-brdf`` and ``spectracad info``."""

import json

import pytest

from app.cli import main
from tests.conftest import DATA

BRDF = DATA / "brdf"


def test_import_then_info(tmp_path, capsys):
    out = tmp_path / "cardboard.h5"
    assert main(["import-brdf", str(BRDF / "cardboard_rgb.bsdf"), "--out", str(out),
                 "--grid-step", "15"]) == 0
    assert out.is_file()
    capsys.readouterr()
    assert main(["info", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["grid"]["kind"] == "isotropic3d" and s["bands"]["n"] == 16
    assert s["provenance"]["source_file"] == "cardboard_rgb.bsdf"
    assert all(0 < a < 1 for a in s["albedo_normal_incidence"])
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "isotropic3d" in text and "albedo" in text and "source_sha256" in text


def test_import_defaults_to_the_adaptive_grid_and_info_shows_it(tmp_path, capsys):
    out = tmp_path / "satin.h5"
    assert main(["import-brdf", str(BRDF / "satin_rosaline_rgb.bsdf"), "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["info", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["format_version"] == "1.1" and s["grid"]["kind"] == "halfdiff3d"
    assert s["grid"]["rule"].startswith("adaptive:") and "lobe HWHM" in s["grid"]["rule"]
    assert main(["info", str(out)]) == 0
    assert "halfdiff3d" in capsys.readouterr().out


def test_import_with_a_band_model_file(tmp_path, capsys):
    from spectral import BandModel

    BandModel.gaussian_set(5).to_json(tmp_path / "b5.json")
    out = tmp_path / "m.h5"
    assert main(["import-brdf", str(BRDF / "test_reflection_scalar_theta_2_phi_3.mbsdf"),
                 "--out", str(out), "--bands", str(tmp_path / "b5.json")]) == 0
    capsys.readouterr()
    assert main(["info", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["bands"]["n"] == 5


@pytest.mark.parametrize("argv", [
    ["import-brdf", str(BRDF / "test_file_format_error.mbsdf"), "--out", "x.h5"],
    ["import-brdf", str(BRDF / "NOTICE_missing.bsdf"), "--out", "x.h5"],
    ["info", str(BRDF / "carpaint_red.mbsdf")],
])
def test_bad_files_give_one_clean_line(tmp_path, capsys, argv, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")
