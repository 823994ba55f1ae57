"""Environments as light-group components: spectral lat-long EXRs split by non-negative factorisation.

An environment light is K scalar maps e_k, one light group each, whose group takes the
emission spectrum s_k of its component. Because the renderer is linear, the radiance
L(x, λ) = Σ_k e_k(x) s_k(λ) relights exactly. :func:`load_environment` gives the K
components of a file:

* an RGB ``.exr`` / ``.hdr`` (:func:`spectral.io.environment_maps.read_environment`): the
  three channels, spectra ``mallett2019:R|G|B`` (:func:`spectral.rgb_basis`), exact;
* a spectral EXR in the layout of Fichet et al. (2021) (channels ``S0.<λ>nm``, header
  ``spectralLayoutVersion``, as :func:`spectral.io.images.write_spectral_exr` writes):
  :func:`split_environment`, L ≈ Σ_k e_k s_k with e_k ≥ 0 and s_k ≥ 0, the smallest rank
  K ≤ ``max_rank`` (8) whose error is ≤ ``max_error`` (1 %); components ``S0`` .. ``S{K-1}``.

The error is the relative RMS spectral error over the sphere, each pixel weighted by its
solid angle Ω_i and each wavelength sample by its trapezoid width Δλ_j:

    ε = sqrt( Σ_ij Ω_i Δλ_j (L − L̂)²_ij / Σ_ij Ω_i Δλ_j L²_ij ),

i.e. the L² norm of the residual radiance over directions and wavelengths, relative to
the map's. It is dominated by the brightest pixels: it measures the map as a light, not
as a picture. The factorisation minimises exactly this objective
(:func:`spectral.core.factorisation.nmf`, whose docstring says why not PCA: emission
must stay non-negative, so that every component is a light and importance sampling by
Σ_k e_k stays a density).

Scale: each s_k is normalised to a Δλ-weighted mean of 1 over the file's wavelengths,
so e_k carries the radiance and Σ_k e_k(x) is the pixel's band-mean radiance, whatever
the split (the summed map the environment samples by). A map's value therefore means
"band-mean radiance", and a flat spectrum of value L everywhere is an illuminant-E
light of radiance L, as an RGB grey of value L is a D65 light of radiance L.
:meth:`EnvironmentComponents.factors` gives each component's luminance per unit map
value on the render grid, relative to that unit (the relight normalises each group's
illuminant to its own luminance; the factor puts the components back in proportion).

Large maps: the factorisation is fitted on at most :data:`FIT_PIXELS` pixels (the
brightest half by Ω-weighted energy, so small bright sources keep their own spectra,
and an even stride through the rest, weighted by the stride); the maps e_k are then
solved on every pixel with the spectra fixed and the error is measured on the full map.

References
----------
Fichet, A., Pacanowski, R., Wilkie, A. (2021). An OpenEXR layout for spectral images.
Journal of Computer Graphics Techniques 10(3), 1–18. http://jcgt.org/published/0010/03/01/
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from spectral.core.errors import SpectralError, SpectralWarning
from spectral.core.factorisation import nmf, nnls_rows, relative_rms_error, spa_rows
from spectral.core.illuminants import RGB_BASIS_COMPONENTS, RGB_BASIS_PREFIX, SampledIlluminant
from spectral.io import environment_maps
from spectral.io.images import read_exr, spectral_exr_channels

#: default bound on the relative RMS spectral error of the split, and the largest rank
MAX_ERROR, MAX_RANK = 0.01, 8
#: pixels the factorisation is fitted on at most
FIT_PIXELS = 1 << 14
#: rows picked by successive projections on the whole map for the fit, per rank of ``max_rank``
SPA_PICKS = 2
#: a rank's fit stops once its error is below this share of the bound (more is not asked for)
FIT_TARGET = 0.1
#: largest spectral map read: H × W × M values (1 GiB as float32)
MAX_VALUES = 1 << 28


@dataclass(frozen=True, eq=False)
class EnvironmentComponents:
    """An environment as K components: scalar maps e_k and their emission.

    Attributes
    ----------
    maps : (H, W, K) float32, read-only; e_k ≥ 0, lat-long (W = 2 H).
    names : K component names (``R, G, B`` or ``S0`` ..).
    wavelengths, spectra : (M,) nm and (K, M) s_k ≥ 0 (Δλ-weighted mean 1) of a spectral
        map; None for an RGB one (its spectra are :func:`spectral.rgb_basis`).
    error : relative RMS spectral error of the split (module docstring); 0 for RGB.
    source : the file's name (labels of the emission).
    """

    maps: np.ndarray
    names: tuple[str, ...]
    wavelengths: np.ndarray | None = None
    spectra: np.ndarray | None = None
    error: float = 0.0
    source: str = "environment"

    @property
    def emission(self) -> tuple:
        """Each component's illuminant spec: ``"mallett2019:R"`` .. or a :class:`SampledIlluminant`
        named ``"envspec:<source>#<name>"``."""
        if self.spectra is None:
            return tuple(f"{RGB_BASIS_PREFIX}:{n}" for n in self.names)
        return tuple(SampledIlluminant(f"envspec:{self.source}#{n}", self.wavelengths, s)
                     for n, s in zip(self.names, self.spectra, strict=True))

    def factors(self, wavelengths, observer: str | None = None) -> np.ndarray:
        """(K,) luminance of each component per unit map value on ``wavelengths``, relative to
        the map's unit (RGB: :func:`spectral.rgb_basis_shares`; spectral: Y(s_k) / Y(1))."""
        from spectral.core.colorimetry import DEFAULT_OBSERVER, cmfs
        from spectral.core.illuminants import rgb_basis_shares
        from spectral.core.wavelengths import resample

        wl = np.asarray(wavelengths, dtype=float)
        if self.spectra is None:
            return rgb_basis_shares(wl, observer)
        ybar = cmfs(wl, observer or DEFAULT_OBSERVER)[:, 1]
        s = resample(self.wavelengths, self.spectra, wl, what=f"environment {self.source}")
        return s @ ybar / ybar.sum()


def load_environment(path, max_error: float = MAX_ERROR, max_rank: int = MAX_RANK) -> EnvironmentComponents:
    """The components of an environment file: RGB ``.exr``/``.hdr`` or spectral ``.exr``."""
    p = Path(path)
    if p.suffix.lower() == ".exr" and p.is_file() and _is_spectral(p):
        radiance, wl = read_spectral_environment(p)
        return split_environment(radiance, wl, max_error, max_rank, source=p.name)
    rgb = environment_maps.read_environment(p)
    rgb.setflags(write=False)
    return EnvironmentComponents(rgb, RGB_BASIS_COMPONENTS, source=p.name)


def _is_spectral(path: Path) -> bool:
    return "spectralLayoutVersion" in read_exr(path, header_only=True)[0]


def read_spectral_environment(path) -> tuple[np.ndarray, np.ndarray]:
    """(L (H, W, M) float32, wavelengths (M,) nm) of a spectral lat-long EXR, checked.

    Checks, each failure a one-line :class:`SpectralError` naming the file: an OpenEXR
    (complete), the spectral layout with ≥ 2 ``S0.<λ>nm`` channels, lat-long (W = 2 H),
    at most :data:`MAX_VALUES` values, finite, non-negative. Other channels are ignored.
    """
    header, _ = read_exr(path, header_only=True)
    found = spectral_exr_channels(header, [c.name for c in header.get("channels", [])], path)
    if len(found) < 2:
        raise SpectralError(f"{path}: a spectral environment needs at least 2 channels 'S0.<λ>nm', "
                            f"got {len(found)}")
    lo, hi = header["dataWindow"]
    w, h = (int(b) - int(a) + 1 for a, b in zip(lo, hi, strict=True))
    environment_maps.check_size(h, w, str(path))
    if h * w * len(found) > MAX_VALUES:
        raise SpectralError(f"{path}: {w} × {h} × {len(found)} values is more than {MAX_VALUES}")
    _, channels = read_exr(path)
    odd = [n for _, n in found if channels[n].shape != (h, w)]
    if odd:
        raise SpectralError(f"{path}: channel {odd[0]} is {channels[odd[0]].shape}, expected the full "
                            f"{h} × {w} (subsampled channels are not read)")
    radiance = np.stack([channels[n] for _, n in found], axis=-1).astype(np.float32, copy=False)
    if not np.all(np.isfinite(radiance)):
        raise SpectralError(f"{path}: non-finite radiance (NaN or inf); expected finite values ≥ 0")
    if np.any(radiance < 0):
        raise SpectralError(f"{path}: negative radiance (min {float(radiance.min()):g}); expected ≥ 0")
    return radiance, np.array([wl for wl, _ in found])


def split_environment(radiance, wavelengths, max_error: float = MAX_ERROR, max_rank: int = MAX_RANK,
                      source: str = "environment", fit_pixels: int = FIT_PIXELS) -> EnvironmentComponents:
    """Split a spectral lat-long map L (H, W, M) ≥ 0 into the fewest components within ``max_error``.

    Returns the components with e_k, s_k ≥ 0, s_k of Δλ-weighted mean 1, ordered by
    decreasing energy Σ Ω e_k, and the achieved error (module docstring). If no rank up
    to ``max_rank`` meets the bound, the last is kept with a :class:`SpectralWarning`.
    Components that come out empty are dropped. Maps of more than ``fit_pixels`` pixels
    are fitted on that many (module docstring). Deterministic.
    """
    L = np.asarray(radiance)
    wl = np.array(wavelengths, dtype=float)  # a copy: it is stored read-only
    if L.ndim != 3 or L.shape[2] != wl.size or wl.size < 2 or np.any(np.diff(wl) <= 0):
        raise SpectralError(f"radiance must be (H, W, M ≥ 2) on M increasing wavelengths, got "
                            f"{L.shape} and {wl.shape}")
    if not 0 < max_error < 1 or int(max_rank) != max_rank or max_rank < 1 or fit_pixels < 2:
        raise SpectralError(f"max_error must be in (0, 1), max_rank >= 1 and fit_pixels >= 2, got "
                            f"{max_error!r}, {max_rank!r}, {fit_pixels!r}")
    h, w, m = L.shape
    X = L.reshape(-1, m)
    omega = np.repeat(pixel_solid_angles(h, w), w)
    dl = trapezoid_widths(wl)
    fit = _fit(X, omega, dl, max_error, int(min(max_rank, m)), source, int(fit_pixels))
    return _components(fit, X, omega, dl, (h, w), wl, source)


def _fit(X, omega, dl, max_error, max_rank, source, fit_pixels) -> tuple[np.ndarray, np.ndarray, float]:
    """(E (P, K), S (K, M), error) of the smallest rank within ``max_error`` (else the last)."""
    rows, scale = fit_rows(X, omega, dl, fit_pixels, SPA_PICKS * max_rank)
    sub, weights = (X, omega) if rows is None else (X[rows], omega[rows] * scale)
    for k in range(1, max_rank + 1):
        f = nmf(sub, k, weights, dl, target=FIT_TARGET * max_error)
        if f.error > max_error and k < max_rank:
            continue
        E, error = f.E, f.error
        if rows is not None:  # the maps on every pixel, the error on the whole map
            E = nnls_rows(X, f.S, dl)
            error = relative_rms_error(X, E, f.S, omega, dl)
        if error <= max_error:
            return E, f.S, error
    warnings.warn(f"{source}: {max_rank} components leave a relative RMS error of {error:.3g}, "
                  f"more than {max_error:g}", SpectralWarning, stacklevel=3)
    return E, f.S, error


def _components(fit, X, omega, dl, shape, wl, source) -> EnvironmentComponents:
    """Normalise (band mean 1), drop empty components, order by energy; the error of what is kept
    (float32 maps)."""
    E, S, _ = fit
    mean = S @ dl / dl.sum()
    keep = (mean > 0) & (E.max(axis=0) > 0)
    E, S = E[:, keep] * mean[keep], S[keep] / mean[keep, None]
    if E.shape[1] == 0:  # a black map: one empty component
        E, S = np.zeros((E.shape[0], 1)), np.ones((1, wl.size))
    order = np.argsort(-(omega @ E), kind="stable")
    maps = np.ascontiguousarray(E[:, order], dtype=np.float32)
    spectra = S[order]
    error = relative_rms_error(X, maps, spectra, omega, dl)
    maps = maps.reshape(*shape, -1)
    for arr in (maps, spectra, wl):
        arr.setflags(write=False)
    names = tuple(f"S{k}" for k in range(maps.shape[2]))
    return EnvironmentComponents(maps, names, wl, spectra, error, source)


def fit_rows(X, omega, dl, n: int, extremes: int = 0) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Rows of X (P, M) to fit on and their weight multipliers, or (None, None) for all.

    The n // 2 rows of most energy Ω_i Σ_j Δλ_j X_ij, an even stride through the rest
    (each weighted by the stride, so the fit's objective estimates the whole map's) and
    the ``extremes`` rows :func:`spectral.core.factorisation.spa_rows` picks on the whole
    map (weight 1): the purest spectra, without which a subset's non-negative factors can
    span too narrow a cone for the pixels left out.
    """
    p = X.shape[0]
    if p <= n:
        return None, None
    energy = omega * np.einsum("ij,j->i", X, dl.astype(X.dtype), optimize=False)
    order = np.argsort(-energy, kind="stable")
    top, rest = order[:n // 2], np.sort(order[n // 2:])
    stride = -(-rest.size // (n - n // 2))
    picked = rest[::stride]
    extra = np.setdiff1d(spa_rows(X, extremes, dl), np.concatenate([top, picked])) if extremes else []
    rows = np.concatenate([top, picked, extra]).astype(int)
    scale = np.concatenate([np.ones(top.size), np.full(picked.size, rest.size / picked.size),
                            np.ones(len(extra))])
    return rows, scale


def pixel_solid_angles(height: int, width: int) -> np.ndarray:
    """(H,) solid angle (sr) of a lat-long pixel in each row (``cad.environment.pixel_solid_angles``;
    ``spectral`` may not import ``cad``)."""
    cos_edges = np.cos(np.linspace(0.0, np.pi, height + 1))
    return (cos_edges[:-1] - cos_edges[1:]) * (2.0 * np.pi / width)


def trapezoid_widths(wavelengths) -> np.ndarray:
    """(M,) trapezoid-rule weights Δλ_j (nm) of strictly increasing samples, M ≥ 2."""
    wl = np.asarray(wavelengths, dtype=float)
    edges = np.concatenate([[wl[0]], (wl[1:] + wl[:-1]) / 2.0, [wl[-1]]])
    return np.diff(edges)
