"""Rig kinematics: forward/inverse round trips, reference poses, reachability limits."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from rig.kinematics import (
    AXES,
    RigGeometry,
    UnreachableError,
    angles_to_vectors,
    check_reachable,
    sample_to_stage_angles,
    stage_to_sample_angles,
)

ANGLE_TOL = 1e-9    # radians, float round-off through 3x3 rotations
VEC_TOL = 1e-9

theta = st.floats(0.0, np.radians(85.0))
phi = st.floats(0.0, 2 * np.pi)


def _directions(ti, pi_, to, po):
    return angles_to_vectors(ti, pi_), angles_to_vectors(to, po)


@settings(max_examples=200, deadline=None)
@given(theta, phi, theta, phi)
def test_inverse_then_forward_returns_the_requested_directions(ti, pi_, to, po):
    stage, ok = sample_to_stage_angles(ti, pi_, to, po)
    assume(bool(ok))
    wi, wo = _directions(ti, pi_, to, po)
    wi2, wo2 = _directions(*stage_to_sample_angles(stage))
    np.testing.assert_allclose(wi2, wi, atol=VEC_TOL)
    np.testing.assert_allclose(wo2, wo, atol=VEC_TOL)


@settings(max_examples=200, deadline=None)
@given(st.floats(10, 170), st.floats(-80, 80), st.floats(-80, 80), st.floats(-179, 179))
def test_forward_then_inverse_reproduces_the_arm_angle(arm, yaw, tilt, spin):
    stage = np.array([arm, yaw, tilt, spin])
    ti, pi_, to, po = stage_to_sample_angles(stage)
    assume(ti < np.radians(89) and to < np.radians(89))
    stage2, ok = sample_to_stage_angles(ti, pi_, to, po)
    assert ok
    assert stage2[0] == pytest.approx(arm, abs=1e-7)
    # the light/camera directions agree even where several stage vectors give them
    wi, wo = _directions(ti, pi_, to, po)
    wi2, wo2 = _directions(*stage_to_sample_angles(stage2))
    np.testing.assert_allclose(np.c_[wi2, wo2], np.c_[wi, wo], atol=VEC_TOL)


def test_zero_table_sees_the_camera_along_the_normal():
    ti, pi_, to, po = stage_to_sample_angles([30.0, 0.0, 0.0, 0.0])
    assert to == pytest.approx(0.0, abs=ANGLE_TOL)
    assert ti == pytest.approx(np.radians(30.0))
    assert pi_ == pytest.approx(0.0, abs=ANGLE_TOL)    # arm swings toward sample +x


def test_yaw_turns_the_view_away_from_the_normal():
    _, _, to, _ = stage_to_sample_angles({"arm": 40, "yaw": 25, "tilt": 0, "spin": 0})
    assert to == pytest.approx(np.radians(25.0))


def test_spin_rotates_both_azimuths_about_the_normal():
    base = np.array(stage_to_sample_angles([40.0, 20.0, 10.0, 0.0]))
    spun = np.array(stage_to_sample_angles([40.0, 20.0, 10.0, 30.0]))
    np.testing.assert_allclose(spun[[0, 2]], base[[0, 2]], atol=ANGLE_TOL)
    dphi = np.mod(base[[1, 3]] - spun[[1, 3]], 2 * np.pi)
    np.testing.assert_allclose(dphi, np.radians(30.0), atol=1e-9)


def test_inverse_broadcasts_over_leading_axes():
    ti = np.radians(np.array([[20.0], [40.0]]))
    stage, ok = sample_to_stage_angles(ti, 0.0, np.radians([0.0, 30.0, 60.0]), np.pi)
    assert stage.shape == (2, 3, 4) and ok.shape == (2, 3)
    assert ok.all()


def test_retroreflection_blocked_by_the_light_arm():
    stage, ok = sample_to_stage_angles(0.5, 1.0, 0.5, 1.0)
    assert not ok and np.isnan(stage).all()
    with pytest.raises(UnreachableError, match="light-camera angle 0.00°"):
        check_reachable(0.5, 1.0, 0.5, 1.0)


def test_separation_limit_is_the_light_camera_angle():
    geo = RigGeometry(min_separation_deg=15.0)
    # in-plane, same side: phase angle = |θi - θo|
    ti, to = np.radians([30.0, 30.0]), np.radians([16.0, 14.0])
    _, ok = sample_to_stage_angles(ti, 0.0, to, 0.0, geo)
    assert ok.tolist() == [False, True]   # 14° blocked, 16° clear


def test_travel_limits_reject_out_of_range_stages():
    narrow = RigGeometry(limits_deg={"arm": (10, 170), "yaw": (-5, 5), "tilt": (-5, 5),
                                     "spin": (-180, 180)})
    # viewing 40° off the normal needs yaw or tilt of at least 40°
    _, ok = sample_to_stage_angles(np.radians(10), 0, np.radians(40), np.pi, narrow)
    assert not ok
    assert check_reachable(np.radians(30), 0, 0, 0, narrow)[0] == pytest.approx(30.0)


def test_below_horizon_unreachable():
    _, ok = sample_to_stage_angles(np.radians(95), 0, 0.3, 0)
    assert not ok


def test_stage_mapping_must_name_every_axis():
    from rig.errors import RigError

    with pytest.raises(RigError, match="missing"):
        stage_to_sample_angles({"arm": 20})
    with pytest.raises(RigError, match=str(AXES[0])):
        stage_to_sample_angles([1.0, 2.0])
