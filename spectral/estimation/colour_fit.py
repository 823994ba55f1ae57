"""Illuminant-aware estimation: G minimising the colour error under chosen illuminants.

For weighted training spectra {f_k, ω_k} (a prior as samples), signals c_k = H f_k and
camera noise Rn, G minimises

    Σ_k ω_k [ ‖Q_k (G c_k − f_k)‖² + tr(Q_k G Rn Gᵀ Q_kᵀ)
              + μ (‖G c_k − f_k‖² + tr(G Rn Gᵀ)) ],

Q_k = Σ_j (D_k,j T_j) stacked over the illuminants j: T_j (3, M) the XYZ of a reflectance
under illuminant j, D_k,j (3, 3) the local CIEDE2000 metric at f_k's colour (CIELAB
Jacobian, the chroma and hue axes rotated and divided by S_C, S_H, lightness by S_L).
The first term is ΔE00² to first order, the μ term keeps the spectrum (spectral probe,
export); μ is relative to the mean tr(Q_kᵀ Q_k) / M.

Why a *local* metric: the linear minimum-mean-square estimate of any linear function of f
is that function of the Wiener estimate, so with one fixed Q for every sample this estimator
*is* Wiener (tested); only the colour-dependent weighting of ΔE00 (dark and neutral colours
weigh more) can move it, and it then trades spectral error for colour error under the
chosen illuminants.

The normal equations Σ_k ω_k P_k G (c_k c_kᵀ + Rn) = Σ_k ω_k P_k f_k c_kᵀ,
P_k = Q_kᵀ Q_k + μ' I, have their solution in V = span{f_k} + range(T_jᵀ) (the component
of G outside V is forced to zero by the μ' I term), so G = B Γ with B an orthonormal basis
of V: a (d N)² system, d ≤ K + 3 J, independent of the wavelength grid.

References
----------
Shen, H.-L. et al. (2007). Reflectance reconstruction for multispectral imaging by adaptive
Wiener estimation. Optics Express 15(23), 15545. doi:10.1364/OE.15.015545 (the local idea).
Luo, M. R., Cui, G., Rigg, B. (2001). The development of the CIE 2000 colour-difference
formula: CIEDE2000. Color Res. Appl. 26(5), 340. doi:10.1002/col.1049
"""

from __future__ import annotations

import numpy as np

from spectral.core import colorimetry
from spectral.core.errors import SpectralError
from spectral.core.wavelengths import WAVELENGTHS, grid_step

#: default relative weight μ of the spectral term
DEFAULT_SPECTRAL_WEIGHT = 0.01
_EPS = (6.0 / 29.0) ** 3


def xyz_matrix(illuminant_spd, wavelengths=WAVELENGTHS, observer=None) -> np.ndarray:
    """T (3, M): XYZ (white Y = 100) of a reflectance under an SPD (M,), XYZ = T f."""
    obs = colorimetry.DEFAULT_OBSERVER if observer is None else observer
    S = np.asarray(illuminant_spd, float)
    k = colorimetry.white_normalisation(S, wavelengths, obs)
    A = colorimetry.cmfs(wavelengths, obs)
    return (k * grid_step(wavelengths)) * (A * S[:, None]).T


def delta_E00_metric(XYZ, white_XYZ) -> np.ndarray:
    """Local CIEDE2000 metric D (..., 3, 3): ΔE00 ≈ ‖D ΔXYZ‖ near ``XYZ`` (..., 3).

    CIELAB Jacobian (CIE 15:2004), a* stretched by 1 + G of the colour's own chroma (G held
    constant), (Δa', Δb) rotated onto chroma and hue, divided by S_L, S_C, S_H (with the hue
    function T); the rotation term R_T (blues near h = 275°) is left out.
    """
    white = np.asarray(white_XYZ, float)
    t = np.asarray(XYZ, float) / white
    fp = np.where(t > _EPS, np.cbrt(np.maximum(t, _EPS)) ** -2 / 3.0, (29.0 / 6.0) ** 2 / 3.0) / white
    f = np.where(t > _EPS, np.cbrt(np.maximum(t, 0.0)), t * (29.0 / 6.0) ** 2 / 3.0 + 4.0 / 29.0)
    L, a, b = 116.0 * f[..., 1] - 16.0, 500.0 * (f[..., 0] - f[..., 1]), 200.0 * (f[..., 1] - f[..., 2])
    C7 = np.hypot(a, b) ** 7
    stretch = 1.0 + 0.5 * (1.0 - np.sqrt(C7 / (C7 + 25.0**7)))       # 1 + G
    a_p = a * stretch
    zero = np.zeros_like(L)
    J = np.stack([np.stack([zero, 116.0 * fp[..., 1], zero], -1),
                  np.stack([500.0 * fp[..., 0], -500.0 * fp[..., 1], zero], -1) * stretch[..., None],
                  np.stack([zero, 200.0 * fp[..., 1], -200.0 * fp[..., 2]], -1)], -2)
    C, h = np.hypot(a_p, b), np.arctan2(b, a_p)
    T = (1.0 - 0.17 * np.cos(h - np.radians(30.0)) + 0.24 * np.cos(2.0 * h)
         + 0.32 * np.cos(3.0 * h + np.radians(6.0)) - 0.20 * np.cos(4.0 * h - np.radians(63.0)))
    S_L = 1.0 + 0.015 * (L - 50.0) ** 2 / np.sqrt(20.0 + (L - 50.0) ** 2)
    cos, sin, one = np.cos(h), np.sin(h), np.ones_like(L)
    rot = np.stack([np.stack([one / S_L, zero, zero], -1),
                    np.stack([zero, cos, sin], -1) / (1.0 + 0.045 * C)[..., None],
                    np.stack([zero, -sin, cos], -1) / (1.0 + 0.015 * C * T)[..., None]], -2)
    return rot @ J


def colour_fit_matrix(H, spectra, illuminants, noise_cov, *, weights=None,
                      spectral_weight: float = DEFAULT_SPECTRAL_WEIGHT,
                      wavelengths=WAVELENGTHS, observer=None, metric: str = "local") -> np.ndarray:
    """G (M, N) minimising ΔE00² under ``illuminants`` over weighted spectra (module docstring).

    Parameters
    ----------
    H : (N, M) band sensitivities.
    spectra : (K, M) training reflectances f_k (the prior as samples).
    illuminants : sequence of (M,) SPDs, or a mapping SPD-name -> (weight, (M,) SPD).
    noise_cov : (N, N) camera noise covariance Rn.
    weights : (K,) ω_k ≥ 0 (default 1/K).
    spectral_weight : μ ≥ 0, relative to mean tr(Q_kᵀ Q_k) / M.
    metric : "local" (per-sample CIEDE2000 metric) or "fixed" (the metric at the mean
        colour for every sample: equals Wiener, kept for the test of that statement).
    """
    H, F = np.asarray(H, float), np.atleast_2d(np.asarray(spectra, float))
    K, M = F.shape
    if H.shape[1] != M or np.asarray(noise_cov).shape != (H.shape[0],) * 2:
        raise SpectralError(f"colour fit: H {H.shape}, spectra {F.shape}, noise "
                            f"{np.asarray(noise_cov).shape} do not agree")
    w = np.full(K, 1.0 / K) if weights is None else np.asarray(weights, float)
    if w.shape != (K,) or np.any(w < 0) or spectral_weight < 0:
        raise SpectralError("colour fit: weights must be (K,) >= 0 and spectral_weight >= 0")
    _check_snr(H @ F.T, np.asarray(noise_cov, float))
    Q = _stacked_metrics(F, _illuminant_list(illuminants), wavelengths, observer, metric)
    B = _basis(F, Q)                                  # (M, d)
    QB = Q @ B                                        # (K, 3J, d)
    mu = spectral_weight * np.mean(np.einsum("kij,kij->k", Q, Q)) / M
    C = H @ F.T                                       # (N, K)
    Rn = np.asarray(noise_cov, float)
    P = np.einsum("kia,kib->kab", QB, QB) + mu * np.eye(B.shape[1])     # (K, d, d)
    Cov = np.einsum("nk,mk->knm", C, C) + Rn                           # (K, N, N)
    d, n = B.shape[1], H.shape[0]
    A_sys = np.zeros((d * n, d * n))
    for k in np.flatnonzero(w):                       # Σ_k ω_k P_k ⊗ Cov_k, one sample at a time
        A_sys += w[k] * np.kron(P[k], Cov[k])
    rhs = np.einsum("k,kab,bk,nk->an", w, P, B.T @ F.T, C).reshape(d * n)
    gamma = np.linalg.solve(A_sys, rhs).reshape(d, n)
    return B @ gamma


def _check_snr(C, Rn) -> None:
    """Refuse a fit whose noise exceeds the signal (below 0 dB nothing is left to fit, and the
    colour metric's signed directions would undershoot where Wiener only shrinks)."""
    power, noise = float(np.mean(C**2)), float(np.mean(np.diag(Rn)))
    if noise >= power:
        raise SpectralError(f"colour fit: noise variance {noise:.3g} is above the mean signal "
                            f"power {power:.3g} (SNR below 0 dB); use wiener")


def _illuminant_list(illuminants) -> list[tuple[float, np.ndarray]]:
    if isinstance(illuminants, dict):
        return [(float(wt), np.asarray(S, float)) for wt, S in illuminants.values()]
    return [(1.0, np.asarray(S, float)) for S in illuminants]


def _stacked_metrics(F, illuminants, wavelengths, observer, metric) -> np.ndarray:
    """Q_k (K, 3J, M): the local ΔE00 metric of every sample under every illuminant."""
    blocks = []
    for weight, S in illuminants:
        T = xyz_matrix(S, wavelengths, observer)
        XYZ = F @ T.T
        white = T.sum(axis=1)
        at = np.broadcast_to(XYZ.mean(axis=0), XYZ.shape) if metric == "fixed" else XYZ
        if metric not in ("local", "fixed"):
            raise SpectralError(f"colour fit: metric must be 'local' or 'fixed', got {metric!r}")
        blocks.append(np.sqrt(weight) * delta_E00_metric(at, white) @ T)
    return np.concatenate(blocks, axis=1)


def _basis(F, Q) -> np.ndarray:
    """Orthonormal basis (M, d) of span{f_k} + the rows of the colour metrics."""
    rows = np.vstack([F, Q.reshape(-1, F.shape[1])])
    rows = rows / np.maximum(np.linalg.norm(rows, axis=1, keepdims=True), 1e-300)
    _, s, Vt = np.linalg.svd(rows, full_matrices=False)
    keep = s > s[0] * 1e-9
    return Vt[keep].T
