"""Angle grids of measured BRDF tables.

Three kinds, each a product of 1-D node arrays (radians, spacing free):

- ``"full4d"``: axes ``theta_i, phi_i, theta_o, phi_o`` (anisotropic materials);
- ``"isotropic3d"``: axes ``theta_i, theta_o, dphi`` with dphi = |φo − φi| folded to [0, π];
- ``"halfdiff3d"``: axes ``theta_h, theta_d, phi_d``, the Rusinkiewicz half/difference
  angles of an isotropic material with φd folded to [0, π] (mirror symmetry). A specular
  peak lies along θh = 0 whatever θd is, so θh nodes packed near 0 resolve a narrow lobe
  at a table size a regular (θi, θo, dphi) grid needs several times over
  (:mod:`spectral.brdf.adaptive_grid`). Some of its nodes lie below the horizon
  (θi or θo > 90°); the table holds there what its importer held (docs/formats.md).

θ nodes (θi, θo, θh, θd) lie in [0, π/2] and increase (a θi/θo node at π/2 holds the table's
horizon limit, :mod:`spectral.brdf.grazing`; queries at θ ≥ π/2 still give 0); φ nodes lie
in [0, 2π) and increase (periodic); dphi and φd nodes lie in [0, π] and increase.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from spectral.brdf.angles import TWO_PI, angles_to_half_diff, fold_dphi, half_diff_to_angles
from spectral.core.errors import SpectralError

#: axis names of each grid kind, in table order
AXES = {
    "full4d": ("theta_i", "phi_i", "theta_o", "phi_o"),
    "isotropic3d": ("theta_i", "theta_o", "dphi"),
    "halfdiff3d": ("theta_h", "theta_d", "phi_d"),
}
#: the isotropic φd is folded to [0, π] like dphi (not periodic)
_FOLDED = {"phi_d": "dphi"}
#: largest θ just below the horizon: a half/difference grid covers every direction above it
_BELOW_HORIZON = float(np.nextafter(np.pi / 2, 0.0))

#: domain of each axis type (closed ranges, radians; φ is half-open [0, 2π))
_DOMAIN = {"theta": (0.0, np.pi / 2), "phi": (0.0, TWO_PI), "dphi": (0.0, np.pi)}


def axis_type(name: str) -> str:
    """'theta', 'phi' or 'dphi' for an axis name (the folded φd is 'dphi')."""
    return _FOLDED.get(name, name.split("_")[0])


@dataclass(frozen=True)
class AngleGrid:
    """A regular angle grid: ``kind`` and one increasing node array per axis (radians)."""

    kind: str
    axes: dict[str, np.ndarray] = field(default_factory=dict)
    #: how the nodes were placed, in words ("" for a regular grid); stored in the file
    rule: str = ""

    def __post_init__(self):
        if self.kind not in AXES:
            raise SpectralError(
                f"unknown angle grid kind {self.kind!r}; expected one of {list(AXES)}")
        names = AXES[self.kind]
        missing = [n for n in names if n not in self.axes]
        if missing:
            raise SpectralError(f"{self.kind} grid: missing axes {missing}")
        clean = {n: np.asarray(self.axes[n], dtype=float).copy() for n in names}
        for a in clean.values():
            a.setflags(write=False)
        object.__setattr__(self, "axes", clean)
        for n in names:
            _check_nodes(n, clean[n])

    @property
    def names(self) -> tuple[str, ...]:
        return AXES[self.kind]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self.axes[n].size for n in self.names)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.axes[name]

    def __eq__(self, other) -> bool:
        return (isinstance(other, AngleGrid) and self.kind == other.kind
                and all(np.array_equal(self.axes[n], other.axes[n]) for n in self.names))

    def coordinates(self, theta_i, phi_i, theta_o, phi_o) -> tuple[np.ndarray, ...]:
        """Query angles mapped to this grid's axes (isotropic: φ pair -> folded dphi)."""
        if self.kind == "full4d":
            return theta_i, phi_i, theta_o, phi_o
        if self.kind == "halfdiff3d":
            th, _, td, pd = angles_to_half_diff(theta_i, phi_i, theta_o, phi_o)
            return th, td, np.pi - np.abs(np.pi - pd)
        return theta_i, theta_o, fold_dphi(phi_i, phi_o)

    def theta_limits(self) -> tuple[float, float]:
        """(θi, θo) of the last measured nodes (radians): the grazing policy's limits.

        A half/difference grid covers every direction above the horizon: both limits
        are the largest angle below π/2.
        """
        if self.kind == "halfdiff3d":
            return _BELOW_HORIZON, _BELOW_HORIZON
        return float(self.axes["theta_i"][-1]), float(self.axes["theta_o"][-1])

    def nodes(self) -> tuple[np.ndarray, ...]:
        """Node coordinates of every table cell, as (θi, φi, θo, φo) arrays of grid shape."""
        mesh = np.meshgrid(*(self.axes[n] for n in self.names), indexing="ij")
        if self.kind == "full4d":
            return tuple(mesh)
        if self.kind == "halfdiff3d":
            th, td, pd = mesh
            return half_diff_to_angles(th, np.zeros_like(th), td, pd)
        ti, to, dphi = mesh
        return ti, np.zeros_like(ti), to, dphi

    def describe(self) -> str:
        """One line: kind, shape and each axis range in degrees."""
        parts = [f"{n} {np.degrees(a[0]):g}..{np.degrees(a[-1]):g}° ({a.size})"
                 for n, a in self.axes.items()]
        rule = f" [{self.rule}]" if self.rule else ""
        return f"{self.kind} {self.shape}: " + ", ".join(parts) + rule

    @classmethod
    def full4d(cls, step_deg: float = 20.0, theta_max_deg: float = 80.0,
               phi_step_deg: float | None = None) -> AngleGrid:
        """Regular full grid: θ 0..theta_max, φ 0..360−step (the seed's protocol at 20°)."""
        theta = _theta_nodes(step_deg, theta_max_deg)
        phi = np.radians(np.arange(0.0, 360.0 - 1e-9, phi_step_deg or step_deg))
        return cls("full4d", {"theta_i": theta, "phi_i": phi, "theta_o": theta, "phi_o": phi})

    @classmethod
    def isotropic3d(cls, step_deg: float = 20.0, theta_max_deg: float = 80.0,
                    dphi_step_deg: float | None = None) -> AngleGrid:
        """Regular isotropic grid: θi, θo 0..theta_max, dphi 0..180° inclusive."""
        theta = _theta_nodes(step_deg, theta_max_deg)
        dphi = np.radians(np.arange(0.0, 180.0 + 1e-9, dphi_step_deg or step_deg))
        return cls("isotropic3d", {"theta_i": theta, "theta_o": theta, "dphi": dphi})


def _theta_nodes(step_deg: float, theta_max_deg: float) -> np.ndarray:
    if not 0 < step_deg <= 90 or not 0 < theta_max_deg < 90:
        raise SpectralError(f"grid step {step_deg}° / θ max {theta_max_deg}° out of range")
    return np.radians(np.arange(0.0, theta_max_deg + 1e-9, step_deg))


def _check_nodes(name: str, a: np.ndarray) -> None:
    lo, hi = _DOMAIN[axis_type(name)]
    if a.ndim != 1 or a.size < 1:
        raise SpectralError(f"grid axis {name}: need a non-empty 1-D array, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise SpectralError(f"grid axis {name}: nodes must be finite")
    if a.size > 1 and np.any(np.diff(a) <= 0):
        raise SpectralError(f"grid axis {name}: nodes must be strictly increasing")
    # φ is half-open (2π is φ = 0); θ and dphi are closed ranges
    upper_ok = a[-1] < hi if axis_type(name) == "phi" else a[-1] <= hi + 1e-9
    if a[0] < lo - 1e-12 or not upper_ok:
        raise SpectralError(
            f"grid axis {name}: nodes must lie in [{lo:g}, {hi:g}] rad, "
            f"got {a[0]:g}..{a[-1]:g}"
        )
