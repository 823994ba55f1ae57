"""Display output through the pipeline and the render command (issue 4 §4)."""

import numpy as np
import tifffile

from app.cli import main
from spectral.display import DisplayProfile, signals_to_XYZ
from spectral.io.images import read_rgb16_png

SOFTPROOF_XYZ_TOL = 1e-3  # signals go through float32


def test_six_primary_signals_reproduce_the_frame_XYZ(pipeline):
    pipeline.set_display("six-primary", "spectral")
    frame = pipeline.render()
    assert frame.signals.shape == frame.hit.shape + (6,)
    assert np.all((frame.signals >= 0) & (frame.signals <= 1))
    assert not frame.signals[~frame.hit].any(), "background gets zero drive"
    profile = DisplayProfile.load("six-primary")
    ok = frame.hit & ~frame.gamut_mask
    back = signals_to_XYZ(frame.signals[ok].astype(float), profile)
    np.testing.assert_allclose(back, frame.XYZ[ok], rtol=SOFTPROOF_XYZ_TOL, atol=SOFTPROOF_XYZ_TOL)


def test_display_switch_is_display_only(pipeline):
    pipeline.render()
    before = dict(pipeline.counters)
    for method in ("matrix-switching", "lut"):
        pipeline.set_display("six-primary", method)
        assert pipeline.render().signals.shape[-1] == 6
    assert pipeline.counters["relight"] == before["relight"]
    assert pipeline.counters["raycast"] == before["raycast"]
    assert pipeline.counters["display"] == before["display"] + 2


def test_render_writes_signals_tiff_and_dual_pngs(tmp_path, demo_path):
    sig = tmp_path / "s.tiff"
    code = main(["render", demo_path, "--width", "80", "--height", "60", "--display", "six-primary",
                 "--display-method", "lut", "--signals-out", str(sig), "--out", str(tmp_path / "p.png")])
    assert code == 0
    s = tifffile.imread(sig)
    assert s.shape == (60, 80, 6) and s.dtype == np.uint16 and s.max() > 0
    a, b = read_rgb16_png(tmp_path / "s_A.png"), read_rgb16_png(tmp_path / "s_B.png")
    assert a.shape == b.shape == (60, 80, 3)
    np.testing.assert_array_equal(np.concatenate([a, b], axis=-1).astype(bool).any(-1), s.any(-1))


def test_signals_out_needs_a_six_primary_display(tmp_path, demo_path, capsys):
    code = main(["render", demo_path, "--width", "40", "--height", "30",
                 "--signals-out", str(tmp_path / "s.tiff"), "--out", str(tmp_path / "p.png")])
    assert code == 2 and "six-primary" in capsys.readouterr().err
