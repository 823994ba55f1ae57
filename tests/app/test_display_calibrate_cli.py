"""`spectracad display-calibrate` on the simulated six-primary display and PR-655."""

import json

from app.cli import main
from spectral.display.profile import DisplayProfile

#: few fit patches keep the run short; the issue's target still holds at this count
PATCHES = "40"


def test_simulated_calibration_writes_profile_report_and_refits_after_drift(tmp_path, capsys):
    out = tmp_path / "six.json"
    assert main(["display-calibrate", "--simulate", "--patches", PATCHES, "--out", str(out),
                 "--drift-hours", "3000", "--refit", "--seed", "2"]) == 0
    text = capsys.readouterr().out
    report = json.loads((tmp_path / "six.json.report.json").read_text())
    v, d = report["verification"], report["drift"]
    assert v["n"] == 30 and v["dE00_mean"] <= 1.0
    assert d["recalibrate"] and d["dE00_mean"] > v["dE00_mean"]
    assert report["refit"]["verification"]["dE00_mean"] <= 1.0
    assert "after 3000 h" in text and "refit:" in text
    assert DisplayProfile.load(out).channel_names == ("B1", "B2", "G1", "G2", "R1", "R2")


def test_bad_requests_are_refused_in_one_line(tmp_path, capsys):
    assert main(["display-calibrate", "--port", "/dev/ttyUSB0"]) == 2
    assert "Display ▸ Calibrate" in capsys.readouterr().err
    assert main(["display-calibrate", "--simulate", "--patches", "5"]) == 2
    assert "--patches: need at least 14, got 5" in capsys.readouterr().err
    missing = tmp_path / "no" / "six.json"
    assert main(["display-calibrate", "--simulate", "--out", str(missing)]) == 2
    assert "does not exist" in capsys.readouterr().err
