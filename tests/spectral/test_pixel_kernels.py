"""Compiled hit-pixel kernels equal the reference relight and sRGB conversion."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spectral import colorimetry as C
from spectral.render import pixel_kernels as K
from spectral.render.relight import relight

XYZ_RTOL = 1e-5  # float32 accumulation order differs


@pytest.fixture
def scene():
    rng = np.random.default_rng(3)
    h, w, n = 37, 53, 16
    hit = rng.random((h, w)) < 0.4
    bands = {"key": rng.random((h, w, n), dtype=np.float32),
             "fill": rng.random((h, w, n), dtype=np.float32)}
    mats = {"key": rng.normal(size=(3, n)) * 10, "fill": rng.normal(size=(3, n))}
    return hit, bands, mats


def test_relight_pixels_equals_reference_on_hits_and_zero_elsewhere(scene):
    hit, bands, mats = scene
    ref = np.ascontiguousarray(relight(bands, mats))
    out = K.relight_pixels(bands, mats, hit)
    np.testing.assert_allclose(out[hit], ref[hit], rtol=XYZ_RTOL, atol=1e-4)
    assert not out[~hit].any()
    np.testing.assert_array_equal(out, K.relight_pixels(bands, mats, hit, K.hit_index(hit)))


@given(st.lists(st.tuples(st.floats(-20, 150), st.floats(-5, 150), st.floats(-20, 160)),
                min_size=1, max_size=64))
@settings(max_examples=100, deadline=None)
def test_srgb8_pixels_equals_reference_policy(xyz):
    XYZ = np.array(xyz, np.float32).reshape(1, -1, 3)
    hit = np.ones(XYZ.shape[:2], bool)
    ref = C.XYZ_to_sRGB8(XYZ)
    _, ref_oog = C.XYZ_to_RGB_display(XYZ)
    out, oog = K.XYZ_to_sRGB8_pixels(XYZ, hit)
    assert np.abs(out.astype(int) - ref.astype(int)).max() <= 1  # float32 rounding at .5
    np.testing.assert_array_equal(oog, ref_oog)


def test_nonfinite_colours_are_black_and_flagged_in_both_paths():
    XYZ = np.array([[[np.nan, 1, 1], [np.inf, 0, 0], [20, 30, 40]]], np.float32)
    hit = np.ones(XYZ.shape[:2], bool)
    out, oog = K.XYZ_to_sRGB8_pixels(XYZ, hit)
    ref = C.XYZ_to_sRGB8(XYZ)
    _, ref_oog = C.XYZ_to_RGB_display(XYZ)
    np.testing.assert_array_equal(out, ref)
    assert not out[0, :2].any() and oog[0, :2].all() and ref_oog[0, :2].all()


@pytest.mark.parametrize("space", ["sRGB", "Display P3"])
def test_srgb8_pixels_leave_background_black(scene, space):
    hit = scene[0]
    XYZ = np.full(hit.shape + (3,), 50.0, np.float32)
    out, oog = K.XYZ_to_sRGB8_pixels(XYZ, hit, space)
    assert not out[~hit].any() and not oog[~hit].any()
    assert np.all(out[hit] > 0)


def test_relight_hits_are_the_image_rows_of_the_hit_pixels(scene):
    hit, bands, mats = scene
    index = K.hit_index(hit)
    rows = K.relight_hits(bands, mats, hit, index)
    assert rows.shape == (hit.sum(), 3)
    np.testing.assert_array_equal(rows, K.relight_pixels(bands, mats, hit, index)[hit])
    rgb_rows, oog_rows = K.XYZ_hits_to_sRGB8(rows, hit, "sRGB", index)
    rgb, oog = K.XYZ_to_sRGB8_pixels(K.scatter(rows, hit, index), hit)
    np.testing.assert_array_equal(rgb_rows, rgb)
    np.testing.assert_array_equal(oog_rows, oog)


def test_a_second_light_group_adds_to_the_first(scene):
    hit, bands, mats = scene
    both = K.relight_hits(bands, mats, hit)
    key = K.relight_hits({"key": bands["key"]}, {"key": mats["key"]}, hit)
    fill = K.relight_hits({"fill": bands["fill"]}, {"fill": mats["fill"]}, hit)
    np.testing.assert_allclose(both, key + fill, rtol=XYZ_RTOL, atol=1e-4)


@given(st.lists(st.integers(0, 3), min_size=2, max_size=8))
@settings(max_examples=25, deadline=None)
def test_results_stay_as_returned_whatever_is_computed_later(seeds):
    """No output is reused: every result held equals a fresh computation of its inputs."""
    rng = np.random.default_rng(0)
    hit = rng.random((9, 11)) < 0.5
    bands = {"key": rng.random((9, 11, 4), dtype=np.float32)}
    held = []
    for s in seeds:
        M = {"key": np.random.default_rng(s).normal(size=(3, 4))}
        rows = K.relight_hits(bands, M, hit)
        held.append((M, rows, *K.XYZ_hits_to_sRGB8(rows, hit)))
    for M, rows, rgb, oog in held:
        np.testing.assert_array_equal(rows, K.relight_hits(bands, M, hit))
        fresh_rgb, fresh_oog = K.XYZ_hits_to_sRGB8(rows, hit)
        np.testing.assert_array_equal(rgb, fresh_rgb)
        np.testing.assert_array_equal(oog, fresh_oog)


def test_project_hits_equals_numpy_reference(scene):
    hit, bands, _ = scene
    rng = np.random.default_rng(4)
    B = {g: rng.normal(size=(16, 9)) for g in bands}
    index = K.hit_index(hit)
    ref = sum(b.reshape(-1, 16)[index].astype(float) @ B[g] for g, b in bands.items())
    np.testing.assert_allclose(K.project_hits(bands, B, hit, index), ref, rtol=1e-12, atol=1e-12)
