"""The simulated six-primary display: what the calibration must cope with without being told."""

import numpy as np

from rig.sim.sim_display import SimDisplay
from spectral.core.colorimetry import spectra_to_XYZ

WL = np.arange(380.0, 781.0, 4.0)
LATE = 1e6  # s: warm


def _Y(d: SimDisplay, signals, t=LATE) -> float:
    d.show(signals)
    return float(spectra_to_XYZ(d.radiance(WL, t), WL)[1])


def test_channels_are_not_additive_white_is_darker_than_the_sum():
    d = SimDisplay(0)
    black = _Y(d, np.zeros(6))
    singles = sum(_Y(d, np.eye(6)[i]) - black for i in range(6))
    assert _Y(d, np.ones(6)) - black < singles * (1 - 0.5 * d.loss)


def test_tone_curves_are_not_one_power_law():
    d = SimDisplay(0)
    s = np.array([0.1, 0.3, 0.6, 0.9])
    lin = np.array([d.tone(np.full(6, x)) for x in s])          # (4, 6)
    slopes = np.diff(np.log(lin), axis=0) / np.diff(np.log(s))[:, None]
    assert np.all(slopes.max(axis=0) - slopes.min(axis=0) > 0.1)
    assert not np.allclose(d.gamma, d.gamma[0])


def test_crosstalk_a_driven_neighbour_changes_a_channel_s_light():
    d = SimDisplay(0)
    alone = d.tone(d.crosstalk @ np.array([0, 0, 0, 0, 0.5, 0]))[4]
    with_g1 = d.tone(d.crosstalk @ np.array([0, 0, 0.5, 0, 0.5, 0]))[4]  # G1, R1: projector A
    with_g2 = d.tone(d.crosstalk @ np.array([0, 0, 0, 0.5, 0.5, 0]))[4]  # G2: projector B
    assert with_g1 > alone * 1.005 and with_g2 == alone


def test_drift_warm_up_then_decay_bluest_fastest():
    d = SimDisplay(0)
    cold, warm = d.channel_factors(0.0), d.channel_factors(3 * 3600.0)
    assert np.all(warm > cold)
    d.age(1000)
    aged = d.channel_factors(3 * 3600.0)
    assert np.all(aged < warm) and np.argmin(aged) == 0


def test_signals_are_quantised_to_the_output_bits():
    d = SimDisplay(0, bits=8)
    d.show(np.full(6, 0.5001))
    np.testing.assert_allclose(d.signals * 255, np.round(d.signals * 255))
