"""Pure display stage: the relit XYZ of the hit pixels -> what the monitor shows.

A monitor space ("sRGB", "Display P3") shows the encoded XYZ; a ``spectral.DisplayProfile``
(a multi-primary display) gets drive signals from its conversion method and a soft proof.
Keeps nothing; :mod:`app.core.stages` hands these names on, so callers keep importing them
from there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import spectral
from app.core.spectral_stages import wavelength_grid
from spectral.render import pixel_kernels

RGB_DISPLAYS = {"srgb": "sRGB", "p3": "Display P3", "display p3": "Display P3"}


@dataclass(frozen=True)
class Shown:
    srgb: np.ndarray
    signals: np.ndarray | None
    gamut_mask: np.ndarray | None


def display_profile(name: str, wavelengths: np.ndarray | None = None):
    """"sRGB"/"P3" (monitor spaces) or a ``spectral.DisplayProfile`` by name or JSON path.

    ``wavelengths``: the render grid its spectra are resampled onto (default 5 nm).
    """
    if str(name).lower() in RGB_DISPLAYS:
        return RGB_DISPLAYS[str(name).lower()]
    if wavelengths is None or np.array_equal(wavelengths, spectral.WAVELENGTHS):
        return spectral.DisplayProfile.load(str(name))
    step = spectral.wavelengths.grid_step(wavelengths)
    return spectral.DisplayProfile.load(str(name), wavelength_grid(step))


def display(XYZ: np.ndarray, hit: np.ndarray, index: np.ndarray, profile, method: str,
            spectra=None, projected=None, projection=None) -> Shown:
    """XYZ -> what the monitor shows, plus display signals (six-primary: P = 6).

    Parameters
    ----------
    XYZ : (K, 3) rows of the hit pixels (:func:`relight`); hit (H, W) bool and index (K,)
        the pixels that show a part, in the rows' order.
    profile : "sRGB"/"Display P3" or a ``spectral.DisplayProfile`` (:func:`display_profile`).
    method : conversion method (``spectral.DISPLAY_METHODS``).
    spectra : callable returning the hit pixels' spectra v = W G c (K, M), for the spectral
        method (called only when needed), or
    projected : callable returning them projected, (K, P + 3) ``v @
        spectral.display.spectral_fast.target_projection(profile)`` (no (K, M)), or
    projection : callable returning (band images {group: (H, W, N)}, matrices {group:
        (N, P + 3)}) whose ``pixel_kernels.project_hits`` are those rows (preferred: the
        compiled pass ``spectral.display.fused`` projects per pixel, no (K, P + 3) rows).

    Only pixels that show a part are converted; the background is black (zero drive). The
    soft proof is the drives' XYZ through the sRGB kernel (float32, the encode table of
    ``spectral.colorimetry``: within one 8-bit level of ``softproof_sRGB8``).
    """
    if isinstance(profile, str):  # a monitor: its encoded RGB is the signal
        srgb, oog = pixel_kernels.XYZ_hits_to_sRGB8(XYZ, hit, profile, index)
        return Shown(srgb, None, oog)
    from spectral.display import fused
    from spectral.display.methods import XYZ_to_linear_drives

    if method == "spectral" and projection is not None and fused.supports(profile):  # one pass
        bands, matrices = projection()
        return Shown(*fused.show_hits(XYZ, hit, index, profile, bands=bands, matrices=matrices))
    if method == "spectral" and projected is not None and fused.supports(profile):
        return Shown(*fused.show_hits(XYZ, hit, index, profile, projected=projected()))
    if projection is not None:
        projected = lambda: pixel_kernels.project_hits(*projection(), hit, index)  # noqa: E731
    kwargs = {}
    if method == "spectral" and projected is not None:
        kwargs["projected_spectra"] = projected()
    elif method == "spectral" and spectra is not None:
        kwargs["spectra"] = spectra()
    drives, mask_hit = XYZ_to_linear_drives(np.asarray(XYZ), profile, method, **kwargs)
    drives = drives.astype(np.float32)
    signals = np.zeros((hit.size, profile.n_primaries), np.float32)
    signals[index] = profile.tone.to_signals(drives)
    mask = np.zeros(hit.size, bool)
    mask[index] = mask_hit
    shown = profile.black_XYZ().astype(np.float32) + drives @ profile.primaries_XYZ().astype(np.float32)
    srgb, _ = pixel_kernels.XYZ_hits_to_sRGB8(shown, hit, "sRGB", index)
    return Shown(srgb, signals.reshape(hit.shape + (-1,)), mask.reshape(hit.shape))


def display_reference(XYZ: np.ndarray, hit: np.ndarray, profile, method: str, spectra=None) -> Shown:
    """:func:`display` as it was before the compiled spectral solver (benchmarks, tests):
    the reference solver on full (K, M) spectra, the float64 soft proof."""
    from spectral.display import methods, softproof_sRGB8, spectral_method

    solve = spectral_method.linear_drive if method == "spectral" else methods.DISPLAY_METHODS[method]
    X, mask_hit = methods.map_lab_neutral(np.asarray(XYZ, float), profile)
    v = spectra() if method == "spectral" and spectra is not None else None
    a = np.clip(solve(X - profile.black_XYZ(), profile, v), 0.0, 1.0)
    a[a < methods._SNAP] = 0.0
    a[a > 1.0 - methods._SNAP] = 1.0
    sig_hit = profile.tone.to_signals(a)
    signals = np.zeros(hit.shape + (profile.n_primaries,), np.float32)
    signals[hit] = sig_hit
    mask = np.zeros(hit.shape, bool)
    mask[hit] = mask_hit
    srgb = np.zeros(hit.shape + (3,), np.uint8)
    srgb[hit] = softproof_sRGB8(sig_hit, profile)
    return Shown(srgb, signals, mask)
