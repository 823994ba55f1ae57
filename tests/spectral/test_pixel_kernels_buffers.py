"""Pooled outputs of the hit-pixel kernels: reuse never changes a held image or a result."""

import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spectral import colorimetry as C
from spectral.render import pixel_kernels as K
from spectral.render.pixel_buffers import BufferPool
from spectral.render.relight import relight

XYZ_RTOL = 1e-5  # float32 accumulation order differs from the numpy reference
SHAPE = (23, 31)
N = 8


def _bands(seed: int, groups=("key",)) -> dict:
    rng = np.random.default_rng(seed)
    return {g: rng.random(SHAPE + (N,), dtype=np.float32) for g in groups}


def _mats(seed: int, groups=("key",)) -> dict:
    rng = np.random.default_rng(seed + 100)
    return {g: rng.normal(size=(3, N)) * 20 for g in groups}


def _hit(seed: int) -> np.ndarray:
    return np.random.default_rng(seed + 200).random(SHAPE) < 0.5


def _reference(bands, mats, hit) -> np.ndarray:
    return np.ascontiguousarray(relight(bands, mats)) * hit[..., None]


def test_held_image_is_never_overwritten():
    hit, bands = _hit(0), _bands(0)
    first = K.relight_pixels(bands, _mats(0), hit)
    kept = first.copy()
    for seed in range(1, 6):  # more relights than the pool keeps per kind
        K.relight_pixels(bands, _mats(seed), hit)
    np.testing.assert_array_equal(first, kept)


def test_released_buffer_is_reused_and_its_result_is_fresh():
    hit, bands = _hit(1), _bands(1)
    index = K.hit_index(hit)
    before = K.POOL.stats["reused"]
    for seed in range(4):
        out = K.relight_pixels(bands, _mats(seed), hit, index)
        np.testing.assert_allclose(out, _reference(bands, _mats(seed), hit), rtol=XYZ_RTOL, atol=1e-3)
        del out
    assert K.POOL.stats["reused"] > before


def test_view_change_clears_pixels_that_were_hit_before():
    bands, mats = _bands(2), _mats(2)
    old_hit = np.ones(SHAPE, bool)
    K.relight_pixels(bands, mats, old_hit)  # result dropped: its buffer is free again
    new_hit = _hit(2)
    out = K.relight_pixels(bands, mats, new_hit)
    assert not out[~new_hit].any()
    rgb, oog = K.XYZ_to_sRGB8_pixels(np.full(SHAPE + (3,), 50.0, np.float32), old_hit)
    del rgb, oog
    rgb, oog = K.XYZ_to_sRGB8_pixels(out, new_hit)
    assert not rgb[~new_hit].any() and not oog[~new_hit].any()


def test_second_light_group_adds_to_a_reused_buffer():
    groups = ("key", "fill")
    hit, bands, mats = _hit(3), _bands(3, groups), _mats(3, groups)
    K.relight_pixels(bands, _mats(9, groups), hit)  # leaves another relight in the buffer
    out = K.relight_pixels(bands, mats, hit)
    np.testing.assert_allclose(out, _reference(bands, mats, hit), rtol=XYZ_RTOL, atol=1e-3)


def test_nonfinite_pixel_turns_black_in_a_reused_buffer():
    hit = np.ones((1, 2), bool)
    K.XYZ_to_sRGB8_pixels(np.full((1, 2, 3), 50.0, np.float32), hit)
    rgb, oog = K.XYZ_to_sRGB8_pixels(np.array([[[np.nan, 1, 1], [50, 50, 50]]], np.float32), hit)
    assert not rgb[0, 0].any() and oog[0, 0]
    np.testing.assert_array_equal(rgb, C.XYZ_to_sRGB8(np.array([[[0, 0, 0], [50, 50, 50]]], np.float32)))


def test_outputs_are_read_only():
    hit = _hit(4)
    out = K.relight_pixels(_bands(4), _mats(4), hit)
    rgb, oog = K.XYZ_to_sRGB8_pixels(out, hit)
    for a in (out, rgb, oog):
        with pytest.raises(ValueError):
            a[0, 0] = 1


def test_coverage_names_the_pixels_of_a_relit_image_only():
    hit = _hit(5)
    index = K.hit_index(hit)
    out = K.relight_pixels(_bands(5), _mats(5), hit, index)
    got_hit, got_index = K.coverage(out)
    assert got_hit is hit and got_index is index
    assert K.coverage(np.zeros(SHAPE + (3,), np.float32)) is None


def test_pool_keeps_at_most_per_key_buffers_and_key_kinds():
    pool = BufferPool(per_key=2, keys=2)
    index = np.arange(3)
    held = [pool.take((4, 3), np.float32, index) for _ in range(3)]
    assert len({id(a) for a in held}) == 3  # all in use: the third is not pooled
    assert len(pool._entries[((4, 3), np.dtype(np.float32).str)]) == 2
    pool.take((5,), np.uint8, index)
    pool.take((6,), np.uint8, index)
    assert len(pool._entries) == 2


def test_concurrent_takers_never_share_a_buffer():
    pool, index, got = BufferPool(), np.arange(10), []
    barrier = threading.Barrier(4)

    def take():
        barrier.wait()
        got.append(pool.take((10, 3), np.float32, index))

    threads = [threading.Thread(target=take) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len({id(a) for a in got}) == 4


@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3), st.booleans()), min_size=1, max_size=12))
@settings(max_examples=30, deadline=None)
def test_any_sequence_of_relights_matches_fresh_results(steps):
    """Invariant: whatever was held or dropped before, each relight equals the reference
    and every image still held is unchanged."""
    bands = _bands(6)
    held = []
    for hit_seed, mat_seed, keep in steps:
        hit, mats = _hit(hit_seed), _mats(mat_seed)
        out = K.relight_pixels(bands, mats, hit)
        rgb, oog = K.XYZ_to_sRGB8_pixels(out, hit)
        np.testing.assert_allclose(out, _reference(bands, mats, hit), rtol=XYZ_RTOL, atol=1e-3)
        assert not rgb[~hit].any() and not oog[~hit].any()
        if keep:
            held.append((out, out.copy(), rgb, rgb.copy()))
        for a, a0, b, b0 in held:
            np.testing.assert_array_equal(a, a0)
            np.testing.assert_array_equal(b, b0)
