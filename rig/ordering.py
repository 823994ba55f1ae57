"""Ordering of plan steps to minimise acquisition time, and the duration estimate.

The cost model (:class:`CostModel`) prices a sequence of steps: stage moves (trapezoidal
profile per axis, axes moving together, so a move lasts as long as its slowest axis, plus
settling and the ``Q:`` position check), filter changes (the wheel turns the short way
round), exposures plus read-out, dark frames (one per distinct exposure, refreshed at each
white-reference step) and the white-reference steps themselves.

Pose orders tried: nested serpentines with every axis priority (slowest axis outermost is
among them; the outer axes are binned at the grid step), and a greedy nearest neighbour in
move time for plans up to :data:`GREEDY_MAX` poses. Band orders tried: all filters per pose
(alternating up/down so consecutive poses share a filter), all poses per filter
(serpentine over the poses, reversed every pass) and the hybrid between them, all poses of
a block per filter, block by block, the blocks being the serpentine's outer bins at each
nesting level (one filter change per band and block; it wins when a move between
neighbouring poses is shorter than a filter change, i.e. on fine grids). The cheapest
combination wins.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from rig.kinematics import AXES, sample_to_stage_angles
from rig.plan import Plan, Step

GREEDY_MAX = 6000
ORDERS = ("pose-major", "band-major", "block-major")


@dataclass(frozen=True)
class CostModel:
    """Timings of the rig, vectorised for planning: the same numbers and speed profile as
    :class:`rig.timing.TimingModel` (build one with :meth:`from_timing`).

    Stage moves: Sigma Koki trapezoid (start speed, linear ramp over ``accel_s`` to
    ``speed_pps``), all axes at once (a move lasts as long as its longest axis), then
    settling and ``commands_per_move`` exchanges (set-up, go, busy poll, ``Q:`` check).
    """

    pulses_per_degree: dict = field(default_factory=lambda: dict.fromkeys(AXES, 400.0))
    start_pps: float = 500.0
    speed_pps: float = 4000.0
    accel_s: float = 0.2
    settle_s: float = 0.05
    command_s: float = 0.005
    commands_per_move: int = 4
    filter_base_s: float = 0.25
    filter_per_slot_s: float = 0.15
    n_filter_slots: int = 16
    readout_s: float = 0.112
    frame_overhead_s: float = 0.01

    @classmethod
    def from_timing(cls, timing, pulses_per_degree: dict | None = None, **overrides) -> CostModel:
        """Cost model with the numbers of a ``TimingModel`` (duck-typed: its attributes)."""
        ppd = pulses_per_degree or dict.fromkeys(AXES, float(timing.pulses_per_degree))
        return cls(pulses_per_degree=dict(ppd), start_pps=timing.stage_start_pps,
                   speed_pps=timing.stage_speed_pps, accel_s=timing.stage_accel_s,
                   settle_s=timing.stage_settle_s, command_s=timing.command_s,
                   filter_base_s=timing.filter_base_s, filter_per_slot_s=timing.filter_per_slot_s,
                   n_filter_slots=timing.filter_slots, readout_s=timing.readout_s, **overrides)

    def move_time(self, from_deg: np.ndarray, to_deg: np.ndarray) -> np.ndarray:
        """Duration (...) of simultaneous moves between stage vectors (..., 4)."""
        ppd = np.array([self.pulses_per_degree[a] for a in AXES])
        d = np.abs(np.asarray(to_deg, float) - np.asarray(from_deg, float)) * ppd
        s, f, r = self.start_pps, max(self.speed_pps, self.start_pps), self.accel_s
        ramp = 0.5 * (s + f) * r                       # pulses covered while accelerating
        if r <= 0 or f == s:
            t = d / f
        else:
            a = (f - s) / r
            t_half = (-s + np.sqrt(s * s + a * d)) / a   # s t + a t²/2 = d/2
            t = np.where(d >= 2 * ramp, 2 * r + (d - 2 * ramp) / f, 2 * t_half)
        moving = np.any(d >= 0.5, axis=-1)             # under half a pulse: no move
        overhead = self.settle_s + self.commands_per_move * self.command_s
        return np.where(moving, t.max(axis=-1) + overhead, 0.0)

    def filter_time(self, from_band, to_band) -> np.ndarray:
        d = np.abs(np.asarray(to_band) - np.asarray(from_band)) % self.n_filter_slots
        d = np.minimum(d, self.n_filter_slots - d)
        return np.where(d > 0, self.filter_base_s + self.filter_per_slot_s * d, 0.0)

    def frame_time(self, exposure_s) -> np.ndarray:
        return np.asarray(exposure_s) + self.readout_s + self.frame_overhead_s


def as_cost(timing) -> CostModel:
    """A :class:`CostModel` from None (defaults), a CostModel, or a ``TimingModel``."""
    if timing is None:
        return CostModel()
    return timing if isinstance(timing, CostModel) else CostModel.from_timing(timing)


@dataclass(frozen=True)
class Duration:
    """Estimated duration of a plan, seconds, by component."""

    move_s: float
    filter_s: float
    exposure_s: float
    dark_s: float

    @property
    def total_s(self) -> float:
        return self.move_s + self.filter_s + self.exposure_s + self.dark_s

    def __str__(self) -> str:
        return (f"{self.total_s / 3600:.2f} h (moves {self.move_s / 3600:.2f} h, filters "
                f"{self.filter_s / 3600:.2f} h, exposures {self.exposure_s / 3600:.2f} h, "
                f"darks {self.dark_s / 3600:.2f} h)")


def white_stage(plan: Plan) -> np.ndarray:
    """Stage vector (4,) of the white-reference geometry (theta_i, 0, theta_o, π)."""
    ti, to = plan.white_angles
    stage, ok = sample_to_stage_angles(ti, 0.0, to, np.pi)
    if not ok:
        raise ValueError(f"white reference geometry {np.degrees([ti, to])}° unreachable")
    return stage


def step_stages(plan: Plan, steps) -> np.ndarray:
    """Stage vectors (S, 4) of a step sequence (white steps at :func:`white_stage`)."""
    poses = np.array([s.pose for s in steps])
    out = np.empty((len(poses), 4))
    out[poses >= 0] = plan.stages[poses[poses >= 0]]
    out[poses < 0] = white_stage(plan)
    return out


def estimate_duration(plan: Plan, cost=None, steps=None, *, frames_per_band=None,
                      exposure_s=None, dark_per_frame: bool = False) -> Duration:
    """Estimated duration of ``plan`` (its ordered steps, or the naive order if unordered).

    Parameters
    ----------
    cost : CostModel, a ``TimingModel``, or None (defaults)
    frames_per_band, exposure_s : HDR profile: frames per band and mean exposure (s), each
        a number or a mapping band -> number (e.g. measured on a coarse pilot run);
        default ``plan.hdr.expected_frames`` frames at ``plan.hdr.start_s``
    dark_per_frame : a dark frame after every frame (the seed's habit) instead of one per
        distinct exposure, refreshed at every white step
    """
    cost = as_cost(cost)
    steps = list(steps or plan.steps or naive_steps(plan))
    stages = step_stages(plan, steps)
    move = float(cost.move_time(stages[:-1], stages[1:]).sum())
    band_seq = np.array([b for s in steps for b in s.bands])
    filt = float(cost.filter_time(band_seq[:-1], band_seq[1:]).sum())
    frames = _per_band(frames_per_band, plan.hdr.expected_frames, band_seq)
    exposure_each = _per_band(exposure_s, plan.hdr.start_s, band_seq)
    exposure = float(np.sum(frames * cost.frame_time(exposure_each)))
    if dark_per_frame:
        dark = exposure
    else:
        dark = sum(1 for s in steps if s.is_white) * _dark_time(plan, cost)
    return Duration(move, filt, exposure, dark)


def _per_band(value, default: float, band_seq: np.ndarray) -> np.ndarray:
    if value is None:
        return np.full(band_seq.shape, float(default))
    if isinstance(value, dict):
        return np.array([float(value[int(b)]) for b in band_seq])
    return np.full(band_seq.shape, float(value))


def naive_steps(plan: Plan) -> list[Step]:
    """The seed's order: grid order, filters 1..N at every pose, the same white schedule."""
    bands = tuple(plan.bands)
    return [Step(int(p), bands) for p in _insert_white(np.arange(plan.n_poses), plan.white_every)]


def serpentine(stages: np.ndarray, priority, bin_deg: float) -> np.ndarray:
    """Pose indices in nested serpentine order: ``priority[0]`` outermost (binned at
    ``bin_deg``), each inner axis reversing direction whenever an outer bin changes."""
    keys = [np.round(stages[:, a] / bin_deg).astype(int) for a in priority[:-1]]
    keys.append(stages[:, priority[-1]])
    order = np.lexsort(keys[::-1])
    return _snake(order, keys, 0, False)


def _snake(idx: np.ndarray, keys, level: int, reverse: bool) -> np.ndarray:
    """Forward boustrophedon of ``idx`` from ``level`` down; ``reverse`` mirrors it exactly."""
    if level == len(keys) - 1 or idx.size <= 1:
        out = idx[np.argsort(keys[level][idx], kind="stable")]
    else:
        vals = keys[level][idx]
        out = np.concatenate([_snake(idx[vals == g], keys, level + 1, bool(j % 2))
                              for j, g in enumerate(np.unique(vals))])
    return out[::-1] if reverse else out


def greedy(stages: np.ndarray, cost: CostModel, start: np.ndarray) -> np.ndarray:
    """Nearest neighbour in move time from ``start`` (O(P²), for modest plans)."""
    left = np.ones(len(stages), bool)
    order = np.empty(len(stages), int)
    here = start
    for k in range(len(stages)):
        t = cost.move_time(here, stages)
        t[~left] = np.inf
        j = int(np.argmin(t))
        order[k], left[j], here = j, False, stages[j]
    return order


def _pose_orders(plan: Plan, cost: CostModel, bin_deg: float) -> list[np.ndarray]:
    orders = [np.arange(plan.n_poses)]
    orders += [serpentine(plan.stages, prio, bin_deg) for prio in itertools.permutations(range(4))]
    if plan.n_poses <= GREEDY_MAX:
        orders.append(greedy(plan.stages, cost, white_stage(plan)))
    return orders


def _insert_white(poses: np.ndarray, every: int) -> np.ndarray:
    """Pose sequence with -1 (white) at the start, every ``every`` samples and at the end."""
    cuts = np.arange(every, len(poses), every)
    return np.concatenate([[-1], np.insert(poses, cuts, -1), [-1]])


def _layout(plan: Plan, pose_order: np.ndarray, order: str):
    """(step poses, step band tuples) of a pose order under a band strategy of :data:`ORDERS`."""
    bands = tuple(plan.bands)
    if order == "pose-major":
        seq = _insert_white(np.asarray(pose_order), plan.white_every)
        k = np.cumsum(seq >= 0)                     # alternate direction sample by sample
        return seq, [bands if (p < 0 or k[i] % 2) else bands[::-1] for i, p in enumerate(seq)]
    seqs, step_bands = [], []
    for k, b in enumerate(bands):
        seq = _insert_white(pose_order if k % 2 == 0 else pose_order[::-1],
                            plan.white_every * len(bands))
        seqs.append(seq)
        step_bands += [(b,)] * len(seq)
    return np.concatenate(seqs), step_bands


def _fast_cost(plan: Plan, cost: CostModel, pose_order: np.ndarray, order: str) -> float:
    """Total of :func:`estimate_duration` for a layout, from arrays (no Step objects)."""
    bands = np.asarray(plan.bands)
    if order == "pose-major":
        seq = _insert_white(np.asarray(pose_order), plan.white_every)
        fwd = (np.cumsum(seq >= 0) % 2 == 1) | (seq < 0)
        first, last = np.where(fwd, bands[0], bands[-1]), np.where(fwd, bands[-1], bands[0])
        inner = float(cost.filter_time(bands[:-1], bands[1:]).sum()) * len(seq)
    else:
        seq = np.concatenate([_insert_white(pose_order if k % 2 == 0 else pose_order[::-1],
                                            plan.white_every * len(bands))
                              for k in range(len(bands))])
        n_per = len(seq) // len(bands)
        first = last = np.repeat(bands, n_per)
        inner = 0.0
    stages = np.where((seq >= 0)[:, None], plan.stages[np.maximum(seq, 0)], white_stage(plan))
    move = float(cost.move_time(stages[:-1], stages[1:]).sum())
    filt = inner + float(cost.filter_time(last[:-1], first[1:]).sum())
    return move + filt + float(np.sum(seq < 0)) * _dark_time(plan, cost)


def _block_sequences(plan: Plan, pose_order: np.ndarray, blocks: np.ndarray):
    """Block-major layout as arrays: per step its pose (-1 white) and its bands.

    Inside a block every band visits the block's poses (the pose order reversed every pass);
    the band order alternates so that the next block (or white step) starts on the filter
    in place; white steps (all bands) come between blocks once ``white_every`` poses are done.
    """
    bands = np.asarray(plan.bands)
    seqs, band_runs = [np.array([-1])], [bands]
    forward, since = False, 0                      # the opening white ends on bands[-1]
    for b in np.unique(blocks):
        poses = pose_order[blocks == b]
        order = bands if forward else bands[::-1]
        seqs += [poses if k % 2 == 0 else poses[::-1] for k in range(len(bands))]
        band_runs += [np.full(len(poses), band) for band in order]
        forward, since = not forward, since + len(poses)
        if since >= plan.white_every:
            seqs.append(np.array([-1]))
            band_runs.append(bands if forward else bands[::-1])
            forward, since = not forward, 0
    if seqs[-1][0] != -1 or len(seqs[-1]) != 1:
        seqs.append(np.array([-1]))
        band_runs.append(bands if forward else bands[::-1])
    return seqs, band_runs


def _block_layout(plan: Plan, pose_order: np.ndarray, blocks: np.ndarray):
    seqs, band_runs = _block_sequences(plan, pose_order, blocks)
    poses, step_bands = [], []
    for seq, run in zip(seqs, band_runs, strict=True):
        if len(seq) == 1 and seq[0] < 0:
            poses.append(-1)
            step_bands.append(tuple(int(b) for b in run))
        else:
            poses += seq.tolist()
            step_bands += [(int(b),) for b in run]
    return np.array(poses), step_bands


def _block_cost(plan: Plan, cost: CostModel, pose_order: np.ndarray, blocks: np.ndarray) -> float:
    """Total of :func:`estimate_duration` for a block-major layout, from arrays."""
    seqs, band_runs = _block_sequences(plan, pose_order, blocks)
    white = [len(q) == 1 and q[0] < 0 for q in seqs]
    seq = np.concatenate(seqs)
    stages = np.where((seq >= 0)[:, None], plan.stages[np.maximum(seq, 0)], white_stage(plan))
    band_seq = np.concatenate(band_runs)
    move = float(cost.move_time(stages[:-1], stages[1:]).sum())
    filt = float(cost.filter_time(band_seq[:-1], band_seq[1:]).sum())
    return move + filt + sum(white) * _dark_time(plan, cost)


def _block_lower_bound(plan: Plan, cost: CostModel, hops: np.ndarray, blocks: np.ndarray):
    """A bound under :func:`_block_cost` (s): every band pass repeats the block's inner hops
    (``hops``: move times between consecutive poses of the order), and each block needs
    one filter change per band after the first. Skips hopeless candidates cheaply."""
    inner = float(hops[blocks[1:] == blocks[:-1]].sum()) * len(plan.bands)
    n_blocks = len(np.unique(blocks))
    one_slot = float(cost.filter_time(0, 1))
    return inner + n_blocks * (len(plan.bands) - 1) * one_slot


def _serpentine_blocks(stages: np.ndarray, priority, bin_deg: float, order: np.ndarray):
    """Block ids along a serpentine ``order``: one block per bin of the outer ``k`` axes,
    for k = 1 .. 3 (the nesting levels of :func:`serpentine`)."""
    keys = np.stack([np.round(stages[order, a] / bin_deg).astype(int) for a in priority[:-1]])
    for level in range(1, len(priority)):
        change = np.any(np.diff(keys[:level], axis=1) != 0, axis=0)
        yield np.concatenate([[0], np.cumsum(change)])


def _dark_time(plan: Plan, cost: CostModel) -> float:
    ladder = plan.hdr.start_s * plan.hdr.factor ** np.arange(-2, 3)
    return float(cost.frame_time(ladder).sum())


def order_plan(plan: Plan, cost: CostModel | None = None) -> Plan:
    """The plan with its steps in the cheapest order found (see module docstring).

    Exposure time does not depend on the order, so candidates are compared on moves,
    filter changes and darks only.
    """
    cost = as_cost(cost)
    steps = np.diff(np.concatenate([v for v in plan.grid.nodes.values()]))
    bin_deg = float(np.degrees(np.min(steps[steps > 0]))) if np.any(steps > 0) else 10.0
    candidates = [(_fast_cost(plan, cost, poses, order), k, order, poses, None)
                  for k, poses in enumerate(_pose_orders(plan, cost, bin_deg))
                  for order in ORDERS[:2]]
    best = min(candidates, key=lambda c: c[:2])
    if len(plan.bands) > 1:
        for k, prio in enumerate(itertools.permutations(range(4))):
            poses = serpentine(plan.stages, prio, bin_deg)
            hops = cost.move_time(plan.stages[poses[:-1]], plan.stages[poses[1:]])
            for blocks in _serpentine_blocks(plan.stages, prio, bin_deg, poses):
                if _block_lower_bound(plan, cost, hops, blocks) < best[0]:
                    cand = (_block_cost(plan, cost, poses, blocks), len(candidates) + k,
                            "block-major", poses, blocks)
                    best = min(best, cand, key=lambda c: c[:2])
    _, _, order, poses, blocks = best
    if order == "block-major":
        seq, step_bands = _block_layout(plan, poses, blocks)
    else:
        seq, step_bands = _layout(plan, poses, order)
    return plan.with_steps([Step(int(p), b) for p, b in zip(seq, step_bands, strict=True)], order)
