"""Relighting band images: XYZ = k Aᵀ W G c, folded into one 3 × N matrix per light group.

The band image c (H, W, N) stays in camera space; a new illuminant or a new
estimation matrix G only changes the small matrix, so relighting costs one
(3 × N) matmul per pixel: no ray casting, no material lookup.

Exposure (white normalisation)
------------------------------
A perfect white diffuser has the spectral BRDF f(λ) = 1/π sr⁻¹. Facing a light of
unit intensity at incidence θ, its camera signal (DESIGN.md: per unit exposure and
lamp irradiance, cos θi included) is

    c = H (f cos θ) = H 1 · cos θ / π.

If G reproduces the flat spectrum (G H 1 = 1, true for an exact or white-preserving
estimator) the estimate is G c = cos θ / π · 1, the radiance factor of the white.
Under a rendering illuminant S(λ) the XYZ of this pixel is

    XYZ = k Δλ Σ_λ A(λ) S(λ) G c(λ) = k Δλ cos θ / π · Σ_λ A(λ) S(λ).

Requiring Y = 100 · exposure at normal incidence fixes

    k = π · exposure · 100 / (Δλ Σ_λ ȳ(λ) S(λ)) = π · exposure · k_white(S),

with k_white from :func:`spectral.colorimetry.white_normalisation`. The white at
incidence θ then gives Y = 100 · exposure · cos θ, and a pixel whose light has scalar
intensity s gives s times that. The relight matrix is M = k Δλ Aᵀ diag(S) G (3 × N),
and the spectral radiance on demand is v = k S ⊙ (G c), so that integrating v with
the CMFs (:func:`spectral.colorimetry.spectra_to_XYZ` with k = 1) gives the same XYZ.
"""

from __future__ import annotations

import numpy as np

from spectral.core.colorimetry import DEFAULT_OBSERVER, cmfs, white_normalisation
from spectral.core.errors import SpectralError
from spectral.core.wavelengths import WAVELENGTHS, grid_step


def exposure_constant(
    illuminant: np.ndarray,
    wavelengths: np.ndarray = WAVELENGTHS,
    observer: str = DEFAULT_OBSERVER,
    exposure: float = 1.0,
) -> float:
    """k = π · exposure · 100 / (Δλ Σ ȳ S): white diffuser, unit light -> Y = 100·exposure."""
    if not np.isfinite(exposure) or exposure <= 0:
        raise SpectralError(f"exposure must be a positive finite number, got {exposure}")
    return float(np.pi * exposure * white_normalisation(illuminant, wavelengths, observer))


def _check_G(G: np.ndarray, illuminant: np.ndarray, wavelengths: np.ndarray) -> tuple:
    G = np.asarray(G, dtype=float)
    S = np.asarray(illuminant, dtype=float)
    wl = np.asarray(wavelengths, dtype=float)
    if G.ndim != 2 or G.shape[0] != wl.size:
        raise SpectralError(f"G must be (M={wl.size}, N), got shape {G.shape}")
    if S.shape != wl.shape:
        raise SpectralError(f"illuminant must be (M={wl.size},), got shape {S.shape}")
    return G, S, wl


def relight_matrix(
    G: np.ndarray,
    illuminant: np.ndarray,
    wavelengths: np.ndarray = WAVELENGTHS,
    observer: str = DEFAULT_OBSERVER,
    exposure: float = 1.0,
) -> np.ndarray:
    """The 3 × N matrix that maps a band signal to XYZ under an illuminant.

    Parameters
    ----------
    G : (M, N) estimation matrix (band signal -> spectral radiance factor).
    illuminant : (M,) rendering SPD S(λ) on ``wavelengths``.
    wavelengths : (M,) nm, regular grid.
    observer : key of :data:`spectral.colorimetry.OBSERVERS`.
    exposure : Y of a white diffuser facing a unit light, divided by 100.

    Returns
    -------
    (3, N) float64, M = k Δλ Aᵀ diag(S) G with k from :func:`exposure_constant`.
    """
    G, S, wl = _check_G(G, illuminant, wavelengths)
    k = exposure_constant(S, wl, observer, exposure)
    A = cmfs(wl, observer)
    return (k * grid_step(wl)) * (A.T * S) @ G


def relight(bands_by_group: dict, matrices_by_group: dict) -> np.ndarray:
    """XYZ image from band images, one relight matrix per light group.

    Parameters
    ----------
    bands_by_group : {group: (H, W, N) float32} from :func:`spectral.shade`.
    matrices_by_group : {group: (3, N)} from :func:`relight_matrix`; every group of
        ``bands_by_group`` needs one (extra matrices are ignored).

    Returns
    -------
    (H, W, 3) float32 XYZ (0–100 scale at exposure 1), Σ_groups c @ Mᵀ. The array is a
    view on a channel-planar (3, H·W) buffer; ``np.ascontiguousarray`` it if needed.

    Notes
    -----
    Memory-bound: each band image is viewed as (H·W, N) without a copy and the product
    is formed as M (3 × N) @ cᵀ into one preallocated (3, H·W) float32 buffer. That
    operand order matters: OpenBLAS runs the skinny (H·W × N) @ (N × 3) product
    multi-threaded and, on a loaded 2-core machine, 10–20× slower than a plain copy.
    """
    if not bands_by_group:
        raise SpectralError("relight needs at least one band image")
    missing = [g for g in bands_by_group if g not in matrices_by_group]
    if missing:
        raise SpectralError(f"no relight matrix for light group(s) {missing}")
    acc = tmp = out_shape = None
    for group, bands in bands_by_group.items():
        flat, shape = _flat_view(bands, group)
        M = np.ascontiguousarray(matrices_by_group[group], dtype=np.float32)
        if M.shape != (3, flat.shape[1]):
            want = (3, flat.shape[1])
            raise SpectralError(f"group {group!r}: matrix must be {want}, got {M.shape}")
        if acc is None:
            acc, out_shape = np.matmul(M, flat.T), shape
            continue
        if shape != out_shape:
            raise SpectralError(f"group {group!r}: image {shape} differs from {out_shape}")
        tmp = np.matmul(M, flat.T, out=tmp)
        acc += tmp
    return acc.T.reshape(out_shape + (3,))


def _flat_view(bands: np.ndarray, group) -> tuple[np.ndarray, tuple]:
    b = np.asarray(bands)
    if b.ndim != 3:
        raise SpectralError(f"group {group!r}: band image must be (H, W, N), got shape {b.shape}")
    if b.dtype != np.float32:
        b = b.astype(np.float32)
    return b.reshape(-1, b.shape[2]), b.shape[:2]


def spectral_radiance(
    c: np.ndarray,
    G: np.ndarray,
    illuminant: np.ndarray,
    wavelengths: np.ndarray = WAVELENGTHS,
    observer: str = DEFAULT_OBSERVER,
    exposure: float = 1.0,
) -> np.ndarray:
    """Spectral radiance v = k S ⊙ (G c) of band signals (pixel probe, spectral export).

    Parameters
    ----------
    c : (..., N) band signals.
    G, illuminant, wavelengths, observer, exposure : as :func:`relight_matrix`.

    Returns
    -------
    (..., M) float64; ``spectra_to_XYZ(v, wavelengths, observer)`` equals the relit XYZ.
    """
    G, S, wl = _check_G(G, illuminant, wavelengths)
    c = np.asarray(c, dtype=float)
    if c.shape[-1] != G.shape[1]:
        raise SpectralError(f"signals have {c.shape[-1]} bands, G expects {G.shape[1]}")
    k = exposure_constant(S, wl, observer, exposure)
    return (c @ G.T) * (k * S)
