"""The K light groups of a render and the data that relights them, as one value.

Per light group g the render keeps the N-band camera signal c_g (H, W, N); with the
estimation matrix G (M, N), the group's illuminant S_g (M,), its factor f_g and the
exposure, the spectral radiance is (:func:`spectral.spectral_radiance`, DESIGN.md)

    v(λ) = Σ_g f_g · k_g · S_g(λ) · (G c_g)(λ),   k_g = π · exposure · 100 / (Δλ Σ_λ ȳ(λ) S_g(λ)).

:class:`SpectralGroups` holds exactly that, checked; :mod:`spectral.io.exr_groups` stores it
in a spectral OpenEXR so that an outside tool can relight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from spectral.core.colorimetry import DEFAULT_OBSERVER, OBSERVERS, cmfs
from spectral.core.errors import SpectralError
from spectral.core.wavelengths import grid_step
from spectral.render.relight import exposure_constant, spectral_radiance


@dataclass(frozen=True, eq=False)  # arrays: compare fields, not objects
class LightGroupBands:
    """One light group: its band image c (H, W, N), illuminant name and SPD (M,), factor f."""

    name: str
    bands: np.ndarray
    illuminant: str
    spd: np.ndarray
    factor: float = 1.0


@dataclass(frozen=True, eq=False)  # arrays: compare fields, not objects
class SpectralGroups:
    """The K light groups of a render and the data that relights them.

    Parameters
    ----------
    groups : light groups, in order; names distinct, band images of one shape (H, W, N).
    G : (M, N) estimation matrix (band signal -> spectral radiance factor).
    wavelengths : (M,) nm, the regular render grid.
    band_centers_nm : (N,) nominal band centres.
    exposure : > 0, white at normal incidence -> Y = 100 · exposure.
    observer : key of :data:`spectral.colorimetry.OBSERVERS` (its ȳ sets k_g).
    """

    groups: tuple
    G: np.ndarray
    wavelengths: np.ndarray
    band_centers_nm: np.ndarray
    exposure: float = 1.0
    observer: str = DEFAULT_OBSERVER

    def __post_init__(self):
        put = object.__setattr__
        put(self, "wavelengths", finite_array(self.wavelengths, (None,), "wavelengths"))
        m = self.wavelengths.size
        grid_step(self.wavelengths)
        put(self, "G", finite_array(self.G, (m, None), "G"))
        n = self.G.shape[1]
        put(self, "band_centers_nm", finite_array(self.band_centers_nm, (n,), "band_centers_nm"))
        put(self, "exposure", _positive(self.exposure, "exposure"))
        if self.observer not in OBSERVERS:
            raise SpectralError(f"observer: expected one of {', '.join(OBSERVERS)}, got {self.observer!r}")
        put(self, "groups", tuple(_checked_group(g, m, n) for g in self.groups))
        self._check_groups()

    def _check_groups(self) -> None:
        if not self.groups:
            raise SpectralError("groups: expected at least one light group")
        names = [g.name for g in self.groups]
        if len(set(names)) != len(names):
            raise SpectralError(f"groups: expected distinct names, got {names}")
        shapes = {g.bands.shape for g in self.groups}
        if len(shapes) != 1:
            raise SpectralError(f"groups: band images must share one shape, got {sorted(shapes)}")

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the band images."""
        return self.groups[0].bands.shape[:2]

    def ybar(self) -> np.ndarray:
        """(M,) ȳ of the observer on the grid."""
        return np.array(cmfs(self.wavelengths, self.observer)[:, 1])

    def exposure_constant(self, group: LightGroupBands) -> float:
        """k_g = π · exposure · 100 / (Δλ Σ ȳ S_g) (:func:`spectral.exposure_constant`)."""
        return exposure_constant(group.spd, self.wavelengths, self.observer, self.exposure)

    def spectral_radiance(self) -> np.ndarray:
        """v = Σ_g f_g k_g S_g ⊙ (G c_g), (H, W, M) float32, summed in float64 as the pipeline does."""
        out = None
        for g in self.groups:
            v = spectral_radiance(g.bands, self.G, g.spd, self.wavelengths, self.observer,
                                  self.exposure) * g.factor
            out = v if out is None else out + v
        return out.astype(np.float32)


def finite_array(value, shape: tuple, what: str, dtype=np.float64) -> np.ndarray:
    """``value`` as a finite ``dtype`` array of ``shape`` (None: any length)."""
    want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + (",)" if len(shape) == 1 else ")")
    try:
        arr = np.asarray(value)
    except ValueError:  # ragged nested lists
        raise SpectralError(f"{what}: expected a {want} array of numbers, got ragged lists") from None
    if arr.dtype.kind not in "iuf" or arr.ndim != len(shape) or any(
            n is not None and got != n for got, n in zip(arr.shape, shape, strict=True)):
        raise SpectralError(f"{what}: expected a {want} array of numbers, got "
                            f"{arr.dtype.kind!r} array of shape {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=dtype)
    if not np.all(np.isfinite(arr)):
        raise SpectralError(f"{what}: expected finite numbers, got NaN or inf")
    return arr


def _positive(value, what: str, allow_zero: bool = False) -> float:
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        want = "a finite number ≥ 0" if allow_zero else "a finite number > 0"
        raise SpectralError(f"{what}: expected {want}, got {value!r}")
    return float(value)


def _checked_group(g: LightGroupBands, m: int, n: int) -> LightGroupBands:
    if not isinstance(g, LightGroupBands):
        raise SpectralError(f"groups: expected LightGroupBands, got {type(g).__name__}")
    if not isinstance(g.name, str) or not g.name:
        raise SpectralError(f"a light group name must be a non-empty string, got {g.name!r}")
    what = f"group {g.name!r}"
    bands = np.asarray(g.bands)
    if bands.ndim != 3 or bands.shape[2] != n or bands.dtype.kind not in "iuf":
        raise SpectralError(f"{what}: bands must be an (H, W, {n}) array, got shape {bands.shape}")
    if not isinstance(g.illuminant, str):
        raise SpectralError(f"{what}: illuminant must be a string, got {g.illuminant!r}")
    return LightGroupBands(g.name, np.ascontiguousarray(bands, dtype=np.float32), g.illuminant,
                           finite_array(g.spd, (m,), f"{what} spd"),
                           _positive(g.factor, f"{what} factor", allow_zero=True))
