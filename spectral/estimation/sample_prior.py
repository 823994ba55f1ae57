"""Sample priors: the measured spectra of one material as the prior of its estimation matrix.

A spectroradiometer reads the sample at a few poses (diffuse and specular, see
:func:`rig.spectro_reduce.sample_prior`); their radiance factors β_p(λ) = π f_p(λ) span
what that material's band signals can come from: the body colour, and the body colour
plus a near-neutral surface reflection. Under a spiky illuminant (FL11) the colour
depends on β at three narrow lines the 20 nm bands blur; a generic prior (ColorChecker)
guesses the in-band shape, the sample prior knows it.

The prior matrix mixes the sample's second moment with a little of a generic prior,

    R = (1 − w) (Bᵀ B / P + diag(σ²)) + w · (tr R_s / tr R_g) R_g,

B (P, M) the pose spectra on the grid, each scaled to the mean :data:`SHAPE_SCALE` (the
prior models spectral *shape*: the level of a signal comes from the angles, and without
the scaling a dark body colour beside a bright specular pose would be shrunk towards the
specular one), σ² (M,) the variance of the readings (the noise model of the spectra:
repeats, photon noise) scaled alike, R_g the generic prior scaled to the same trace.
``w`` (default :data:`DEFAULT_MIX` = 0: the reading variance already makes R definite)
lets in signals the poses did not see (a pose-dependent tint), at the price of the noise
suppression that makes the sample prior worth having.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from spectral.core.errors import SpectralError
from spectral.core.wavelengths import WAVELENGTHS, resample
from spectral.estimation.priors import DEFAULT_PRIOR, prior_covariance

#: weight of the generic prior in a sample prior (trace-normalised)
DEFAULT_MIX = 0.0
#: mean radiance factor every pose spectrum is scaled to (≈ √E[f²] of the ColorChecker)
SHAPE_SCALE = 0.4
#: radiance factors above this are refused (a mirror-like specular pose, a calibration fault)
MAX_RADIANCE_FACTOR = 1e3


@dataclasses.dataclass(frozen=True)
class SamplePrior:
    """Spectra of one sample that become the prior of its G.

    Attributes
    ----------
    wavelengths : (K,) nm, the instrument's grid, increasing
    spectra : (P, K) radiance factor β = π f per pose (1 = white Lambertian), ≥ 0
    angles : (P, 4) theta_i, phi_i, theta_o, phi_o of the poses, radians
    variance : (K,) variance of a reading of β (the spectra's noise model), ≥ 0
    generic : name of the generic prior mixed in (:func:`spectral.prior_covariance`)
    mix : its weight w in [0, 1]
    """

    wavelengths: np.ndarray
    spectra: np.ndarray
    angles: np.ndarray
    variance: np.ndarray
    generic: str = DEFAULT_PRIOR
    mix: float = DEFAULT_MIX

    def __post_init__(self):
        check_sample_prior(self, "sample prior")

    def second_moment(self, wavelengths: np.ndarray = WAVELENGTHS) -> np.ndarray:
        """R (M, M) on ``wavelengths``: :func:`sample_prior_matrix`."""
        return sample_prior_matrix(self, wavelengths)


def check_sample_prior(p: SamplePrior, source: str) -> None:
    """Raise SpectralError naming ``source``, the field and the expectation."""
    wl, B = np.asarray(p.wavelengths, float), np.asarray(p.spectra, float)
    if wl.ndim != 1 or wl.size < 2 or np.any(np.diff(wl) <= 0):
        raise SpectralError(f"{source}: wavelengths must be (K,) increasing, K >= 2")
    if B.ndim != 2 or B.shape[1] != wl.size or B.shape[0] < 1:
        raise SpectralError(f"{source}: spectra must be (P, {wl.size}), got {B.shape}")
    if not np.all(np.isfinite(B)) or B.min() < 0 or B.max() > MAX_RADIANCE_FACTOR:
        raise SpectralError(f"{source}: spectra must be finite radiance factors in "
                            f"[0, {MAX_RADIANCE_FACTOR:g}]")
    if np.asarray(p.angles, float).shape != (B.shape[0], 4):
        raise SpectralError(f"{source}: angles must be ({B.shape[0]}, 4), "
                            f"got {np.asarray(p.angles).shape}")
    var = np.asarray(p.variance, float)
    if var.shape != wl.shape or not np.all(np.isfinite(var)) or np.any(var < 0):
        raise SpectralError(f"{source}: variance must be ({wl.size},), finite, >= 0")
    if not 0.0 <= float(p.mix) <= 1.0:
        raise SpectralError(f"{source}: mix must be in [0, 1], got {p.mix!r}")


def from_spectra(spectra, wavelengths=WAVELENGTHS, angles=None, variance=None,
                 **kwargs) -> SamplePrior:
    """A :class:`SamplePrior` from (P, K) or (K,) radiance factors (angles default 0)."""
    B = np.atleast_2d(np.asarray(spectra, float))
    wl = np.asarray(wavelengths, float)
    angles = np.zeros((B.shape[0], 4)) if angles is None else angles
    variance = np.zeros(wl.size) if variance is None else variance
    return SamplePrior(wl, B, np.asarray(angles, float), np.asarray(variance, float), **kwargs)


def pose_spectra(prior: SamplePrior, wavelengths: np.ndarray = WAVELENGTHS) -> np.ndarray:
    """The pose spectra (P, M) resampled onto ``wavelengths``."""
    return resample(prior.wavelengths, prior.spectra, np.asarray(wavelengths, float),
                    what="sample prior spectra")


def sample_prior_matrix(prior: SamplePrior, wavelengths: np.ndarray = WAVELENGTHS) -> np.ndarray:
    """Second-moment matrix R (M, M) of a sample prior (module docstring).

    Returns
    -------
    (M, M) float64, symmetric positive semi-definite (definite when ``mix`` > 0).
    """
    wl = np.asarray(wavelengths, float)
    B = pose_spectra(prior, wl)
    level = np.maximum(B.mean(axis=1, keepdims=True), 1e-6)
    var = resample(prior.wavelengths, prior.variance, wl, what="sample prior variance")
    var = np.clip(var, 0.0, None) * float(np.mean((SHAPE_SCALE / level) ** 2))
    B = B * (SHAPE_SCALE / level)
    R_s = B.T @ B / B.shape[0] + np.diag(var)
    w = float(prior.mix)
    if w == 0.0:
        return R_s
    R_g = prior_covariance(prior.generic, wl)
    return (1.0 - w) * R_s + w * (np.trace(R_s) / np.trace(R_g)) * R_g


def union(priors, generic: str | None = None, mix: float | None = None) -> SamplePrior:
    """One sample prior holding the poses of several (a scene's materials share one G).

    The spectra go onto the first prior's grid; the variance is the largest of the parts.
    """
    priors = list(priors)
    if not priors:
        raise SpectralError("union of sample priors: no prior given")
    wl = np.asarray(priors[0].wavelengths, float)
    spectra = np.vstack([pose_spectra(p, wl) for p in priors])
    angles = np.vstack([np.asarray(p.angles, float) for p in priors])
    var = np.max([resample(p.wavelengths, p.variance, wl, what="sample prior variance")
                  for p in priors], axis=0)
    return SamplePrior(wl, np.clip(spectra, 0.0, None), angles, np.clip(var, 0.0, None),
                       generic or priors[0].generic,
                       priors[0].mix if mix is None else mix)
