"""Registry of XYZ -> display-signal methods and the one dispatcher.

Every method maps black-subtracted XYZ t (N, 3) to *linear* drives (N, P) (possibly
outside [0, 1] for colours outside the gamut); the dispatcher handles the gamut policy,
the clip to [0, 1] and the inverse tone response, so all methods share them.
"""

from __future__ import annotations

import numpy as np

from spectral.core.errors import SpectralError
from spectral.display import lut, matrix_switching, spectral_fast
from spectral.display.gamut import OUT_OF_GAMUT, in_gamut, map_lab_neutral

_SNAP = 1e-9


def _exact(func):
    def run(t, profile, spectra=None, **_):
        return func(t, profile, spectra)

    run.__doc__ = func.__doc__
    return run


def _spectral(t, profile, spectra=None, *, projected=None, **_):
    return spectral_fast.linear_drive(t, profile, spectra, projected)


_spectral.__doc__ = spectral_fast.linear_drive.__doc__

#: method name -> function(t (N, 3), profile, spectra=None, **options) -> linear drives (N, P)
DISPLAY_METHODS = {
    "spectral": _spectral,
    "matrix-switching": _exact(matrix_switching.linear_drive),
    "lut": lut.linear_drive,
}


def _check(method: str, out_of_gamut: str) -> None:
    if method not in DISPLAY_METHODS:
        raise SpectralError(
            f"display method {method!r} unknown; known: {', '.join(DISPLAY_METHODS)}"
        )
    if out_of_gamut not in OUT_OF_GAMUT:
        raise SpectralError(
            f"out_of_gamut {out_of_gamut!r} unknown; known: {', '.join(OUT_OF_GAMUT)}"
        )


def _flat_spectra(spectra, lead: tuple, profile) -> np.ndarray | None:
    if spectra is None:
        return None
    v = np.asarray(spectra, float)
    M = profile.wavelengths.size
    if v.shape != lead + (M,):
        raise SpectralError(
            f"spectra must have shape {lead + (M,)} (XYZ's leading axes and the "
            f"profile's {M} wavelengths), got {v.shape}"
        )
    return v.reshape(-1, M)


def _flat_projected(projected, lead: tuple, profile) -> np.ndarray | None:
    if projected is None:
        return None
    v = np.asarray(projected, float)
    want = lead + (profile.n_primaries + 3,)
    if v.shape != want:
        raise SpectralError(
            f"projected_spectra must have shape {want} (XYZ's leading axes and P + 3 = "
            f"{want[-1]} projections, spectral_fast.target_projection), got {v.shape}"
        )
    return v.reshape(-1, want[-1])


def XYZ_to_linear_drives(
    XYZ: np.ndarray,
    profile,
    method: str = "spectral",
    *,
    spectra: np.ndarray | None = None,
    projected_spectra: np.ndarray | None = None,
    lut_size: int = 33,
    lut_base: str = "spectral",
    out_of_gamut: str = "lab-neutral",
) -> tuple[np.ndarray, np.ndarray]:
    """Linear drives (N, P) in [0, 1] and the gamut-warning mask (N,) of XYZ (..., 3), flat.

    :func:`XYZ_to_display_signals` before the inverse tone response (same parameters);
    ``black_XYZ + drives @ primaries_XYZ`` is what the display shows (soft proof).
    """
    _check(method, out_of_gamut)
    X = np.asarray(XYZ, float)
    if X.shape[-1:] != (3,):
        raise SpectralError(f"XYZ must have shape (..., 3), got {X.shape}")
    lead = X.shape[:-1]
    v = _flat_spectra(spectra, lead, profile)
    proj = _flat_projected(projected_spectra, lead, profile)
    flat = X.reshape(-1, 3)
    # column-wise: numpy's axis=1 reduction over 3-element rows is ~30x slower
    bad = ~(np.isfinite(flat[:, 0]) & np.isfinite(flat[:, 1]) & np.isfinite(flat[:, 2]))
    if bad.any():
        flat = np.where(bad[:, None], profile.black_XYZ(), flat)
    if out_of_gamut == "lab-neutral":
        flat, mask = map_lab_neutral(flat, profile)
    else:
        mask = ~in_gamut(flat, profile)
    t = flat - profile.black_XYZ()
    a = DISPLAY_METHODS[method](t, profile, v, projected=proj, lut_size=lut_size,
                                lut_base=lut_base)
    # Round-off below SNAP would be amplified by an inverse gamma (1e-11 -> 1e-5): drop it.
    np.clip(a, 0.0, 1.0, out=a)
    np.copyto(a, 0.0, where=a < _SNAP)  # copyto: no index arrays, unlike a[a < SNAP] = 0
    np.copyto(a, 1.0, where=a > 1.0 - _SNAP)
    return a, mask | bad


def XYZ_to_display_signals(
    XYZ: np.ndarray,
    profile,
    method: str = "spectral",
    *,
    spectra: np.ndarray | None = None,
    projected_spectra: np.ndarray | None = None,
    lut_size: int = 33,
    lut_base: str = "spectral",
    out_of_gamut: str = "lab-neutral",
    return_mask: bool = False,
):
    """Display drive signals for XYZ colours.

    Parameters
    ----------
    XYZ : (..., 3) on the 0–100 scale (the display white has Y = 100).
    profile : DisplayProfile.
    method : key of :data:`DISPLAY_METHODS`.
    spectra : (..., M) target spectra on ``profile.wavelengths`` for the spectral method
        (shape only; see :mod:`spectral.display.spectral_method`); ignored by the others.
    projected_spectra : (..., P + 3) the same targets as ``spectra @
        spectral_fast.target_projection(profile)`` (all the method uses of them; a
        renderer folds the projection into its relight matrices); instead of ``spectra``.
    lut_size, lut_base : table size per axis and the exact method it is built with.
    out_of_gamut : ``"lab-neutral"`` or ``"clip"`` (see :mod:`spectral.display.gamut`).
    return_mask : also return the gamut-warning mask.

    Returns
    -------
    signals : (..., P) float in [0, 1] (float32 for the LUT method, float64 otherwise).
    mask : (...) bool, True where the colour was outside the gamut (or not finite);
        only with ``return_mask``.
    """
    a, mask = XYZ_to_linear_drives(
        XYZ, profile, method, spectra=spectra, projected_spectra=projected_spectra,
        lut_size=lut_size, lut_base=lut_base, out_of_gamut=out_of_gamut,
    )
    lead = np.shape(XYZ)[:-1]
    signals = profile.tone.to_signals(a).reshape(lead + (-1,))
    if return_mask:
        return signals, mask.reshape(lead)
    return signals
