"""Local-frame angle helpers and the Rusinkiewicz half/difference change of variables."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from spectral.brdf.angles import (
    angles_to_direction,
    angles_to_half_diff,
    direction_to_angles,
    fold_dphi,
    half_diff_to_angles,
    wrap_phi,
)

ANGLE_ATOL = 1e-9
theta = st.floats(0.0, 1.55)
phi = st.floats(-7.0, 13.0)


def test_reference_values():
    th, ph, td, pd = angles_to_half_diff(0.5, 0.3, 0.5, 0.3 + np.pi)   # mirror pair
    np.testing.assert_allclose([th, td], [0.0, 0.5], atol=ANGLE_ATOL)
    th, ph, td, pd = angles_to_half_diff(0.4, 1.0, 0.4, 1.0)           # same direction
    np.testing.assert_allclose([th, ph, td], [0.4, 1.0, 0.0], atol=ANGLE_ATOL)
    np.testing.assert_allclose(fold_dphi([0.1, 6.2, 3.0], [6.2, 0.1, 0.0]),
                               [2 * np.pi - 6.1, 2 * np.pi - 6.1, 3.0])
    assert wrap_phi(-1e-17) == 0.0 and wrap_phi(2 * np.pi) == 0.0


def test_broadcasting():
    out = angles_to_half_diff(np.zeros((3, 1)), 0.0, np.linspace(0, 1, 4), 1.0)
    assert all(a.shape == (3, 4) for a in out)
    assert angles_to_direction(np.zeros(5), 0.0).shape == (5, 3)


@settings(max_examples=200, deadline=None)
@given(ti=theta, pi=phi, to=theta, po=phi)
def test_half_diff_round_trip(ti, pi, to, po):
    hd = angles_to_half_diff(ti, pi, to, po)
    assert 0 <= hd[0] <= np.pi / 2 + 1e-12 and 0 <= hd[2] <= np.pi / 2 + 1e-12
    wi, wo = angles_to_direction(ti, pi), angles_to_direction(to, po)
    back = half_diff_to_angles(*hd)
    np.testing.assert_allclose(angles_to_direction(back[0], back[1]), wi, atol=1e-9)
    np.testing.assert_allclose(angles_to_direction(back[2], back[3]), wo, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(t=theta, p=phi)
def test_direction_round_trip(t, p):
    back = direction_to_angles(angles_to_direction(t, p))
    np.testing.assert_allclose(angles_to_direction(*back), angles_to_direction(t, p), atol=1e-12)
    assert 0 <= back[1] < 2 * np.pi
