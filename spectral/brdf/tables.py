"""Measured N-band BRDF tables: :class:`MeasuredBRDF`.

A table holds c(θi, φi, θo, φo), the dark-subtracted N-band camera signal of the sample
per unit exposure and lamp irradiance, INCLUDING the cos θi foreshortening of the
measurement (DESIGN.md): for a spectral BRDF f(λ), c = H (f cos θi). Angles are radians in
the local frame (normal z, tangent x). The file format is in docs/formats.md
(HDF5, :mod:`spectral.brdf.io`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from spectral.brdf.grazing import extend_to_horizon, rule_for
from spectral.brdf.grid import AngleGrid
from spectral.brdf.interpolation import make_interpolator
from spectral.brdf.io import read_brdf, validate_fields, write_brdf

FORMAT_VERSION = "1.0"
HALF_PI = 0.5 * np.pi
BELOW_HORIZON = float(np.nextafter(HALF_PI, 0.0))


@dataclass(eq=False)
class MeasuredBRDF:
    """A measured BRDF as an N-band signal table on an angle grid.

    Attributes
    ----------
    signals : (grid.shape + (N,)) float32/float64, camera signal (see module doc)
    grid : AngleGrid, "full4d" (θi, φi, θo, φo), "isotropic3d" (θi, θo, |φo − φi|) or
        "halfdiff3d" (θh, θd, φd folded)
    band_wavelengths : (M,) nm, grid of the band model
    H : (N, M) band sensitivities (lamp × filter × QE, with Δλ weighting)
    band_centers_nm : (N,) nm
    calibration_scale : float, raw signal -> relative units (c = H f cos θi)
    isotropic, reciprocal : flags of the material (reciprocal: c(i,o)/cosθi = c(o,i)/cosθo)
    provenance : dict of plain values (rig, date, plan, exposure, source file, script...)
    sample_prior : :class:`spectral.estimation.sample_prior.SamplePrior` or None, the
        spectroradiometer spectra of the sample (the ``sample`` prior of its G)
    """

    signals: np.ndarray
    grid: AngleGrid
    band_wavelengths: np.ndarray
    H: np.ndarray
    band_centers_nm: np.ndarray
    calibration_scale: float = 1.0
    isotropic: bool = False
    reciprocal: bool = True
    provenance: dict = field(default_factory=dict)
    name: str = ""
    format_version: str = FORMAT_VERSION
    sample_prior: object = None

    def __post_init__(self):
        self._interpolators: dict[str, object] = {}
        self._horizon = None
        #: evaluate() calls and angle samples looked up (relighting tests count them)
        self.n_evaluations = 0
        self.n_samples = 0

    def __repr__(self) -> str:
        return (f"MeasuredBRDF({self.name!r}, {self.grid.describe()}, {self.n_bands} bands, "
                f"isotropic={self.isotropic}, reciprocal={self.reciprocal})")

    @property
    def n_bands(self) -> int:
        return int(np.shape(self.signals)[-1])

    # -- I/O -------------------------------------------------------------------------
    @classmethod
    def load(cls, path) -> MeasuredBRDF:
        """Read and validate an HDF5 material file (docs/formats.md)."""
        brdf = cls(**read_brdf(path))
        brdf.validate(source=str(path))
        return brdf

    def save(self, path) -> None:
        """Validate, then write the table to an HDF5 file (plain datasets and attributes)."""
        self.validate()
        write_brdf(path, self)

    def validate(self, source: str = "") -> MeasuredBRDF:
        """Check shapes, values and flags; raise :class:`SpectralError` saying what is wrong."""
        validate_fields(self, source or self.name or "MeasuredBRDF")
        return self

    # -- evaluation ------------------------------------------------------------------
    def table(self) -> np.ndarray:
        """Calibrated signals (grid shape + (N,)): raw × calibration_scale, negatives clipped."""
        s = np.asarray(self.signals)
        dtype = s.dtype if s.dtype in (np.float32, np.float64) else np.float64
        return np.maximum(s * dtype.type(self.calibration_scale), 0).astype(dtype, copy=False)

    def horizon_table(self) -> tuple[np.ndarray, AngleGrid]:
        """(table, grid) extended to θ = 90° (:func:`spectral.brdf.grazing.extend_to_horizon`,
        rule of the material's model class), built once: what the interpolators look up."""
        if getattr(self, "_horizon", None) is None:
            self._horizon = extend_to_horizon(self.table(), self.grid, rule_for(self.provenance))
        return self._horizon

    def interpolator(self, method: str):
        """The cached interpolator ``method`` (built on first use, on :meth:`horizon_table`)."""
        if method not in self._interpolators:
            self._interpolators[method] = make_interpolator(method, *self.horizon_table())
        return self._interpolators[method]

    def evaluate(self, theta_i, phi_i, theta_o, phi_o, method: str = "multilinear") -> np.ndarray:
        """Calibrated N-band signal c at query angles (radians), broadcasting: (..., N).

        Grazing policy (docs/formats.md): the lookup table reaches θ = 90°
        (:meth:`horizon_table`: beyond the last measured node f follows its bounded trend,
        and c = f cos θi falls to 0 at θi = 90°). Directions at or below the horizon
        (θ ≥ 90°) and non-finite angles give 0.
        """
        arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in
                                       (theta_i, phi_i, theta_o, phi_o)))
        shape = arrays[0].shape
        self.n_evaluations += 1
        self.n_samples += int(np.prod(shape))
        ti, pi, to, po = (a.ravel() for a in arrays)
        if self.reciprocal:
            ti, pi, to, po, swap_scale = self._reciprocal_swap(ti, pi, to, po)
        else:
            swap_scale = None
        ti, pi, to, po, scale = self._grazing(ti, pi, to, po)
        if swap_scale is not None:
            scale = swap_scale if scale is None else scale * swap_scale
        out = self.interpolator(method)(ti, pi, to, po, scale)
        return out.reshape(shape + (self.n_bands,))

    def _grazing(self, ti, pi, to, po):
        """Angles for the lookup and the row scale: 0 below the horizon and for non-finite
        angles (None when every query is above it). The lookup table reaches 90°."""
        if ti.size and _all_inside(ti, pi, to, po, BELOW_HORIZON, BELOW_HORIZON):
            return ti, pi, to, po, None   # common case: reductions only, no new arrays
        valid = (ti < HALF_PI) & (to < HALF_PI)  # False for NaN too
        valid &= np.isfinite(pi) & np.isfinite(po)
        if bool(valid.all()):
            return ti, pi, to, po, None
        # keep the lookup in range; those rows are multiplied by 0
        bad = ~valid
        ti, to, pi, po = (np.where(bad, 0.0, a) for a in (ti, to, pi, po))
        return ti, pi, to, po, valid.astype(float)

    def _reciprocal_swap(self, ti, pi, to, po):
        """Where the grid measured fewer θi than θo, use c(i,o) = c(o,i) cosθi/cosθo."""
        ti_max, to_max = self.grid.theta_limits()
        if ti_max >= to_max:
            return ti, pi, to, po, None
        swap = (ti > ti_max) & (to <= ti_max) & (ti < HALF_PI)
        if not swap.any():
            return ti, pi, to, po, None
        scale = np.where(swap, np.cos(np.where(swap, ti, 0.0)) / np.cos(to), 1.0)
        pick = lambda a, b: np.where(swap, b, a)  # noqa: E731
        return pick(ti, to), pick(pi, po), pick(to, ti), pick(po, pi), scale

    # -- derived tables --------------------------------------------------------------
    def albedo_estimate(self, theta_i: float = 0.0, phi_i: float = 0.0,
                        n_theta: int = 90, n_phi: int = 180) -> np.ndarray:
        """Directional-hemispherical reflectance per band at incidence θi, (N,).

        ρ_n = ∫ (c_n / cos θi) cos θo dωo / Σ_m H_nm: 1 for a perfect white diffuser
        (c = H cosθi / π), so values in (0, 1) are plausible. Midpoint quadrature of the
        multilinear interpolant, n_theta × n_phi cells.
        """
        to = (np.arange(n_theta) + 0.5) * (HALF_PI / n_theta)
        po = (np.arange(n_phi) + 0.5) * (2 * np.pi / n_phi)
        T, P = np.meshgrid(to, po, indexing="ij")
        c = self.evaluate(theta_i, phi_i, T, P).astype(float)
        dw = np.sin(T) * np.cos(T) * (HALF_PI / n_theta) * (2 * np.pi / n_phi)
        integral = np.tensordot(dw, c, axes=([0, 1], [0, 1])) / np.cos(theta_i)
        white = np.asarray(self.H, float).sum(axis=1)
        return integral / np.where(white > 0, white, np.nan)

    def to_isotropic(self, dphi_nodes=None) -> MeasuredBRDF:
        """Isotropic 3D reduction of a full 4D table: average over φi at each |φo − φi|.

        ``dphi_nodes`` (radians, in [0, π]) default to the φo nodes that lie in [0, π].
        """
        from spectral.brdf.ops import to_isotropic

        return to_isotropic(self, dphi_nodes)

    def fold_reciprocity(self) -> MeasuredBRDF:
        """Average the table with its i/o swap (needs identical θ, φ node sets for i and o)."""
        from spectral.brdf.ops import fold_reciprocity

        return fold_reciprocity(self)

    def with_signals(self, signals: np.ndarray, grid: AngleGrid | None = None, **changes):
        """A copy with new signals (and optionally grid, flags, provenance...)."""
        fields = {k: getattr(self, k) for k in (
            "band_wavelengths", "H", "band_centers_nm", "calibration_scale", "isotropic",
            "reciprocal", "provenance", "name", "format_version")}
        fields.update(changes)
        return MeasuredBRDF(signals=signals, grid=grid or self.grid, **fields)


def _all_inside(ti, pi, to, po, ti_max, to_max) -> bool:
    """Every θi ≤ ti_max, θo ≤ to_max and both φ finite: one compiled pass when numba is
    there (numpy needs four reductions)."""
    from spectral.render import kernels

    if kernels.AVAILABLE and all(a.dtype == np.float64 and a.flags.c_contiguous
                                 for a in (ti, pi, to, po)):
        return bool(kernels.all_inside(ti, pi, to, po, ti_max, to_max))
    return bool(ti.max() <= ti_max and to.max() <= to_max and np.isfinite(pi.sum() + po.sum()))
