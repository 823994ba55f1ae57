"""Soft proof and signal outputs."""

from __future__ import annotations

import numpy as np
import pytest

from spectral import SpectralError
from spectral.core.colorimetry import XYZ_to_sRGB8
from spectral.display.methods import XYZ_to_display_signals
from spectral.display.output import split_dual_rgb, write_dual_rgb_pngs, write_signals_tiff
from spectral.display.profile import DisplayProfile
from spectral.display.softproof import signals_to_spectra, signals_to_XYZ, softproof_sRGB8
from spectral.io.images import read_rgb16_png, read_signals_tiff

SIX = DisplayProfile.load("six-primary")


def test_signals_to_XYZ_matches_integrated_spectra():
    s = np.random.default_rng(0).random((4, 5, 6))
    assert np.allclose(signals_to_XYZ(s, SIX), SIX.spectra_to_XYZ(signals_to_spectra(s, SIX)))
    assert np.allclose(signals_to_XYZ(np.ones(6), SIX), SIX.white)


def test_softproof_of_srgb_colours_equals_direct_conversion():
    XYZ = np.array([[20.0, 21.0, 22.0], [20.62, 10.63, 0.965], [5.0, 4.0, 3.0]])  # in both gamuts
    s, mask = XYZ_to_display_signals(XYZ, SIX, "spectral", return_mask=True)
    assert not mask.any()
    proof = softproof_sRGB8(s, SIX)
    assert proof.dtype == np.uint8
    assert np.abs(proof.astype(int) - XYZ_to_sRGB8(XYZ).astype(int)).max() <= 1


def test_wrong_signal_count():
    with pytest.raises(SpectralError, match=r"\(\.\.\., 6\)"):
        signals_to_XYZ(np.ones((2, 3)), SIX)


def test_tiff_and_dual_pngs_round_trip(tmp_path):
    s = np.random.default_rng(1).random((3, 4, 6))
    back = read_signals_tiff(write_signals_tiff(tmp_path / "s.tiff", s))
    assert np.allclose(back, s, atol=0.5 / 65535 + 1e-12)
    pa, pb = write_dual_rgb_pngs(tmp_path / "a.png", tmp_path / "b.png", s, SIX)
    a, b = read_rgb16_png(pa) / 65535.0, read_rgb16_png(pb) / 65535.0
    m = SIX.wiring["map"]
    assert np.allclose(a, s[..., m[0]], atol=1e-5) and np.allclose(b, s[..., m[1]], atol=1e-5)


def test_dual_split_needs_dual_wiring():
    with pytest.raises(SpectralError, match="not 'dual-rgb'"):
        split_dual_rgb(np.ones(3), DisplayProfile.load("sRGB"))
