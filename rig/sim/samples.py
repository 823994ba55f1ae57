"""Virtual samples: what the simulated camera and spectroradiometer look at.

A :class:`VirtualSample` is anything with ``brdf(wi, wo, wavelengths) -> (..., M)`` in sr⁻¹,
``wi``/``wo`` unit vectors (..., 3) in the sample frame (z = normal, x = tangent), both
pointing away from the surface. The analytic materials are the spectral core's models
(``spectral.analytic``: Lambertian, AnisotropicSatin, GlossyPlastic, Metal), wrapped, not
re-implemented. :func:`sample_from_spec` builds one from a short text such as
``"red-satin"``, ``"lambert:0.5"`` or ``"spectralon"``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from rig.errors import RigError
from rig.white_reference import SPECTRALON_FILE, spectralon_reflectance  # noqa: F401 (re-export)
from spectral import analytic


@runtime_checkable
class VirtualSample(Protocol):
    def brdf(self, wi: np.ndarray, wo: np.ndarray, wavelengths: np.ndarray) -> np.ndarray:
        """Spectral BRDF (..., M) sr⁻¹ for directions (..., 3) and wavelengths (M,) nm."""


class CallableSample:
    """Adapter: any ``fn(wi, wo, wavelengths) -> (..., M)`` becomes a sample."""

    def __init__(self, fn: Callable, name: str = "callable"):
        self.fn, self.name = fn, name

    def brdf(self, wi, wo, wavelengths) -> np.ndarray:
        wl = np.asarray(wavelengths, float)
        f = np.asarray(self.fn(np.asarray(wi, float), np.asarray(wo, float), wl), float)
        lead = np.broadcast_shapes(np.shape(wi)[:-1], np.shape(wo)[:-1])
        return np.broadcast_to(f, (*lead, wl.size))

    def __repr__(self) -> str:
        return f"CallableSample({self.name})"


class LambertSample(CallableSample):
    """Ideal diffuser f = ρ(λ)/π: ρ a constant, an (M,) array on the call grid, a callable
    of λ, or a measured curve given as ``(wavelengths_nm, values)`` (linearly interpolated)."""

    def __init__(self, reflectance=0.5, name: str = "lambert"):
        if isinstance(reflectance, tuple) and len(reflectance) == 2:
            src_wl, src = (np.asarray(a, float) for a in reflectance)
            self.reflectance = lambda wl: np.interp(wl, src_wl, src)
        else:
            self.reflectance = reflectance
        super().__init__(analytic.Lambertian(self.reflectance), name)


class TabulatedSample:
    """Adapter for a tabulated spectral BRDF, linearly interpolated in angle and wavelength.

    Parameters
    ----------
    wavelengths : (M,) nm of the table.
    table : array (n1, ..., nk, M) sr⁻¹ on ``grid``.
    grid : mapping of axis name -> 1-D angles in degrees, in table order; either
        ``theta_i, phi_i, theta_o, phi_o`` (anisotropic) or ``theta_i, theta_o, phi_d``
        (isotropic, ``phi_d = phi_o - phi_i`` folded to [0, 180]).
    """

    FULL = ("theta_i", "phi_i", "theta_o", "phi_o")
    ISO = ("theta_i", "theta_o", "phi_d")

    def __init__(self, wavelengths, table, grid: Mapping[str, np.ndarray]):
        self.axes = tuple(grid)
        if self.axes not in (self.FULL, self.ISO):
            raise RigError(f"tabulated sample: grid axes must be {self.FULL} or {self.ISO}, "
                           f"got {self.axes}")
        self.wavelengths = np.asarray(wavelengths, float)
        table = np.asarray(table, float)
        expected = (*(len(grid[a]) for a in self.axes), self.wavelengths.size)
        if table.shape != expected:
            raise RigError(f"tabulated sample: table shape {table.shape}, expected {expected}")
        self._interp = RegularGridInterpolator([np.asarray(grid[a], float) for a in self.axes],
                                               table, bounds_error=False, fill_value=None)

    def brdf(self, wi, wo, wavelengths) -> np.ndarray:
        wi, wo = np.broadcast_arrays(np.asarray(wi, float), np.asarray(wo, float))
        ti, pi_ = _angles_deg(wi)
        to, po = _angles_deg(wo)
        if self.axes == self.FULL:
            pts = np.stack([ti, pi_, to, po], axis=-1)
        else:
            dphi = np.abs((po - pi_ + 180.0) % 360.0 - 180.0)
            pts = np.stack([ti, to, dphi], axis=-1)
        lead = pts.shape[:-1]
        f = np.maximum(self._interp(pts.reshape(-1, pts.shape[-1])), 0.0)
        f = f.reshape(*lead, self.wavelengths.size)
        below = (wi[..., 2] <= 0) | (wo[..., 2] <= 0)
        f = np.where(below[..., None], 0.0, f)
        return _interp_last(np.asarray(wavelengths, float), self.wavelengths, f)


class AnalyticSample(CallableSample):
    """A ``spectral.analytic`` model (callable ``model(wi, wo, wavelengths)``) as a sample."""

    def __init__(self, model, name: str | None = None):
        fn = model.brdf if hasattr(model, "brdf") else model
        super().__init__(fn, name or type(model).__name__)
        self.model = model


def _interp_last(x_new: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """np.interp along the last axis of y (..., K), clamped at the ends, vectorised."""
    if x.size == 1:
        return np.broadcast_to(y, (*y.shape[:-1], x_new.size)).copy()
    i = np.clip(np.searchsorted(x, x_new) - 1, 0, x.size - 2)
    t = np.clip((x_new - x[i]) / (x[i + 1] - x[i]), 0.0, 1.0)
    return y[..., i] * (1.0 - t) + y[..., i + 1] * t


def _angles_deg(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    theta = np.degrees(np.arccos(np.clip(w[..., 2], -1.0, 1.0)))
    phi = np.degrees(np.arctan2(w[..., 1], w[..., 0])) % 360.0
    return theta, phi


def spectralon() -> LambertSample:
    """The white reference: a Lambertian with Spectralon's measured reflectance (~0.99)."""
    return LambertSample(spectralon_reflectance(), name="spectralon")


#: name -> factory of the built-in virtual samples
SAMPLES: dict[str, Callable[[], VirtualSample]] = {
    "red-satin": lambda: AnalyticSample(analytic.AnisotropicSatin(), "red-satin"),
    "plastic": lambda: AnalyticSample(analytic.GlossyPlastic(), "plastic"),
    "gold": lambda: AnalyticSample(analytic.Metal(), "gold"),
    "copper": lambda: AnalyticSample(analytic.Metal(f0=analytic.copper_f0), "copper"),
    "spectralon": spectralon,
}


def sample_from_spec(spec: str) -> VirtualSample:
    """Build a virtual sample from a short text.

    ``"red-satin"``, ``"plastic"``, ``"gold"``, ``"copper"``, ``"spectralon"`` (see
    :data:`SAMPLES`); ``"lambert:<r>"`` a constant reflectance r in [0, 1];
    ``"lambert:<file>"`` a two-column CSV (nm, reflectance).
    """
    name, _, arg = spec.partition(":")
    if name == "lambert":
        return _lambert(arg or "0.5")
    if name in SAMPLES and not arg:
        return SAMPLES[name]()
    raise RigError(f"unknown sample {spec!r}; known: {sorted(SAMPLES)} or lambert:<reflectance>")


def _lambert(arg: str) -> LambertSample:
    try:
        r = float(arg)
    except ValueError:
        path = Path(arg)
        if not path.is_file():
            raise RigError(f"lambert sample: {arg!r} is neither a number nor a file") from None
        data = np.loadtxt(path, delimiter=",", comments="#")
        return LambertSample((data[:, 0], data[:, 1]), name=f"lambert:{path.name}")
    if not 0.0 <= r <= 1.0:
        raise RigError(f"lambert sample: reflectance must be in [0, 1], got {r}")
    return LambertSample(r, name=f"lambert:{r:g}")
