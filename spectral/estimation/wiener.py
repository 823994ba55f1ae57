"""Spectral estimation: matrices G (M, N) with f̂ = G c for band signals c (N,).

Registry :data:`ESTIMATORS` and one dispatcher :func:`estimation_matrix`:

* ``wiener``: G = R Hᵀ (H R Hᵀ + Rn)⁻¹ (prior R, noise Rn);
* ``pinv``: Moore–Penrose pseudo-inverse of H (minimum-norm least squares);
* ``tikhonov``: G = Hᵀ (H Hᵀ + λ I)⁻¹;
* ``pca``: G = B (H B)⁺ with B the k leading eigenvectors of the prior;
* ``colour_fit``: G minimising ΔE00 under booth illuminants over the prior's spectra
  (:mod:`spectral.estimation.colour_fit`; a reflectance-set name or a sample prior).

``prior`` may also be a :class:`spectral.estimation.sample_prior.SamplePrior` (the
spectroradiometer spectra of one material).

Every system is solved with ``np.linalg.solve`` (on the transposed, symmetric system)
or ``lstsq``, never an explicit inverse. When the system is badly conditioned
(condition number above :data:`COND_WARN`: overlapping or duplicate bands, no
noise) the minimum-norm ``lstsq`` solution is used and a :class:`SpectralWarning`
reports the condition number; results stay finite and bounded.
"""

from __future__ import annotations

import warnings

import numpy as np

from spectral.core.errors import SpectralError, SpectralWarning
from spectral.core.wavelengths import WAVELENGTHS
from spectral.estimation.noise import CameraNoise
from spectral.estimation.priors import DEFAULT_PRIOR, leading_basis, prior_covariance

#: condition number of the N × N system above which we warn and use lstsq
COND_WARN = 1e10
#: relative singular-value cut-off of lstsq (below it, directions are dropped)
RCOND = 1e-12
DEFAULT_SIGNAL = 0.5  # mid-scale, for camera-noise models


def wiener_matrix(
    H, prior=DEFAULT_PRIOR, noise=1e-4, wavelengths: np.ndarray = WAVELENGTHS, signal=DEFAULT_SIGNAL
) -> np.ndarray:
    """Wiener estimation matrix G = R Hᵀ (H R Hᵀ + Rn)⁻¹.

    Parameters
    ----------
    H : (N, M) band sensitivities (c = H f).
    prior : prior name (:func:`spectral.prior_covariance`) or (M, M) second-moment matrix.
    noise : noise covariance Rn, in squared signal units: a scalar variance (times I),
        ``"snr:<dB>"`` (variance = mean signal power tr(H R Hᵀ)/N / 10^(dB/10)),
        an (N,) variance vector, an (N, N) matrix, a :class:`CameraNoise` (at ``signal``),
        or a ``(CameraNoise, signal)`` pair.
    wavelengths : (M,) nm.
    signal : scalar or (N,) mean signal (fraction of full scale) for camera noise.

    Returns
    -------
    (M, N) float64.
    """
    H = _check_H(H, wavelengths)
    R = prior_covariance(prior, wavelengths)
    HR = H @ R
    A = HR @ H.T + noise_covariance(noise, H, R, signal)
    # G = R Hᵀ A⁻¹ and A is symmetric, so Gᵀ = A⁻¹ H R: solve A X = H R.
    return _solve_sym(A, HR, "wiener").T


def noise_covariance(noise, H: np.ndarray, R: np.ndarray, signal=DEFAULT_SIGNAL) -> np.ndarray:
    """Rn (N, N) from any of the forms accepted by :func:`wiener_matrix`."""
    n = H.shape[0]
    if isinstance(noise, tuple) and len(noise) == 2 and isinstance(noise[0], CameraNoise):
        noise, signal = noise
    if isinstance(noise, CameraNoise):
        var = np.broadcast_to(noise.variance(signal), (n,))
        return np.diag(var)
    if isinstance(noise, str):
        return np.eye(n) * _snr_variance(noise, H, R)
    Rn = np.asarray(noise, dtype=float)
    if Rn.ndim == 0:
        Rn = np.eye(n) * float(Rn)
    elif Rn.shape == (n,):
        Rn = np.diag(Rn)
    if Rn.shape != (n, n) or not np.all(np.isfinite(Rn)):
        raise SpectralError(
            f"noise covariance must be finite, scalar, ({n},) or ({n}, {n}); got {Rn.shape}"
        )
    if np.any(np.diag(Rn) < 0):
        raise SpectralError(f"noise variance must be >= 0, got min {np.diag(Rn).min():g}")
    return Rn


def _snr_variance(text: str, H: np.ndarray, R: np.ndarray) -> float:
    kind, _, value = text.partition(":")
    try:
        db = float(value)
    except ValueError:
        db = None
    if kind.lower() != "snr" or db is None or not np.isfinite(db):
        raise SpectralError(f"noise string must be 'snr:<dB>', got {text!r}")
    power = float(np.trace(H @ R @ H.T)) / H.shape[0]
    return power / 10.0 ** (db / 10.0)


def pinv_matrix(H, wavelengths: np.ndarray = WAVELENGTHS, **_) -> np.ndarray:
    """Pseudo-inverse G = H⁺ (M, N): the minimum-norm solution of H G = I."""
    H = _check_H(H, wavelengths)
    return _lstsq_inverse(H, "pinv")


def tikhonov_matrix(H, lam: float = 1e-3, wavelengths: np.ndarray = WAVELENGTHS, **_) -> np.ndarray:
    """Tikhonov-regularised inverse G = Hᵀ (H Hᵀ + λ I)⁻¹, λ relative to mean diag(H Hᵀ)."""
    H = _check_H(H, wavelengths)
    if lam < 0:
        raise SpectralError(f"tikhonov: lambda must be >= 0, got {lam:g}")
    HHt = H @ H.T
    A = HHt + lam * np.mean(np.diag(HHt)) * np.eye(H.shape[0])
    return _solve_sym(A, H, "tikhonov").T


def pca_matrix(
    H, prior=DEFAULT_PRIOR, k: int | None = None, wavelengths: np.ndarray = WAVELENGTHS, **_
) -> np.ndarray:
    """Basis estimator G = B (H B)⁺; B: the k (default min(N, 8)) leading prior eigenvectors."""
    H = _check_H(H, wavelengths)
    k = min(H.shape[0], 8) if k is None else int(k)
    if not 1 <= k <= H.shape[1]:
        raise SpectralError(f"pca: k must be in [1, {H.shape[1]}], got {k}")
    B = leading_basis(prior, k, wavelengths)
    return B @ _lstsq_inverse(H @ B, "pca")


def _wiener_entry(
    H, prior=DEFAULT_PRIOR, noise=1e-4, wavelengths=WAVELENGTHS, signal=DEFAULT_SIGNAL, **_
):
    return wiener_matrix(H, prior, noise, wavelengths, signal)


#: illuminants the ``colour_fit`` estimator minimises ΔE00 under (the booth's, by default)
COLOUR_FIT_ILLUMINANTS = ("D65", "A", "FL11")


def _colour_fit_entry(
    H, prior=DEFAULT_PRIOR, noise=1e-4, wavelengths=WAVELENGTHS, signal=DEFAULT_SIGNAL,
    illuminants=COLOUR_FIT_ILLUMINANTS, **_
):
    from spectral.core.illuminants import illuminant
    from spectral.estimation.colour_fit import colour_fit_matrix
    from spectral.estimation.priors import reflectance_set, second_moment
    from spectral.estimation.sample_prior import SamplePrior, pose_spectra

    H, wl = _check_H(H, wavelengths), np.asarray(wavelengths, float)
    if isinstance(prior, SamplePrior):
        F = pose_spectra(prior, wl)
    elif isinstance(prior, str) and not prior.startswith("markov:"):
        F = reflectance_set(prior, wl)
    else:
        raise SpectralError("colour_fit needs training spectra: a reflectance-set name, a CSV "
                            f"path or a sample prior, got {type(prior).__name__}")
    Rn = noise_covariance(noise, H, second_moment(F), signal)
    spds = [illuminant(i, wl) if isinstance(i, str) else np.asarray(i, float) for i in illuminants]
    return colour_fit_matrix(H, F, spds, Rn, wavelengths=wl)


#: method name -> callable(H, **params) -> G (M, N)
ESTIMATORS = {
    "wiener": _wiener_entry,
    "pinv": pinv_matrix,
    "tikhonov": tikhonov_matrix,
    "pca": pca_matrix,
    "colour_fit": _colour_fit_entry,
}


def estimation_matrix(method: str, H, **params) -> np.ndarray:
    """Dispatch to :data:`ESTIMATORS`: G (M, N) for band sensitivities H (N, M)."""
    try:
        estimator = ESTIMATORS[method]
    except KeyError:
        raise SpectralError(
            f"unknown estimator {method!r}; known: {', '.join(ESTIMATORS)}"
        ) from None
    return estimator(H, **params)


def _check_H(H, wavelengths) -> np.ndarray:
    H = np.atleast_2d(np.asarray(H, dtype=float))
    m = np.asarray(wavelengths).size
    if H.ndim != 2 or H.shape[1] != m:
        raise SpectralError(f"H must be (N, {m}) for a {m}-sample grid, got {H.shape}")
    if not np.all(np.isfinite(H)):
        raise SpectralError("H contains NaN or inf")
    return H


def _lstsq_inverse(A: np.ndarray, what: str) -> np.ndarray:
    """Minimum-norm X with A X = I (A⁺), warning when A is ill-conditioned."""
    sv = np.linalg.svd(A, compute_uv=False)
    cond = sv[0] / sv[-1] if sv.size and sv[-1] > 0 else np.inf
    if cond >= COND_WARN:
        _warn_conditioning(what, cond)
    X, *_ = np.linalg.lstsq(A, np.eye(A.shape[0]), rcond=RCOND)
    return X


def _warn_conditioning(what: str, cond: float) -> None:
    warnings.warn(
        f"{what}: system is ill-conditioned (condition number {cond:.3g} > {COND_WARN:.0e}); "
        "using the minimum-norm least-squares solution",
        SpectralWarning,
        stacklevel=4,
    )


def _solve_sym(A: np.ndarray, B: np.ndarray, what: str) -> np.ndarray:
    """Solve A X = B (A symmetric PSD, N × N); lstsq with a warning when ill-conditioned."""
    cond = np.linalg.cond(A) if A.size else 1.0
    if np.isfinite(cond) and cond < COND_WARN:
        return np.linalg.solve(A, B)
    _warn_conditioning(what, cond)
    X, *_ = np.linalg.lstsq(A, B, rcond=RCOND)
    return X


def simulate_signals(
    H, reflectances, noise: CameraNoise | None, rng: np.random.Generator
) -> np.ndarray:
    """Signals c = H f + Gaussian camera noise, (K, N), for reflectances (K, M)."""
    c = np.atleast_2d(np.asarray(reflectances, dtype=float)) @ np.asarray(H, dtype=float).T
    if noise is None:
        return c
    return c + rng.standard_normal(c.shape) * np.sqrt(noise.variance(c))


def estimate_error(
    reflectances,
    estimates,
    illuminant,
    wavelengths: np.ndarray = WAVELENGTHS,
    observer: str | None = None,
) -> dict:
    """Colour and spectral error of estimated reflectances (K, M) against the true ones (K, M).

    Returns
    -------
    dict(mean_dE00, max_dE00, rms): CIEDE2000 under the illuminant ((M,) or a spec; CIE
    1931 2° unless ``observer``), rms reflectance error over samples and wavelengths.
    """
    from spectral.core import colorimetry
    from spectral.core.illuminants import illuminant as load_illuminant

    F, F_hat = (
        np.atleast_2d(np.asarray(reflectances, float)),
        np.atleast_2d(np.asarray(estimates, float)),
    )
    S = (
        load_illuminant(illuminant, wavelengths)
        if isinstance(illuminant, str)
        else np.asarray(illuminant, float)
    )
    obs = colorimetry.DEFAULT_OBSERVER if observer is None else observer
    white = colorimetry.illuminant_white_XYZ(S, wavelengths, obs)
    dE = colorimetry.delta_E00_XYZ(
        colorimetry.reflectance_to_XYZ(F, S, wavelengths, obs),
        colorimetry.reflectance_to_XYZ(F_hat, S, wavelengths, obs),
        white,
    )
    return {
        "mean_dE00": float(np.mean(dE)),
        "max_dE00": float(np.max(dE)),
        "rms": float(np.sqrt(np.mean((F_hat - F) ** 2))),
    }


def training_error(
    G,
    H,
    reflectances,
    illuminant,
    wavelengths: np.ndarray = WAVELENGTHS,
    observer: str | None = None,
) -> dict:
    """Noise-free error of G on known reflectances (the GUI shows it).

    Parameters
    ----------
    G : (M, N) estimation matrix; H : (N, M) sensitivities.
    reflectances : (K, M) reflectances, or a reflectance-set name (:mod:`spectral.estimation.priors`).
    illuminant : (M,) SPD or an illuminant spec (:func:`spectral.illuminant`).

    Returns
    -------
    dict(mean_dE00, max_dE00, rms), see :func:`estimate_error`.
    """
    from spectral.estimation.priors import reflectance_set

    F = (
        reflectance_set(reflectances, wavelengths)
        if isinstance(reflectances, str)
        else np.atleast_2d(np.asarray(reflectances, dtype=float))
    )
    F_hat = (F @ np.asarray(H, float).T) @ np.asarray(G, float).T
    return estimate_error(F, F_hat, illuminant, wavelengths, observer)
