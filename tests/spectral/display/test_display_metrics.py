"""Display metrics: gamut volume, Pointer coverage, round trip, observer metamerism."""

from __future__ import annotations

import numpy as np
import pytest

from spectral import WAVELENGTHS
from spectral.display.metrics import (
    gamut_boundary_XYZ,
    gamut_volume_ratio,
    observer_metamerism,
    pointer_coverage,
    round_trip_delta_E,
)
from spectral.display.profile import DisplayProfile
from spectral.display.tone import ToneResponse

EXACT_MAX_DE = 0.01
LUT_MEAN_DE = 0.3
MATCH_DE = 1e-6


def test_volume_ratio_reference_is_one_and_orders_displays():
    assert gamut_volume_ratio("sRGB", "sRGB") == pytest.approx(1.0)
    p3, six = gamut_volume_ratio("P3"), gamut_volume_ratio("six-primary")
    assert 1.2 < p3 < six  # P3 ≈ 1.4–1.5 × sRGB in CIELAB; the six-primary design is wider still


def test_volume_scales_with_a_subgamut():
    """A display whose primaries are mixtures of sRGB's has a strictly smaller gamut."""
    s = DisplayProfile.load("sRGB")
    mix = np.array([[0.8, 0.1, 0.1], [0.1, 0.8, 0.1], [0.1, 0.1, 0.8]])
    inner = DisplayProfile(
        name="inner",
        wavelengths=WAVELENGTHS,
        primaries=mix @ s.primaries,
        black=s.black,
        tone=ToneResponse("sRGB"),
        wiring={"kind": "rgb"},
    )
    assert gamut_volume_ratio(inner, s) < 1.0


def test_boundary_samples_are_on_the_gamut_surface():
    from spectral.display.gamut import in_gamut

    p = DisplayProfile.load("six-primary")
    pts = gamut_boundary_XYZ(p, n=4)
    assert np.all(in_gamut(pts, p))
    centre = 0.5 * (p.black_XYZ() + p.white)  # inside: scaling about it moves the surface out
    assert not np.any(in_gamut(centre + 1.001 * (pts - centre), p))


def test_pointer_coverage_range_and_order():
    srgb, p3, six = (pointer_coverage(n) for n in ("sRGB", "P3", "six-primary"))
    assert 0.6 < srgb < p3 < six <= 1.0


@pytest.mark.parametrize("method", ["spectral", "matrix-switching"])
def test_round_trip_exact_methods(method):
    assert round_trip_delta_E("six-primary", method, n=300).max() < EXACT_MAX_DE


def test_round_trip_lut():
    assert round_trip_delta_E("six-primary", "lut", n=300, lut_size=17).mean() < LUT_MEAN_DE


def test_metamerism_spectral_beats_colorimetric_on_six_primary():
    res = observer_metamerism("six-primary", ["spectral", "matrix-switching"])
    assert res["in_gamut"].all()
    for m in ("spectral", "matrix-switching"):
        assert res[m]["CIE 1931 2°"].max() < MATCH_DE  # matched under the 2° observer
    for obs in ("CIE 1964 10°", "CIE 2015 10°"):
        assert res["spectral"][obs].mean() < 0.5 * res["matrix-switching"][obs].mean()


def test_metamerism_identical_for_three_primaries():
    res = observer_metamerism("sRGB", ["spectral", "matrix-switching"])
    for obs, dE in res["spectral"].items():
        assert np.allclose(dE, res["matrix-switching"][obs], atol=1e-6)
