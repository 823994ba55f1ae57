"""Plans: grid reductions (pole, reciprocity, isotropy), ordering, duration, scene-driven masks."""

import numpy as np
import pytest

from rig.errors import RigError
from rig.kinematics import RigGeometry, angles_to_vectors, stage_to_sample_angles
from rig.ordering import CostModel, estimate_duration, naive_steps, order_plan, serpentine
from rig.plan import (
    Plan,
    angle_histogram,
    build_plan,
    dilate_cells,
    make_grid,
    scene_cell_mask,
)

BANDS3 = (0, 5, 10)


def _n_directions(n_theta, n_phi):
    return 1 + (n_theta - 1) * n_phi        # the pole counts once


def test_full_grid_measures_each_direction_pair_once():
    grid = make_grid(45.0)                  # theta 0, 45; phi 0..315 (8)
    plan = build_plan(grid, BANDS3, reciprocal=False)
    n_dir = _n_directions(2, 8)
    # every ordered pair except wi == wo (blocked by the light arm)
    assert plan.n_poses == n_dir * n_dir - n_dir


def test_reciprocity_halves_the_pairs():
    grid = make_grid(45.0)
    n_dir = _n_directions(2, 8)
    plan = build_plan(grid, BANDS3, reciprocal=True)
    assert plan.n_poses == (n_dir * n_dir - n_dir) // 2


def test_isotropic_grid_is_far_smaller_and_shares_mirror_poses():
    grid = make_grid(45.0, isotropic=True)  # theta 0, 45; dphi 0, 45, ..., 180
    plan = build_plan(grid, BANDS3, reciprocal=False)
    # (0,0,*) blocked; (0,45,*) and (45,0,*): 1 each; (45,45,dphi): dphi=0 blocked, 4 others
    assert plan.n_poses == 1 + 1 + 4
    assert (plan.cell_pose[0, 0] == -1).all()


def test_every_cell_pose_reproduces_the_cell_geometry():
    grid = make_grid(45.0)
    plan = build_plan(grid, BANDS3, reciprocal=True)
    ti, pi_, to, po = grid.cell_angles()
    hit = plan.cell_pose >= 0
    wi, wo = angles_to_vectors(ti[hit], pi_[hit]), angles_to_vectors(to[hit], po[hit])
    pw = np.stack(stage_to_sample_angles(plan.stages[plan.cell_pose[hit]]), -1)
    pwi, pwo = angles_to_vectors(pw[:, 0], pw[:, 1]), angles_to_vectors(pw[:, 2], pw[:, 3])
    same = np.all(np.isclose(pwi, wi, atol=1e-9) & np.isclose(pwo, wo, atol=1e-9), axis=1)
    swapped = np.all(np.isclose(pwi, wo, atol=1e-9) & np.isclose(pwo, wi, atol=1e-9), axis=1)
    assert np.all(same | swapped)
    # the foreshortening factor corrects swapped cells to the cell's own cos θi
    expected = np.cos(ti[hit]) / np.cos(pw[:, 0])
    np.testing.assert_allclose(plan.cell_factor[hit], expected, rtol=1e-12)


def test_plan_round_trips_through_its_dict():
    plan = order_plan(build_plan(make_grid(45.0), BANDS3))
    back = Plan.from_dict(plan.to_dict())
    assert back.steps == plan.steps and back.order == plan.order
    np.testing.assert_array_equal(back.cell_pose, plan.cell_pose)
    np.testing.assert_allclose(back.stages, plan.stages)


def test_ordered_plan_covers_every_pose_band_once_and_is_not_slower():
    plan = build_plan(make_grid(30.0), BANDS3)
    ordered = order_plan(plan)
    taken = [(s.pose, b) for s in ordered.steps if not s.is_white for b in s.bands]
    assert sorted(taken) == sorted((p, b) for p in range(plan.n_poses) for b in BANDS3)
    assert ordered.steps[0].is_white and ordered.steps[-1].is_white
    naive = estimate_duration(plan, steps=naive_steps(plan)).total_s
    assert estimate_duration(ordered).total_s < naive


def test_slow_filters_favour_band_major_and_slow_stages_pose_major():
    plan = build_plan(make_grid(45.0), BANDS3)
    axes = ("arm", "yaw", "tilt", "spin")
    slow_filter = CostModel(filter_base_s=30.0)
    assert order_plan(plan, slow_filter).order == "band-major"
    slow_stage = CostModel(pulses_per_degree=dict.fromkeys(axes, 1e4), filter_base_s=0.0,
                           filter_per_slot_s=0.0)
    assert order_plan(plan, slow_stage).order == "pose-major"


def test_serpentine_reverses_inner_axis_between_outer_bins():
    stages = np.array([[0, 0, 0, 0], [0, 0, 0, 10], [10, 0, 0, 0], [10, 0, 0, 10]], float)
    order = serpentine(stages, (0, 1, 2, 3), bin_deg=10.0)
    assert order.tolist() == [0, 1, 3, 2]


def test_cost_model_matches_the_simulators_timing_model():
    from rig.timing import TimingModel

    timing = TimingModel()
    cost = CostModel.from_timing(timing)
    for delta in (0.01, 0.3, 5.0, 90.0):
        expected = timing.move_time(delta) - timing.stage_settle_s
        got = cost.move_time(np.zeros(4), [delta, 0, 0, 0]) - cost.settle_s \
            - cost.commands_per_move * cost.command_s
        assert got == pytest.approx(expected, rel=1e-12)
    for a, b in ((1, 2), (1, 16), (3, 11)):
        assert cost.filter_time(a, b) == pytest.approx(timing.filter_time(a, b))


def test_estimate_counts_frames_and_moves():
    plan = build_plan(make_grid(45.0), (0,))
    cost = CostModel()
    steps = naive_steps(plan)
    d = estimate_duration(plan, cost, steps)
    frames = len(steps) * plan.hdr.expected_frames       # one band; white steps included
    assert d.exposure_s == pytest.approx(frames * float(cost.frame_time(plan.hdr.start_s)))
    assert d.filter_s == 0.0 and d.move_s > 0.0


def test_scene_histogram_marks_the_interpolation_corners():
    grid = make_grid(45.0, isotropic=True)
    counts = angle_histogram(grid, np.radians([20.0]), 0.0, np.radians([45.0]), np.radians([10.0]))
    marked = np.argwhere(counts > 0).tolist()
    assert marked == [[0, 1, 0], [0, 1, 1], [1, 1, 0], [1, 1, 1]]


def test_scene_mask_ignores_misses_and_grows_by_margin():
    grid = make_grid(30.0)
    ti = np.radians([[20.0, 70.0]])
    hit = np.array([[True, False]])
    mask0 = scene_cell_mask(grid, ti, 0.1, 0.2, 3.0, hit, margin=0)
    mask1 = scene_cell_mask(grid, ti, 0.1, 0.2, 3.0, hit, margin=1)
    assert mask0.sum() == 16 and mask1.sum() > mask0.sum() and np.all(mask1[mask0])
    assert not mask0[2:].any()              # the missed pixel (θi 70°) did not count


def test_dilation_wraps_phi_but_not_theta():
    grid = make_grid(90.0 / 2, theta_max_deg=45.0)   # theta 0, 45; phi 0..315
    mask = np.zeros(grid.shape, bool)
    mask[0, 0, 0, 0] = True
    grown = dilate_cells(mask, grid, 1)
    assert grown[0, 7, 0, 7] and grown[1, 1, 1, 1]
    assert grown.sum() == 2 * 3 * 2 * 3


def test_scene_plan_is_smaller_than_the_full_plan():
    grid = make_grid(30.0)
    rng = np.random.default_rng(1)
    ti, to = rng.uniform(0.3, 0.6, 200), rng.uniform(0.0, 0.4, 200)
    mask = scene_cell_mask(grid, ti, rng.uniform(0, 1, 200), to, rng.uniform(0, 1, 200))
    full, scene = build_plan(grid, BANDS3), build_plan(grid, BANDS3, cell_mask=mask)
    assert 0 < scene.n_poses < full.n_poses
    assert np.all(scene.cell_pose[~mask & (full.cell_pose < 0)] == -1)


def test_bad_inputs_raise_with_what_was_expected():
    with pytest.raises(RigError, match=r"\[0, 90\)"):
        make_grid(theta_nodes_deg=[0, 95], phi_nodes_deg=[0])
    with pytest.raises(RigError, match="cell_mask has 3 cells"):
        build_plan(make_grid(45.0), BANDS3, cell_mask=np.ones(3, bool))
    # white reference unreachable if the rig cannot separate light and camera by 45°
    narrow = RigGeometry(min_separation_deg=60.0)
    assert build_plan(make_grid(45.0), BANDS3, geometry=narrow).n_poses > 0
