"""Priors for spectral estimation: second-moment matrices of reflectance sets.

Every prior is the (M, M) *second-moment* (correlation) matrix R = E[f fᵀ] =
Fᵀ F / K of K training reflectances F (K, M), not the mean-removed covariance:
the Wiener estimator G = R Hᵀ (H R Hᵀ + Rn)⁻¹ without an offset term needs E[f fᵀ]
(the mean is part of what it estimates).

Names (:func:`prior_names`, used by the GUI):

* reflectance sets shipped with colour-science (:data:`REFLECTANCE_SETS`):
  ``ohta`` (ColorChecker N Ohta, 24), ``babelcolor`` (BabelColor ColorChecker
  average, 24), ``iso17321`` (ISO 17321-1 ColorChecker, 24), ``pmc`` (colour's PMC
  chart, 30), ``tcs`` (CIE 13.3 test colour samples TCS01–14), ``tcs2024``
  (CIE 2024, 15), ``vs`` (NIST CQS 9.0 VS1–15). colour-science ships no Munsell
  reflectance spectra, so there is no Munsell prior. Sets not covering the grid
  are extended by holding their end values (babelcolor and pmc end at 730 and
  700 nm, where the CMFs are below 1 % of their peak);
* combinations ``a+b`` (the union of the sets);
* ``markov:<rho>``: first-order Markov, R_ij = σ² ρ^|i−j| (ρ per grid sample,
  σ² = :data:`MARKOV_SCALE`, close to the mean E[f²] of the Ohta set);
* a path to a CSV of training reflectances: wavelength in the first column, one
  reflectance per further column (0–1), header row optional.
"""

from __future__ import annotations

import os
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np

from spectral.core.errors import SpectralError, SpectralWarning
from spectral.core.wavelengths import WAVELENGTHS, resample

MARKOV_SCALE = 0.15
DEFAULT_PRIOR = "ohta"


def _sds(collection) -> list[tuple[np.ndarray, np.ndarray]]:
    """(wavelengths, values) per sample: samples of one set may differ in range."""
    return [
        (np.asarray(sd.wavelengths, float), np.asarray(sd.values, float))
        for sd in collection.values()
    ]


def _colourchecker(name: str):
    def load():
        import colour

        return _sds(colour.SDS_COLOURCHECKERS[name])

    return load


def _quality(dataset: str, name: str):
    def load():
        from colour.quality import datasets

        return _sds(getattr(datasets, dataset)[name])

    return load


#: reflectance set name -> loader returning a list of (wavelengths (K,), reflectance (K,))
REFLECTANCE_SETS = {
    "ohta": _colourchecker("ColorChecker N Ohta"),
    "babelcolor": _colourchecker("BabelColor Average"),
    "iso17321": _colourchecker("ISO 17321-1"),
    "pmc": _colourchecker("PMC"),
    "tcs": _quality("SDS_TCS", "CIE 1995"),
    "tcs2024": _quality("SDS_TCS", "CIE 2024"),
    "vs": _quality("SDS_VS", "NIST CQS 9.0"),
}


def reflectance_set(name: str, wavelengths: np.ndarray = WAVELENGTHS) -> np.ndarray:
    """Training reflectances of a named set, ``a+b`` union, or CSV path.

    Returns
    -------
    (S, M) float64 reflectances on ``wavelengths`` (a fresh copy).
    """
    wl = np.asarray(wavelengths, dtype=float)
    return _reflectances(str(name), tuple(wl.tolist())).copy()


@lru_cache(maxsize=64)
def _reflectances(name: str, grid: tuple[float, ...]) -> np.ndarray:
    wl = np.asarray(grid)
    if name in REFLECTANCE_SETS:
        with warnings.catch_warnings():  # documented end-value extension of built-in sets
            warnings.simplefilter("ignore", SpectralWarning)
            return np.stack(
                [
                    resample(src_wl, values, wl, what=f"reflectance set {name!r}")
                    for src_wl, values in REFLECTANCE_SETS[name]()
                ]
            )
    if os.path.isfile(name):
        from spectral.core.spectra_io import read_multicolumn_csv

        _, src_wl, values = read_multicolumn_csv(name)
        return resample(src_wl, values, wl, what=f"training reflectances {Path(name).name}")
    if "+" in name:
        return np.vstack([_reflectances(part.strip(), grid) for part in name.split("+")])
    raise SpectralError(
        f"unknown reflectance set {name!r}; known: {', '.join(REFLECTANCE_SETS)}, "
        "combinations 'a+b', or a CSV file path"
    )


def second_moment(reflectances: np.ndarray) -> np.ndarray:
    """R = Fᵀ F / K of reflectances F (K, M) -> (M, M)."""
    F = np.atleast_2d(np.asarray(reflectances, dtype=float))
    return F.T @ F / F.shape[0]


def markov(
    rho: float, wavelengths: np.ndarray = WAVELENGTHS, scale: float = MARKOV_SCALE
) -> np.ndarray:
    """First-order Markov prior σ² ρ^|i−j| (M, M), ρ in [0, 1) per grid sample."""
    if not 0.0 <= rho < 1.0:
        raise SpectralError(f"markov prior: rho must be in [0, 1), got {rho:g}")
    idx = np.arange(np.asarray(wavelengths).size)
    return scale * rho ** np.abs(idx[:, None] - idx[None, :])


def _set_prior(name: str):
    return lambda wavelengths=WAVELENGTHS: second_moment(reflectance_set(name, wavelengths))


#: prior name -> callable(wavelengths) -> (M, M) second-moment matrix
PRIORS = {name: _set_prior(name) for name in REFLECTANCE_SETS}
PRIORS["ohta+tcs"] = _set_prior("ohta+tcs")
PRIORS["ohta+tcs+vs"] = _set_prior("ohta+tcs+vs")
PRIORS["markov:0.99"] = lambda wavelengths=WAVELENGTHS: markov(0.99, wavelengths)


#: the prior made of a material's own spectroradiometer spectra (its ``sample_prior``);
#: resolved per material by the application, not by :func:`prior_covariance`
SAMPLE_PRIOR = "sample"


def prior_names() -> list[str]:
    """Prior names for the GUI (registry keys, then :data:`SAMPLE_PRIOR`; ``markov:<rho>``,
    ``a+b``, CSV paths work too)."""
    return list(PRIORS) + [SAMPLE_PRIOR]


def prior_covariance(name, wavelengths: np.ndarray = WAVELENGTHS) -> np.ndarray:
    """Second-moment matrix of a prior given by name, ``markov:<rho>``, ``a+b``, CSV path, array
    or :class:`spectral.estimation.sample_prior.SamplePrior`.

    Returns
    -------
    (M, M) float64, symmetric positive semi-definite.
    """
    wl = np.asarray(wavelengths, dtype=float)
    if hasattr(name, "second_moment"):     # a SamplePrior (spectral.estimation.sample_prior)
        return name.second_moment(wl)
    if not isinstance(name, (str, os.PathLike)):
        R = np.asarray(name, dtype=float)
        if R.shape != (wl.size, wl.size) or not np.all(np.isfinite(R)):
            raise SpectralError(
                f"prior matrix must be finite, shape {(wl.size, wl.size)}, got {R.shape}"
            )
        return R
    key = os.fspath(name)
    if key == SAMPLE_PRIOR:
        raise SpectralError("prior 'sample' is a material's own spectra: pass its SamplePrior "
                            "(MeasuredBRDF.sample_prior), or choose a material that has one")
    if key in PRIORS:
        return PRIORS[key](wl)
    if key.startswith("markov:"):
        try:
            rho = float(key.partition(":")[2])
        except ValueError as exc:
            raise SpectralError(f"markov prior: {key!r} is not 'markov:<rho>'") from exc
        return markov(rho, wl)
    return second_moment(reflectance_set(key, wl))


def leading_basis(prior, k: int, wavelengths: np.ndarray = WAVELENGTHS) -> np.ndarray:
    """The k leading eigenvectors (M, k) of a prior's second-moment matrix."""
    R = prior_covariance(prior, wavelengths)
    values, vectors = np.linalg.eigh(R)
    order = np.argsort(values)[::-1][: int(k)]
    return vectors[:, order]
