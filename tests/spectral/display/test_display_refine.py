"""Refinement of a ramp fit: primary scales from mixtures, smoothed tone LUTs."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spectral.core.errors import SpectralError
from spectral.display.profile import DisplayProfile
from spectral.display.refine import primary_scales, smooth_tone
from spectral.display.tone import ToneResponse

SCALE_TOL = 1e-9


def _scaled(p: DisplayProfile, scales) -> DisplayProfile:
    return DisplayProfile(name="scaled", wavelengths=p.wavelengths,
                          primaries=p.primaries * np.asarray(scales)[:, None], black=p.black,
                          tone=p.tone, wiring=p.wiring)


def test_scales_of_an_exactly_scaled_display_are_recovered():
    p = DisplayProfile.load("six-primary")
    truth = np.array([0.97, 1.02, 0.99, 1.01, 0.95, 1.03])
    real = _scaled(p, truth)
    s = np.random.default_rng(0).random((12, 6))
    # the real display's light, on the ramp profile's XYZ scale
    XYZ = p.spectra_to_XYZ(real.black + real.tone.to_linear(s) @ real.primaries)
    np.testing.assert_allclose(primary_scales(p, s, XYZ), truth, rtol=SCALE_TOL)


def test_an_additive_display_keeps_unit_scales():
    p = DisplayProfile.load("six-primary")
    s = np.random.default_rng(1).random((8, 6))
    XYZ = p.black_XYZ() + p.tone.to_linear(s) @ p.primaries_XYZ()
    np.testing.assert_allclose(primary_scales(p, s, XYZ), 1.0, rtol=SCALE_TOL)


def test_bad_shapes_are_refused():
    p = DisplayProfile.load("six-primary")
    with pytest.raises(SpectralError, match=r"signals \(K, 6\)"):
        primary_scales(p, np.ones((4, 3)), np.ones((4, 3)))


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=3, max_size=9))
def test_smoothed_lut_is_monotone_and_keeps_the_measured_points(values):
    drive = np.linspace(0.0, 1.0, len(values) + 2)
    lin = np.concatenate([[0.0], np.sort(values), [1.0]])
    lin = np.maximum.accumulate(lin)
    tone = ToneResponse("lut", drive=drive, linear=np.tile(lin, (2, 1)))
    fine = smooth_tone(tone)
    assert np.all(np.diff(fine.linear, axis=1) >= 0)
    np.testing.assert_allclose(fine.to_linear(np.tile(drive[:, None], 2))[:, 0], lin, atol=1e-9)


def test_a_gamma_tone_is_left_alone():
    g = ToneResponse.gamma_all(2.2, 3)
    assert smooth_tone(g) is g
