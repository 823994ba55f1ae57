"""Acquisition plans: the angle grid of the material, the poses that fill it, bands, HDR policy.

A plan starts from the material's angle grid (the nodes that the reduction writes), finds
which grid cells are *physically distinct* configurations, and measures each one once:

- the pole: at theta = 0 every phi is the same direction, measured once;
- reciprocity (Helmholtz, ``f(wi, wo) = f(wo, wi)``): a pair and its swap share a pose;
- isotropy: the ``isotropic3d`` grid (theta_i, theta_o, dphi = phi_o - phi_i in [0, π]) is
  measured with phi_i = 0; configurations equal up to rotation and mirror share a pose;
- mirror symmetry (``symmetry="mirror_u" | "mirror_v" | "orthotropic"``, full4d grids,
  :mod:`rig.symmetry`): configurations equal up to the mirrors share a pose, and a few
  verification poses from the mirrored domain check the assumption.

Because the stored signal includes the cos θi foreshortening, a cell that reuses another
cell's pose gets the factor ``cos θi(cell) / cos θi(pose)`` (:attr:`Plan.cell_factor`).
Cells the rig cannot reach (light arm in front of the camera) have ``cell_pose == -1``
and are filled by the reduction from their nearest measured neighbour.

The order of the steps (which pose, which bands, when the white reference) is set by
:mod:`rig.ordering`; pose indices stay stable so that journals and noise seeds do not
depend on the order.
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from rig.errors import RigError
from rig.kinematics import DEFAULT_GEOMETRY, RigGeometry, angles_to_vectors, sample_to_stage_angles
from rig.symmetry import add_checks, assign_checked_cells, group, mirror_codes
from rig.symmetry import canonical_keys as symmetry_keys

KINDS = {"full4d": ("theta_i", "phi_i", "theta_o", "phi_o"),
         "isotropic3d": ("theta_i", "theta_o", "dphi")}
_KEY_DECIMALS = 6
#: verification poses of a symmetric plan (mirrored-domain poses compared by the reduction)
N_VERIFY = 24


@dataclass(frozen=True)
class HDRPolicy:
    """Exposure bracketing: start, shorten by ``factor`` while anything saturates, lengthen
    while the brightest ROI pixel stays under ``low_fraction`` of full scale.

    Attributes
    ----------
    start_s, min_s, max_s : float
        First, shortest and longest exposure (seconds).
    factor : float
        Ratio between successive exposures of a bracket.
    low_fraction : float
        A bracket is complete when its longest frame reaches this fraction of full scale
        (or ``max_s``) and its shortest frame has no saturated ROI pixel (or ``min_s``).
    target_snr : float
        A frame whose ROI-mean signal-to-noise ratio reaches this also ends the lengthening
        (the ROI mean is the BRDF sample: averaging the ROI buys SNR that a single pixel
        would need a long exposure for). 0 disables.
    noise_floor : float
        A sample frame whose ROI-mean noise (DN/s) is below this fraction of the band's
        white-reference rate also ends it: colour depends on noise relative to the white,
        and 5e-4 (2 LSB of 12 bits at white level) gives ΔE00 well under 0.1 in the
        Wiener sanity check (NOTES.md). 0 disables.
    max_frames : int
        Bound on frames per band (a fault, not a loop, if the scene never settles).
    expected_frames : float
        Frames per band assumed by the duration estimate before any measurement.
    """

    start_s: float = 0.05
    min_s: float = 1e-4
    max_s: float = 8.0
    factor: float = 4.0
    low_fraction: float = 0.25
    target_snr: float = 300.0
    noise_floor: float = 5e-4
    max_frames: int = 8
    expected_frames: float = 2.0


@dataclass(frozen=True)
class AngleGrid:
    """Node arrays (radians) of a material grid; ``kind`` selects the axes (:data:`KINDS`)."""

    kind: str
    nodes: dict = field(compare=False)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise RigError(f"grid kind must be one of {sorted(KINDS)}, got {self.kind!r}")
        if tuple(self.nodes) != KINDS[self.kind]:
            raise RigError(f"{self.kind} grid needs nodes {KINDS[self.kind]}, "
                           f"got {tuple(self.nodes)}")

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.nodes.values())

    def cell_angles(self) -> tuple[np.ndarray, ...]:
        """(theta_i, phi_i, theta_o, phi_o) of every cell, arrays of ``shape``, radians."""
        mesh = np.meshgrid(*[np.asarray(v, float) for v in self.nodes.values()], indexing="ij")
        if self.kind == "full4d":
            return tuple(mesh)
        ti, to, dphi = mesh
        return ti, np.zeros_like(ti), to, dphi

    def to_dict(self) -> dict:
        nodes = {k: np.asarray(v).tolist() for k, v in self.nodes.items()}
        return {"kind": self.kind, "nodes": nodes}

    @classmethod
    def from_dict(cls, d: dict) -> AngleGrid:
        return cls(d["kind"], {k: np.asarray(v, float) for k, v in d["nodes"].items()})


def make_grid(step_deg: float | None = 20.0, *, theta_max_deg: float = 80.0,
              theta_nodes_deg=None, phi_nodes_deg=None, isotropic: bool = False) -> AngleGrid:
    """A regular grid from an angular step, or from explicit node lists (degrees).

    theta nodes run 0..theta_max_deg; phi nodes 0..360-step (full4d) or dphi 0..180 (isotropic).
    """
    if theta_nodes_deg is None:
        theta_nodes_deg = np.arange(0.0, theta_max_deg + 1e-9, step_deg)
    if phi_nodes_deg is None:
        phi_nodes_deg = (np.arange(0.0, 180.0 + 1e-9, step_deg) if isotropic
                         else np.arange(0.0, 360.0 - 1e-9, step_deg))
    th = np.radians(np.asarray(theta_nodes_deg, float))
    ph = np.radians(np.asarray(phi_nodes_deg, float))
    if th.size == 0 or ph.size == 0 or th.max() >= np.pi / 2 or th.min() < 0:
        raise RigError(f"theta nodes must lie in [0, 90)°, got {np.degrees(th)}")
    if isotropic:
        return AngleGrid("isotropic3d", {"theta_i": th, "theta_o": th, "dphi": ph})
    return AngleGrid("full4d", {"theta_i": th, "phi_i": ph, "theta_o": th, "phi_o": ph})


@dataclass(frozen=True)
class Step:
    """One unit of acquisition and of journal commit: a pose (or the white reference) and
    the bands taken there, in order. ``pose == -1`` means the white reference."""

    pose: int
    bands: tuple[int, ...]

    @property
    def is_white(self) -> bool:
        return self.pose < 0


@dataclass(frozen=True)
class Plan:
    """What to measure, and in which order (see module docstring).

    Attributes
    ----------
    grid : AngleGrid
    angles : (P, 4) local angles of the poses (theta_i, phi_i, theta_o, phi_o), radians
    stages : (P, 4) stage vectors of the poses, degrees (:data:`rig.kinematics.AXES`)
    cell_pose : int array of ``grid.shape``; pose measured for each cell, -1 if none
    cell_factor : float array of ``grid.shape``; cos θi(cell) / cos θi(pose)
    bands : band indices (0-based into the band model; filter position = band + 1 by default)
    steps : ordered steps; empty until :func:`rig.ordering.order_plan`
    white_every : int, sample steps between white-reference steps
    white_angles : (theta_i, theta_o) of the white reference (radians), 0°/45° by default
    symmetry : mirror symmetry assumed (:data:`rig.symmetry.SYMMETRIES`), "none" by default
    cell_mirror : int array of ``grid.shape``; element code (:data:`rig.symmetry.CODES`)
        mapping the cell's pose onto the cell, 0 when the pose is the cell (or its reciprocal)
    checks : (V, 3) int rows (verification pose, reference pose, element code): the pose
        measured in the mirrored domain and the fundamental-domain pose it must equal
    """

    grid: AngleGrid
    angles: np.ndarray
    stages: np.ndarray
    cell_pose: np.ndarray
    cell_factor: np.ndarray
    bands: tuple[int, ...]
    hdr: HDRPolicy = HDRPolicy()
    reciprocal: bool = True
    white_every: int = 40
    white_angles: tuple[float, float] = (0.0, float(np.radians(45.0)))
    steps: tuple[Step, ...] = ()
    order: str = "unordered"
    symmetry: str = "none"
    cell_mirror: np.ndarray | None = None
    checks: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), int))

    def __post_init__(self):
        if self.cell_mirror is None:                # plans and journals from before symmetry
            object.__setattr__(self, "cell_mirror", np.zeros(np.shape(self.cell_pose), int))

    @property
    def n_poses(self) -> int:
        return len(self.angles)

    @property
    def n_samples(self) -> int:
        """Pose x band measurements (white reference excluded)."""
        taken = sum(len(s.bands) for s in self.steps if not s.is_white)
        return taken or self.n_poses * len(self.bands)

    @property
    def n_white_samples(self) -> int:
        """Band measurements of the white reference (its steps; 0 until ordered)."""
        return sum(len(s.bands) for s in self.steps if s.is_white)

    @property
    def n_measurements(self) -> int:
        """Every band measurement the run takes: :attr:`n_samples` plus the white reference.
        The runner's ``samples_total`` and the plan editor's estimate both count these."""
        return self.n_samples + self.n_white_samples

    def to_dict(self) -> dict:
        """JSON-ready description; :meth:`from_dict` inverts it exactly."""
        return {"grid": self.grid.to_dict(), "angles": self.angles.tolist(),
                "stages": self.stages.tolist(), "cell_pose": self.cell_pose.tolist(),
                "cell_factor": self.cell_factor.tolist(), "bands": list(self.bands),
                "hdr": asdict(self.hdr), "reciprocal": self.reciprocal,
                "white_every": self.white_every, "white_angles": list(self.white_angles),
                "steps": [[s.pose, list(s.bands)] for s in self.steps], "order": self.order,
                "symmetry": self.symmetry, "cell_mirror": np.asarray(self.cell_mirror).tolist(),
                "checks": np.asarray(self.checks).tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> Plan:
        return cls(grid=AngleGrid.from_dict(d["grid"]),
                   angles=np.asarray(d["angles"], float).reshape(-1, 4),
                   stages=np.asarray(d["stages"], float).reshape(-1, 4),
                   cell_pose=np.asarray(d["cell_pose"], int),
                   cell_factor=np.asarray(d["cell_factor"], float), bands=tuple(d["bands"]),
                   hdr=HDRPolicy(**d["hdr"]), reciprocal=d["reciprocal"],
                   white_every=d["white_every"], white_angles=tuple(d["white_angles"]),
                   steps=tuple(Step(p, tuple(b)) for p, b in d["steps"]), order=d["order"],
                   symmetry=d.get("symmetry", "none"),
                   cell_mirror=(np.asarray(d["cell_mirror"], int) if "cell_mirror" in d
                                else None),
                   checks=np.asarray(d.get("checks", []), int).reshape(-1, 3))

    def with_steps(self, steps, order: str) -> Plan:
        return replace(self, steps=tuple(steps), order=order)


def _cell_keys(grid: AngleGrid, reciprocal: bool, symmetry: str):
    """Keys (one row per flattened cell; equal rows = the same physical configuration) and
    the code of the symmetry element taking each cell to its key (:mod:`rig.symmetry`)."""
    ti, pi_, to, po = (a.ravel() for a in grid.cell_angles())
    wi, wo = angles_to_vectors(ti, pi_), angles_to_vectors(to, po)
    if grid.kind == "full4d":
        return symmetry_keys(wi, wo, symmetry, reciprocal)
    if symmetry != "none":
        raise RigError(f"symmetry {symmetry!r} needs a full4d grid: the isotropic grid "
                       "already folds every mirror")
    # invariants of rotation about the normal and of mirroring: cos θi, cos θo, wi·wo
    a, b = wi[:, 2:], wo[:, 2:]
    if reciprocal:
        a, b = np.minimum(a, b), np.maximum(a, b)
    keys = np.hstack([a, b, np.sum(wi * wo, axis=1, keepdims=True)])
    return np.round(keys, _KEY_DECIMALS) + 0.0, np.zeros(len(keys), int)


def build_plan(grid: AngleGrid, bands, *, geometry: RigGeometry = DEFAULT_GEOMETRY,
               reciprocal: bool = True, cell_mask: np.ndarray | None = None,
               hdr: HDRPolicy = HDRPolicy(), white_every: int = 40, symmetry: str = "none",
               n_verify: int = N_VERIFY) -> Plan:
    """The poses needed to fill ``grid`` (or the cells of ``cell_mask``), one per distinct
    physical configuration, with their stage vectors. Unordered: see
    :func:`rig.ordering.order_plan`.

    Parameters
    ----------
    grid : AngleGrid
    bands : sequence of int, band indices to measure
    reciprocal : share poses between (wi, wo) and (wo, wi) (reciprocal samples)
    cell_mask : bool array of ``grid.shape``, optional; cells to measure (scene-driven plans)
    symmetry : "none", "mirror_u", "mirror_v" or "orthotropic" (:mod:`rig.symmetry`):
        measure one configuration per mirror orbit, plus ``n_verify`` verification poses
        from the mirrored domain (compared by the reduction)
    """
    group(symmetry)                                         # validates the name
    keys, codes = _cell_keys(grid, reciprocal, symmetry)
    wanted = np.ones(len(keys), bool) if cell_mask is None else np.asarray(cell_mask, bool).ravel()
    if wanted.size != len(keys):
        raise RigError(f"cell_mask has {wanted.size} cells, grid {grid.shape} has {len(keys)}")
    uniq, first, inverse = np.unique(keys[wanted], axis=0, return_index=True, return_inverse=True)
    cells = np.flatnonzero(wanted)
    ti, pi_, to, po = (a.ravel() for a in grid.cell_angles())
    rep = cells[first]                                      # representative cell of each pose
    stages, ok = sample_to_stage_angles(ti[rep], pi_[rep], to[rep], po[rep], geometry)
    new_index = np.cumsum(ok) - 1
    cell_pose = np.full(len(keys), -1)
    cell_pose[cells] = np.where(ok[inverse.ravel()], new_index[inverse.ravel()], -1)
    angles = np.stack([ti[rep], pi_[rep], to[rep], po[rep]], axis=1)[ok]
    stages = stages[ok]
    cell_mirror = np.zeros(len(keys), int)
    checks = np.zeros((0, 3), int)
    if symmetry != "none":
        wi, wo = _cell_vectors(grid)
        cell_mirror = mirror_codes(wi, wo, reciprocal, codes, cell_pose, rep[ok])
        angles, stages, checks = add_checks(angles, stages, symmetry, n_verify, geometry)
        assign_checked_cells(wi, wo, reciprocal, cell_pose, cell_mirror, angles, checks)
    factor = np.ones(len(keys))
    hit = cell_pose >= 0
    factor[hit] = np.cos(ti[hit]) / np.cos(angles[cell_pose[hit], 0])
    return Plan(grid=grid, angles=angles, stages=stages,
                cell_pose=cell_pose.reshape(grid.shape),
                cell_factor=factor.reshape(grid.shape), bands=tuple(int(b) for b in bands),
                hdr=hdr, reciprocal=reciprocal, white_every=white_every, symmetry=symmetry,
                cell_mirror=cell_mirror.reshape(grid.shape), checks=checks)


def _cell_vectors(grid: AngleGrid) -> tuple[np.ndarray, np.ndarray]:
    ti, pi_, to, po = (a.ravel() for a in grid.cell_angles())
    return angles_to_vectors(ti, pi_), angles_to_vectors(to, po)


# --- scene-driven plans: measure only the angle cells a render uses -------------------------

def _node_brackets(nodes: np.ndarray, x: np.ndarray, periodic: bool):
    """Indices (lo, hi) of the nodes bracketing each x (the cells interpolation reads)."""
    if periodic:
        step = 2 * np.pi / len(nodes) if len(nodes) > 1 else 2 * np.pi
        x = np.mod(x - nodes[0], 2 * np.pi)
        lo = np.floor(x / step).astype(int) % len(nodes)
        return lo, (lo + 1) % len(nodes)
    hi = np.clip(np.searchsorted(nodes, x), 0, len(nodes) - 1)
    lo = np.clip(hi - 1, 0, len(nodes) - 1)
    lo = np.where(nodes[hi] <= x, hi, lo)           # at or beyond the last node
    return lo, hi


def angle_histogram(grid: AngleGrid, theta_i, phi_i, theta_o, phi_o, hit=None) -> np.ndarray:
    """How often a render reads each grid node (multilinear interpolation corners).

    Parameters
    ----------
    grid : AngleGrid
    theta_i, phi_i, theta_o, phi_o : arrays (...) of local angles per pixel (and light), radians
    hit : bool array (...), optional; pixels that see a surface lit by the light

    Returns
    -------
    counts : float array of ``grid.shape``
    """
    arrays = np.broadcast_arrays(*(np.asarray(a, float) for a in (theta_i, phi_i, theta_o, phi_o)))
    keep = np.ones(arrays[0].shape, bool) if hit is None else np.broadcast_to(hit, arrays[0].shape)
    keep = keep & np.all([np.isfinite(a) for a in arrays], axis=0)
    ti, pi_, to, po = (a[keep] for a in arrays)
    keep_up = (ti < np.pi / 2) & (to < np.pi / 2)
    ti, pi_, to, po = ti[keep_up], pi_[keep_up], to[keep_up], po[keep_up]
    if grid.kind == "full4d":
        coords, periodic = (ti, pi_, to, po), (False, True, False, True)
    else:
        dphi = np.abs(np.mod(po - pi_ + np.pi, 2 * np.pi) - np.pi)   # folded to [0, π]
        coords, periodic = (ti, to, dphi), (False, False, False)
    brackets = [_node_brackets(np.asarray(n), c, p)
                for n, c, p in zip(grid.nodes.values(), coords, periodic, strict=True)]
    counts = np.zeros(grid.shape)
    for corner in itertools.product((0, 1), repeat=len(brackets)):
        np.add.at(counts, tuple(b[c] for b, c in zip(brackets, corner, strict=True)), 1.0)
    return counts


def dilate_cells(mask: np.ndarray, grid: AngleGrid, margin: int) -> np.ndarray:
    """Grow a cell mask by ``margin`` nodes along every axis (phi axes wrap around)."""
    out = np.asarray(mask, bool).copy()
    for axis, name in enumerate(grid.nodes):
        periodic = name.startswith("phi")
        base = out.copy()
        for shift in range(1, margin + 1):
            for sgn in (1, -1):
                rolled = np.roll(base, sgn * shift, axis=axis)
                if not periodic:
                    edge = [slice(None)] * out.ndim
                    edge[axis] = slice(0, shift) if sgn > 0 else slice(-shift, None)
                    rolled[tuple(edge)] = False
                out |= rolled
    return out


def scene_cell_mask(grid: AngleGrid, theta_i, phi_i, theta_o, phi_o, hit=None, *,
                    margin: int = 1, min_count: float = 1.0) -> np.ndarray:
    """Cells to measure for a scene: nodes read by at least ``min_count`` pixel-lights,
    grown by ``margin`` nodes (bool array of ``grid.shape``)."""
    counts = angle_histogram(grid, theta_i, phi_i, theta_o, phi_o, hit)
    return dilate_cells(counts >= min_count, grid, margin)


def parse_bands(text: str, n: int) -> tuple[int, ...]:
    """0-based band indices from 'all', '1,5,9' or '1-8' (1-based filter numbers, as on the wheel).

    The CLI's ``--bands`` and the measurement tab's band field both read through it.
    """
    if text == "all":
        return tuple(range(n))
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        try:
            a, b = int(lo), int(hi or lo)
        except ValueError:
            raise ValueError(f"--bands: {part!r} is not a filter number or range") from None
        if not 1 <= a <= b <= n:
            raise ValueError(f"--bands: {part!r} outside 1..{n}")
        out += range(a - 1, b)
    return tuple(sorted(set(out)))
