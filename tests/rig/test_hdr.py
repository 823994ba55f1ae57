"""HDR merge and auto-bracketing on synthetic frames of known radiance."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig.errors import RigError
from rig.hdr import SaturatedError, auto_bracket, ladder, merge_hdr, roi_mean

FS = 4095
EXPOSURES = np.array([0.001, 0.004, 0.016, 0.064])
EXACT = 1e-9            # relative, noise-free frames
NOISY = 0.02            # relative, shot + read noise over a 4-frame bracket


def _frames(rate, exposures, dark=100.0, rng=None, gain=1.0, read=2.0):
    """Raw 12-bit frames of a rate image (DN/s) plus a dark level."""
    mean = rate[None] * exposures[:, None, None] + dark
    if rng is None:
        raw = mean
    else:
        raw = rng.poisson(np.maximum(mean - dark, 0) * gain) / gain + dark \
            + rng.normal(0, read, mean.shape)
    return np.clip(np.round(raw), 0, FS).astype(np.uint16)


def test_noise_free_bracket_recovers_rates_over_a_wide_range():
    rate = np.geomspace(1e3, 3e6, 40).reshape(4, 10)     # 3500:1 dynamic range
    frames = _frames(rate, EXPOSURES, rng=None)
    res = merge_hdr(frames, EXPOSURES, darks=np.full(4, 100.0))
    # quantisation to integers limits the exactness to 0.5 DN of the longest valid frame
    valid_t = np.array([EXPOSURES[r * EXPOSURES + 100 < FS].max()
                        for r in rate.ravel()]).reshape(rate.shape)
    np.testing.assert_allclose(res.rate, rate, atol=0, rtol=0.6 / (rate * valid_t).min())
    assert not res.saturated.any()


def test_noisy_bracket_within_shot_noise():
    rng = np.random.default_rng(3)
    rate = np.full((64, 64), 5e4)
    frames = _frames(rate, EXPOSURES, rng=rng)
    darks = _frames(np.zeros((64, 64)), EXPOSURES, rng=rng)
    res = merge_hdr(frames, EXPOSURES, darks)
    assert roi_mean(res.rate) == pytest.approx(5e4, rel=NOISY / 10)
    assert np.std(res.rate) / 5e4 < NOISY


def test_all_saturated_pixels_are_nan_and_flagged():
    frames = np.full((3, 2, 2), FS, np.uint16)
    res = merge_hdr(frames, EXPOSURES[:3])
    assert np.isnan(res.rate).all() and res.saturated.all() and (res.n_valid == 0).all()
    assert np.isnan(roi_mean(res.rate))


def test_all_dark_frames_give_zero_rate():
    frames = np.full((4, 3, 3), 100, np.uint16)
    res = merge_hdr(frames, EXPOSURES, darks=np.full((4, 3, 3), 100.0))
    np.testing.assert_array_equal(res.rate, 0.0)
    assert not res.saturated.any()


def test_saturated_frames_get_no_weight():
    rate = np.array([[1e6]])
    frames = _frames(rate, EXPOSURES, dark=0.0)          # the long frames clip
    res = merge_hdr(frames, EXPOSURES)
    assert res.n_valid[0, 0] == 2
    assert res.rate[0, 0] == pytest.approx(1e6, rel=1e-3)


@settings(max_examples=50, deadline=None)
@given(st.floats(1e2, 1e6), st.floats(0.0, 300.0))
def test_merge_is_exact_on_unquantised_frames(rate, dark):
    raw = rate * EXPOSURES + dark
    ok = raw < FS
    if not ok.any():
        return
    res = merge_hdr(raw[:, None], EXPOSURES, np.full(4, dark))
    assert res.rate[0] == pytest.approx(rate, rel=EXACT)


def test_merge_broadcasts_over_image_axes():
    res = merge_hdr(np.ones((2, 3, 4, 5)), [1.0, 2.0])
    assert res.rate.shape == (3, 4, 5)


def test_bad_input():
    with pytest.raises(RigError, match="one exposure per frame"):
        merge_hdr(np.zeros((3, 2)), [1.0, 2.0])
    with pytest.raises(RigError, match="> 0"):
        merge_hdr(np.zeros((2, 2)), [1.0, 0.0])


def _scene(rate_roi):
    def acquire(k):
        return np.clip(np.round(rate_roi * ladder(k, 0.01, 4.0)), 0, FS)
    return acquire


def test_bracket_shortens_until_nothing_saturates_then_stops():
    b = auto_bracket(_scene(np.array([1e5, 1e6])), 0, k_min=-4, k_max=3)
    first_clean = min(k for k, f in zip(b.indices, b.frames, strict=True) if f.max() < FS)
    assert first_clean == min(b.indices)
    assert 0 in b.indices


def test_bracket_lengthens_dim_scenes_up_to_the_ladder_end():
    b = auto_bracket(_scene(np.array([10.0])), 0, k_min=-2, k_max=2)
    assert b.indices == (0, 1, 2)


def test_bracket_fails_cleanly_when_the_shortest_exposure_saturates():
    with pytest.raises(SaturatedError, match="shortest exposure"):
        auto_bracket(_scene(np.array([1e9])), 0, k_min=-1, k_max=2)
    with pytest.raises(SaturatedError, match="not settled"):
        auto_bracket(_scene(np.array([1e9])), 0, k_min=-10, k_max=2, max_frames=2)


def test_roi_snr_of_a_shot_noise_limited_frame():
    from rig.hdr import roi_snr

    frame, dark = np.full((10, 10), 110.0), np.full((10, 10), 10.0)
    # 100 DN x 1 e/DN = 100 e per pixel, no read noise: per-pixel SNR 10, 100 pixels -> 100
    assert roi_snr(frame, dark, gain=1.0, read_noise_dn=0.0) == pytest.approx(100.0)
    assert roi_snr(dark, frame) == 0.0


def test_an_snr_criterion_ends_the_lengthening_early():
    acquire = _scene(np.array([10.0]))
    full = auto_bracket(acquire, 0, k_min=-2, k_max=3)
    early = auto_bracket(acquire, 0, k_min=-2, k_max=3, enough=lambda k, f: k >= 1)
    assert full.indices == (0, 1, 2, 3) and early.indices == (0, 1)
