"""Published signal-dependent estimators, compared with Wiener in ``bench/estimators.py``.

Each maps signals C (K, N) to spectra (K, M) given the band sensitivities H (N, M),
training reflectances F (T, M) and the camera noise covariance Rn (N, N). They are not a
fixed matrix G (the estimate is nonlinear in c), so the renderer, which folds G into one
3 × N matrix per light group, cannot use them per pixel; a material could use the G of its
mean signal (:func:`adaptive_wiener_matrix`).

* ``adaptive_wiener``: Shen, Cai, Shao, Xin (2007), "Reflectance reconstruction for
  multispectral imaging by adaptive Wiener estimation", Optics Express 15(23), 15545,
  doi:10.1364/OE.15.015545: a first Wiener estimate picks the training spectra nearest to
  it, whose weighted second moment is the prior of a second Wiener estimate;
* ``kernel``: regularised kernel regression (Gaussian kernel on the signals), Heikkinen et
  al. (2007), "Regularized learning framework in the estimation of reflectance spectra from
  camera responses", JOSA A 24(9), 2673, doi:10.1364/JOSAA.24.002673;
* ``sparse``: non-negative sparse coding over the training spectra (non-negative least
  squares keeps few atoms), in the spirit of Parmar, Lansel, Wandell (2008), "Spatio-spectral
  reconstruction of the multispectral datacube using sparse recovery", ICIP,
  doi:10.1109/ICIP.2008.4711795.
"""

from __future__ import annotations

import numpy as np

from spectral.core.errors import SpectralError
from spectral.estimation.priors import second_moment

#: training spectra kept by the adaptive Wiener estimate
ADAPTIVE_NEIGHBOURS = 12
#: ridge of the kernel regression, relative to the kernel's mean diagonal (1)
KERNEL_RIDGE = 1e-3
#: ridge of the sparse coding, relative to the dictionary's mean squared signal
SPARSE_RIDGE = 1e-4


def _wiener(H, R, Rn) -> np.ndarray:
    HR = H @ R
    return np.linalg.solve(HR @ H.T + Rn, HR).T


def adaptive_wiener_matrix(H, signal, training, Rn, neighbours: int = ADAPTIVE_NEIGHBOURS):
    """G (M, N) of one signal (N,): Wiener with the prior of the training spectra nearest
    (RMS over wavelength) to the first, global Wiener estimate, weighted by 1 / distance."""
    H, F = np.asarray(H, float), np.asarray(training, float)
    f0 = _wiener(H, second_moment(F), Rn) @ np.asarray(signal, float)
    d = np.sqrt(np.mean((F - f0) ** 2, axis=1))
    near = np.argsort(d)[: max(1, int(neighbours))]
    w = 1.0 / (d[near] + 1e-3)
    R = (F[near] * w[:, None]).T @ F[near] / w.sum()
    return _wiener(H, R, Rn)


def adaptive_wiener(H, C, training, Rn, neighbours: int = ADAPTIVE_NEIGHBOURS) -> np.ndarray:
    """Spectra (K, M) of signals C (K, N), one adaptive Wiener matrix per signal."""
    C = np.atleast_2d(np.asarray(C, float))
    return np.stack([adaptive_wiener_matrix(H, c, training, Rn, neighbours) @ c for c in C])


def kernel(H, C, training, Rn, ridge: float = KERNEL_RIDGE, width: float | None = None):
    """Gaussian-kernel ridge regression from signals to spectra, trained on H F.

    ``width`` (signal units) defaults to the median distance between training signals;
    the ridge adds the camera noise (mean variance) to the relative ``ridge``.
    """
    H, F = np.asarray(H, float), np.asarray(training, float)
    Ct, C = F @ H.T, np.atleast_2d(np.asarray(C, float))
    d2 = np.sum((Ct[:, None] - Ct[None]) ** 2, axis=-1)
    s2 = float(np.median(d2[d2 > 0])) if width is None else float(width) ** 2
    K = np.exp(-d2 / s2)
    lam = ridge + float(np.mean(np.diag(Rn))) * Ct.shape[1] / s2
    alpha = np.linalg.solve(K + lam * np.eye(K.shape[0]), F)
    k = np.exp(-np.sum((C[:, None] - Ct[None]) ** 2, axis=-1) / s2)
    return k @ alpha


def sparse(H, C, training, Rn, ridge: float = SPARSE_RIDGE) -> np.ndarray:
    """Non-negative combination of training spectra matching each signal (ridge-stabilised)."""
    from scipy.optimize import nnls

    H, F = np.asarray(H, float), np.asarray(training, float)
    D = H @ F.T                                        # (N, T) dictionary in signal space
    lam = np.sqrt(ridge * np.mean(D**2) * D.shape[1])
    A = np.vstack([D, lam * np.eye(D.shape[1])])
    C = np.atleast_2d(np.asarray(C, float))
    pad = np.zeros(D.shape[1])
    coef = np.stack([nnls(A, np.concatenate([c, pad]))[0] for c in C])
    return coef @ F


#: name -> callable(H, C (K, N), training (T, M), Rn (N, N)) -> spectra (K, M)
SIGNAL_ESTIMATORS = {"adaptive_wiener": adaptive_wiener, "kernel": kernel, "sparse": sparse}


def estimate(method: str, H, C, training, Rn) -> np.ndarray:
    """Dispatch to :data:`SIGNAL_ESTIMATORS`."""
    try:
        fn = SIGNAL_ESTIMATORS[method]
    except KeyError:
        raise SpectralError(f"unknown signal estimator {method!r}; known: "
                            f"{', '.join(SIGNAL_ESTIMATORS)}") from None
    return fn(H, C, training, Rn)
