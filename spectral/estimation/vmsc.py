"""VMSC, the virtual multispectral camera: map another device's data to our bands.

A virtual camera with sensitivities H_v (N_v, M) "photographs" the spectra that a
source device's data stand for:

* camera data c_src (..., N_src) estimated to spectra by G_src (M, N_src):
  c_v = H_v G_src c_src (:func:`to_bands`, matrix :func:`vmsc_matrix`);
* spectra s (..., M) from a spectroradiometer: c_v = H_v s (:func:`spectra_to_bands`).

Band models for H_v: :class:`spectral.BandModel` (``default``, ``from_rgb_camera``,
``gaussian_set(n)``, ``identity(wavelengths)``); ``H_v`` may be a BandModel or an array.
"""

from __future__ import annotations

import numpy as np

from spectral.core.errors import SpectralError


def _H(model) -> np.ndarray:
    H = np.asarray(getattr(model, "H", model), dtype=float)
    if H.ndim != 2:
        raise SpectralError(f"band sensitivities must be (N, M), got shape {H.shape}")
    return H


def vmsc_matrix(H_v, G_src) -> np.ndarray:
    """(N_v, N_src) matrix H_v G_src mapping source-device signals to virtual-camera signals."""
    Hv, G = _H(H_v), np.asarray(G_src, dtype=float)
    if G.ndim != 2 or G.shape[0] != Hv.shape[1]:
        raise SpectralError(
            f"G_src must be ({Hv.shape[1]}, N_src) to match H_v {Hv.shape}, got {G.shape}"
        )
    return Hv @ G


def to_bands(H_v, G_src, c_src) -> np.ndarray:
    """Virtual-camera signals (..., N_v) of source-camera signals c_src (..., N_src)."""
    T = vmsc_matrix(H_v, G_src)
    c = np.asarray(c_src, dtype=float)
    if c.shape[-1] != T.shape[1]:
        raise SpectralError(f"c_src has {c.shape[-1]} bands, G_src expects {T.shape[1]}")
    return c @ T.T


def spectra_to_bands(H_v, s) -> np.ndarray:
    """Virtual-camera signals (..., N_v) of spectra s (..., M) (reflectance, relative radiance)."""
    Hv, s = _H(H_v), np.asarray(s, dtype=float)
    if s.shape[-1] != Hv.shape[1]:
        raise SpectralError(f"spectra have {s.shape[-1]} samples, H_v expects {Hv.shape[1]}")
    return s @ Hv.T
