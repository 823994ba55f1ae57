"""``spectracad display-info``: figures and output of the display profile summary."""

from __future__ import annotations

import json

from app.cli import main


def test_display_info_prints_metrics_and_writes_json(tmp_path, capsys):
    out = tmp_path / "info.json"
    assert main(["display-info", "six-primary", "--samples", "50", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "gamut volume (CIELAB) vs sRGB" in text and "Pointer" in text and "CIE 1964 10°" in text
    fig = json.loads(out.read_text())
    assert fig["gamut_volume_vs_sRGB"] > 1.5 and fig["pointer_coverage"] > 0.9
    m = fig["methods"]
    assert set(m) == {"spectral", "matrix-switching", "lut"}
    assert (m["spectral"]["metamerism_dE00_mean"]["CIE 1964 10°"]
            < m["matrix-switching"]["metamerism_dE00_mean"]["CIE 1964 10°"])


def test_display_info_unknown_profile_is_a_user_error(capsys):
    assert main(["display-info", "no-such-display"]) == 2
    assert "unknown display profile" in capsys.readouterr().err
