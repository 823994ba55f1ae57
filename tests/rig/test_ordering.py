"""Ordering: the block-major (hybrid) layout, its cost and when the planner picks it."""

import itertools

import numpy as np
import pytest

from rig.ordering import (
    CostModel,
    _block_cost,
    _block_layout,
    _block_lower_bound,
    _fast_cost,
    _serpentine_blocks,
    estimate_duration,
    order_plan,
    serpentine,
)
from rig.plan import Step, build_plan, make_grid

BANDS = (1, 8, 14)           # far apart on the wheel: a filter change costs 1.3-2 s
COST_ATOL_S = 1e-6


def _patch_plan(step_deg, bands=BANDS, white_every=40):
    """A small dense patch of directions (θ 30°.., φ near 0° and 180°), fine steps."""
    theta = 30.0 + step_deg * np.arange(4)
    phi = step_deg * np.arange(3)
    grid = make_grid(None, theta_nodes_deg=theta, phi_nodes_deg=np.r_[phi, 180.0 + phi])
    return build_plan(grid, bands, white_every=white_every)


def _blocks(plan, prio=(3, 0, 2, 1), bin_deg=2.0):
    poses = serpentine(plan.stages, prio, bin_deg)
    return poses, list(_serpentine_blocks(plan.stages, prio, bin_deg, poses))


@pytest.mark.parametrize("level", [0, 1, 2])
def test_block_layout_takes_every_pose_and_band_once_and_costs_what_it_says(level):
    plan = _patch_plan(2.0, white_every=7)
    poses, blocks = _blocks(plan)
    seq, step_bands = _block_layout(plan, poses, blocks[level])
    steps = [Step(int(p), b) for p, b in zip(seq, step_bands, strict=True)]
    taken = sorted((s.pose, b) for s in steps if not s.is_white for b in s.bands)
    assert taken == sorted(itertools.product(range(plan.n_poses), plan.bands))
    assert steps[0].is_white and steps[-1].is_white
    assert not any(a.is_white and b.is_white for a, b in itertools.pairwise(steps))
    d = estimate_duration(plan, CostModel(), steps)
    assert _block_cost(plan, CostModel(), poses, blocks[level]) == pytest.approx(
        d.move_s + d.filter_s + d.dark_s, abs=COST_ATOL_S)


def test_block_layout_changes_filter_once_per_band_and_block():
    plan = _patch_plan(2.0, white_every=10**6)
    poses, blocks = _blocks(plan)
    seq, step_bands = _block_layout(plan, poses, blocks[0])
    band_seq = [b for bands in step_bands for b in bands]
    changes = sum(a != b for a, b in itertools.pairwise(band_seq))
    n_blocks = len(np.unique(blocks[0]))
    # (bands - 1) per block; the white steps at both ends add (bands - 1) each
    assert changes == (len(BANDS) - 1) * (n_blocks + 2)


def test_lower_bound_never_exceeds_the_block_cost():
    plan = _patch_plan(2.0)
    cost = CostModel()
    for prio in itertools.permutations(range(4)):
        poses, blocks = _blocks(plan, prio)
        hops = cost.move_time(plan.stages[poses[:-1]], plan.stages[poses[1:]])
        for b in blocks:
            assert _block_lower_bound(plan, cost, hops, b) <= _block_cost(plan, cost, poses, b)


def test_planner_picks_blocks_when_moves_are_cheaper_than_filter_changes():
    plan = _patch_plan(2.0)         # 2° moves (~0.45 s) against 1.3-2 s filter changes
    cost = CostModel()
    ordered = order_plan(plan, cost)
    assert ordered.order == "block-major"
    got = estimate_duration(ordered, cost)
    poses = serpentine(plan.stages, (0, 1, 2, 3), 2.0)
    for layout in ("pose-major", "band-major"):
        assert got.move_s + got.filter_s + got.dark_s < _fast_cost(plan, cost, poses, layout)


def test_planner_keeps_all_filters_per_pose_on_the_seed_grid():
    """At 20° a move (>= 2 s) costs more than a one-slot filter change (0.4 s)."""
    plan = build_plan(make_grid(45.0), tuple(range(16)))
    assert order_plan(plan).order == "pose-major"
