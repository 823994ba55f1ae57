"""Preview colours taken from a rendered frame (app.core.preview_colors)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from app.core.preview_colors import MIN_PIXELS, part_preview_colors
from spectral.core.colorimetry import decode_sRGB


@settings(max_examples=40, deadline=None)
@given(st.tuples(*[st.integers(0, 255)] * 3), st.integers(MIN_PIXELS, 300))
def test_a_part_of_one_colour_previews_in_that_colour(rgb, n):
    srgb = np.zeros((1, 400, 3), np.uint8)
    srgb[0, :n] = rgb
    ids = np.full((1, 400), -1)
    ids[0, :n] = 0
    got = part_preview_colors(srgb, ids, ["a"])["a"]
    assert np.allclose(np.array(got) * 255, rgb, atol=0.51)


def test_the_brightest_third_sets_the_colour_and_small_parts_are_left_out():
    # part 0: 60 shadowed pixels (dark red) and 30 lit ones (bright red); part 1: too few pixels
    srgb = np.zeros((1, 100, 3), np.uint8)
    srgb[0, :60] = (60, 10, 10)
    srgb[0, 60:90] = (230, 40, 40)
    srgb[0, 90:95] = (0, 0, 255)
    ids = np.full((1, 100), -1)
    ids[0, :90], ids[0, 90:95] = 0, 1
    got = part_preview_colors(srgb, ids, ["lit", "tiny"])
    assert set(got) == {"lit"}
    assert np.allclose(np.array(got["lit"]) * 255, (230, 40, 40), atol=0.51)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(*[st.integers(0, 255)] * 3), min_size=MIN_PIXELS * 3, max_size=120))
def test_the_preview_colour_is_no_darker_than_the_parts_mean(pixels):
    srgb = np.array(pixels, np.uint8)[None]
    ids = np.zeros(srgb.shape[:2], int)
    got = np.array(part_preview_colors(srgb, ids, ["p"])["p"])
    weights = np.array([0.2126, 0.7152, 0.0722])
    lum = lambda v: decode_sRGB(v) @ weights  # noqa: E731
    assert lum(got) >= lum(srgb[0] / 255.0).mean() - 1e-9
