"""Display calibration on the simulated bench: the real PR-655 driver through a pty."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig.display_calibration import (
    MIN_PATCHES,
    N_TEST,
    RECALIBRATE_DE00,
    DisplayCalibrationError,
    Stopped,
    calibrate,
    calibration_patches,
    delta_E_figures,
    measure_patches,
    verification_targets,
)
from rig.simulate_display import CHANNELS, WIRING, SimDisplayBench

#: the issue's target for the simulated display (mean ΔE00 on the held-out colours)
TARGET_DE00 = 1.0
PATCHES = 60
#: the profile file keeps spectra to 10 decimals (W sr⁻¹ m⁻² nm⁻¹)
SAVED_ATOL = 1e-10
#: ΔE of a colour shown exactly as intended (solver and float rounding)
EXACT_DE00 = 1e-4


@pytest.fixture(scope="module")
def calibrated():
    with SimDisplayBench(seed=1) as bench:
        meter = bench.connect()
        cal = calibrate(bench.screen, meter, n_patches=PATCHES, seed=1, wiring=WIRING,
                        channel_names=CHANNELS)
        yield bench, meter, cal


def test_fit_recovers_the_simulated_display_on_held_out_colours(calibrated):
    _, _, cal = calibrated
    v = cal.report["verification"]
    assert v["n"] == N_TEST and len(v["dE00"]) == N_TEST
    assert v["dE00_mean"] <= TARGET_DE00, v
    assert v["dE00_max"] == pytest.approx(max(v["dE00"]), abs=1e-4)


def test_test_colours_are_not_fit_patches(calibrated):
    _, _, cal = calibrated
    fit = {p.signals for p in calibration_patches(PATCHES, seed=1)}
    assert not fit & {p.signals for p in cal.test_patches}


def test_profile_round_trips_through_the_profile_format(calibrated, tmp_path):
    from spectral.display.profile import DisplayProfile

    _, _, cal = calibrated
    back = DisplayProfile.load(cal.profile.save(tmp_path / "cal.json"))
    np.testing.assert_allclose(back.primaries, cal.profile.primaries, atol=SAVED_ATOL)
    assert back.tone.kind == "lut" and back.wiring == WIRING and back.channel_names == CHANNELS


def test_recheck_after_drift_reports_a_larger_error_and_advises_calibrating(calibrated):
    bench, meter, cal = calibrated
    fresh = cal.recheck(bench.screen, meter)
    bench.age(3000)
    drifted = cal.recheck(bench.screen, meter)
    assert drifted["dE00_mean"] > fresh["dE00_mean"] + 0.3
    assert drifted["white_dE00"] > fresh["white_dE00"] and drifted["white_luminance_change_pct"] < 0
    assert drifted["recalibrate"] and drifted["dE00_mean_increase"] > 0
    assert not fresh["recalibrate"] and fresh["dE00_mean"] <= RECALIBRATE_DE00


def test_stop_keeps_the_patches_measured_so_far(calibrated):
    bench, meter, _ = calibrated
    asked = []
    patches = calibration_patches(MIN_PATCHES)
    with pytest.raises(Stopped, match="after 2 of") as info:
        measure_patches(patches, bench.screen, meter,
                        should_stop=lambda: asked.append(1) or len(asked) > 2)
    kept = info.value.partial
    assert kept.patches == patches[:2] and kept.spectra.shape == (2, len(kept.wavelengths))
    assert np.all(kept.spectra.sum(axis=1) > 0)


def test_refit_after_drift_brings_the_error_back_down(calibrated):
    bench, meter, cal = calibrated
    bench.age(3000)
    assert cal.recheck(bench.screen, meter)["recalibrate"]
    again = cal.refit(bench.screen, meter)
    assert again.options == cal.options
    assert again.report["verification"]["dE00_mean"] <= TARGET_DE00


def test_patch_sequence_has_black_white_ramps_and_mixtures():
    patches = calibration_patches(40, seed=0)
    kinds = [p.kind for p in patches]
    assert len(patches) == 40 and kinds.count("black") == 1 and kinds.count("white") == 1
    assert {p.channel for p in patches if p.kind == "ramp"} == set(range(6))
    assert kinds.count("mix") >= 1
    with pytest.raises(DisplayCalibrationError, match=f"at least {MIN_PATCHES}"):
        calibration_patches(MIN_PATCHES - 1)


@settings(max_examples=40, deadline=None)
@given(st.integers(MIN_PATCHES, 400), st.integers(0, 2**16))
def test_any_patch_count_gives_that_many_patches_with_full_drive_ramps(n, seed):
    patches = calibration_patches(n, seed=seed)
    s = np.array([p.signals for p in patches])
    assert len(patches) == n and s.min() >= 0.0 and s.max() <= 1.0
    kinds = [p.kind for p in patches]
    assert kinds.count("black") == kinds.count("white") == 1
    for ch in range(6):   # the profile fit needs every channel at full drive
        assert any(p.kind == "ramp" and p.channel == ch and p.signals[ch] == 1.0 for p in patches)


def test_colours_displayed_as_the_profile_predicts_score_zero():
    from spectral.display.methods import XYZ_to_display_signals
    from spectral.display.profile import DisplayProfile

    p = DisplayProfile.load("six-primary")
    intended = verification_targets(p, N_TEST, seed=4)
    s = XYZ_to_display_signals(intended, p, "spectral", out_of_gamut="clip")
    spectra = p.black + p.tone.to_linear(s) @ p.primaries       # the additive model, exactly
    f = delta_E_figures(p, intended, spectra)
    assert f["n"] == N_TEST and f["dE00_max"] < EXACT_DE00 and f["dEab_max"] < EXACT_DE00
