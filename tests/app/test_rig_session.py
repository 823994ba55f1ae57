"""The Measurement tab's Qt-free parts: plan building, frame display, coverage, models."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.core import rig_session
from app.core.rig_state import MaterialListModel, PlanModel, Snapshot
from rig.config import RigConfig
from rig.errors import RigError
from rig.journal import Journal, Sample

N_BANDS = 16


def test_build_plan_follows_the_editor():
    model = PlanModel(step_deg=45.0, theta_min_deg=0.0, theta_max_deg=80.0, bands="1,9",
                      isotropic=True, hdr_start_s=0.02, hdr_factor=2.0, hdr_max_frames=5)
    plan, duration = rig_session.build_plan(model, RigConfig(), N_BANDS)
    assert plan.grid.kind == "isotropic3d"
    np.testing.assert_allclose(np.degrees(plan.grid.nodes["theta_i"]), [0.0, 45.0])
    assert plan.bands == (0, 8)
    assert (plan.hdr.start_s, plan.hdr.factor, plan.hdr.max_frames) == (0.02, 2.0, 5)
    assert plan.steps and duration.total_s > 0
    assert f"{plan.n_poses} poses × 2 bands" in rig_session.describe(plan, duration)


def test_build_plan_theta_range_and_reciprocity():
    base = dict(step_deg=60.0, theta_min_deg=0.0, theta_max_deg=60.0, bands="1",
                isotropic=False)
    plan, _ = rig_session.build_plan(PlanModel(**base), RigConfig(), N_BANDS)
    full, _ = rig_session.build_plan(PlanModel(**base, reciprocal=False), RigConfig(), N_BANDS)
    np.testing.assert_allclose(np.degrees(plan.grid.nodes["theta_o"]), [0.0, 60.0])
    assert plan.n_poses < full.n_poses


@pytest.mark.parametrize("values", [dict(step_deg=0.0), dict(theta_min_deg=50.0,
                                                             theta_max_deg=40.0),
                                    dict(theta_max_deg=90.0), dict(bands="17"),
                                    dict(bands="one")])
def test_build_plan_rejects_bad_values(values):
    with pytest.raises(RigError):
        rig_session.build_plan(PlanModel(**values), RigConfig(), N_BANDS)


def test_frame_to_rgb_stretches_and_marks_saturation():
    frame = np.array([[100, 200], [300, 4095]], np.uint16)
    rgb = rig_session.frame_to_rgb(frame, 4095)
    assert rgb.shape == (2, 2, 3) and rgb.dtype == np.uint8
    np.testing.assert_array_equal(rgb[0, 0], (0, 0, 0))
    grey = np.floor((200 - 100) * 255.0 / (4095 - 100))
    np.testing.assert_array_equal(rgb[0, 1], (grey, grey, grey))
    np.testing.assert_array_equal(rgb[1, 1], (255, 0, 0))
    plain = rig_session.frame_to_rgb(frame, 4095, overlay=False)
    np.testing.assert_array_equal(plain[1, 1], (255, 255, 255))
    flat = rig_session.frame_to_rgb(np.full((3, 4), 7, np.uint16), 4095)
    assert not flat.any()


def test_snapshot_counts_saturated_pixels():
    frame = np.array([[4095, 4094], [4095, 0]], np.uint16)
    assert Snapshot(frame, {}, 4095).n_saturated == 2


@pytest.mark.parametrize("seconds, text", [(59.4, "59 s"), (600.0, "10.0 min"),
                                           (3 * 3600.0, "3.00 h"), (float("nan"), "?")])
def test_format_duration(seconds, text):
    assert rig_session.format_duration(seconds) == text


def test_coverage_averages_bands_per_pose_and_skips_white(tmp_path):
    model = PlanModel(step_deg=45.0, bands="1,9")
    plan, _ = rig_session.build_plan(model, RigConfig(), N_BANDS)
    with Journal(tmp_path) as j:
        samples = [Sample(0, 0, -1, 99.0, 0, (0,), 0, 0.0),
                   Sample(1, 0, 2, 10.0, 0, (0,), 0, 1.0), Sample(1, 8, 2, 30.0, 0, (0,), 0, 1.0)]
        j.commit_step(0, -1, samples[:1], t_start=0, t_end=0, state={})
        j.commit_step(1, 2, samples[1:], t_start=0, t_end=1, state={})
        cov = rig_session.coverage(j, plan)
    np.testing.assert_array_equal(cov.measured, [2])
    np.testing.assert_allclose(cov.signal, [20.0])
    assert cov.planned.shape == (plan.n_poses, 4)


def test_session_refuses_control_when_not_connected():
    with pytest.raises(RigError, match="not connected"):
        rig_session.RigSession().status()
    with pytest.raises(RigError, match="mode"):
        rig_session.RigSession().connect(rig_session.ConnectSpec(mode="bluetooth"))


def test_material_list_adds_each_path_once():
    lib = MaterialListModel()
    seen = []
    lib.events.materials.connect(seen.append)
    lib.add("a.h5")
    lib.add("a.h5")
    lib.add("b.h5")
    assert lib.materials == ("a.h5", "b.h5") and len(seen) == 2


def test_new_run_refuses_a_directory_holding_a_run(tmp_path):
    from app.core.rig_state import ConnectSpec

    session = rig_session.RigSession()
    session.connect(ConnectSpec(acceleration=0.0, sensor_shape=(8, 8), timeout_s=0.2))
    try:
        plan, _ = rig_session.build_plan(PlanModel(bands="1"), session.config, N_BANDS)
        with Journal(tmp_path) as j:                   # a run with one measured step
            j.bind(plan=plan.to_dict())
            j.commit_step(0, 0, [], t_start=0.0, t_end=1.0, state={})
        with pytest.raises(RigError, match="already holds a run"):
            session.start_run(plan, tmp_path, on_progress=lambda *report: None)
        assert session.runner is None
    finally:
        session.disconnect()


def test_new_run_replaces_a_run_that_stopped_before_its_first_step(tmp_path):
    from app.core.rig_state import ConnectSpec

    session = rig_session.RigSession()
    session.connect(ConnectSpec(acceleration=0.0, sensor_shape=(8, 8), timeout_s=0.2))
    try:
        plan, _ = rig_session.build_plan(PlanModel(bands="1"), session.config, N_BANDS)
        Journal(tmp_path).close()                      # killed before the binding
        session.start_run(plan, tmp_path, on_progress=lambda *report: None)
        session.runner.join()
        assert session.runner.state == "done"
        session.release_run()
        with Journal(tmp_path) as j:
            assert j.meta("plan") == json.loads(json.dumps(plan.to_dict()))
    finally:
        session.disconnect()


def test_build_plan_with_a_mirror_symmetry_measures_fewer_poses_and_verifies():
    base = dict(step_deg=30.0, theta_max_deg=60.0, bands="1", isotropic=False)
    full, _ = rig_session.build_plan(PlanModel(**base), RigConfig(), N_BANDS)
    ortho, duration = rig_session.build_plan(PlanModel(**base, symmetry="orthotropic"),
                                             RigConfig(), N_BANDS)
    assert ortho.symmetry == "orthotropic" and len(ortho.checks) > 0
    assert ortho.n_poses < full.n_poses / 2
    assert "orthotropic" in rig_session.describe(ortho, duration)
    # the isotropic grid has no azimuth: the choice is kept for later but not applied
    iso, _ = rig_session.build_plan(PlanModel(**{**base, "isotropic": True},
                                              symmetry="orthotropic"), RigConfig(), N_BANDS)
    assert iso.symmetry == "none"
