"""Band-space materials: anything that turns local angles into N-band camera signals.

A material's signal follows DESIGN.md: c(θi, φi, θo, φo) is the N-band camera signal
per unit exposure and lamp irradiance, *including* cos θi, so for a spectral BRDF
f(λ) (sr⁻¹) and a band model H (N, M), c = H (f cos θi).

:class:`spectral.MeasuredBRDF` satisfies :class:`Material`; so do the analytic
materials here, used for defaults, tests and as the Phong baseline of the benchmark.
Every material counts its ``evaluate`` calls in ``n_evaluations`` so tests can prove
that relighting does not touch it.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from spectral.core.errors import SpectralError

#: Pixels per chunk when an analytic model is evaluated on the full wavelength grid:
#: bounds the (chunk, M) float64 temporary to ~20 MB at M = 81.
CHUNK = 32768


@runtime_checkable
class Material(Protocol):
    """What :func:`spectral.shade` needs of a material."""

    @property
    def n_bands(self) -> int: ...

    def evaluate(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        """Camera signals (..., N) incl. cos θi for angles (...) in radians."""
        ...


def band_matrix(material) -> np.ndarray | None:
    """The band model H (N, M) behind a material, if it exposes one (``.H``, ``.bands.H``)."""
    for owner in (
        material,
        getattr(material, "bands", None),
        getattr(material, "band_model", None),
    ):
        H = getattr(owner, "H", None)
        if H is not None:
            return np.asarray(H, float)
    return None


def _real(a) -> np.ndarray:
    """A float array, keeping float32 input float32 (G-buffer angles are float32)."""
    a = np.asarray(a)
    return a if a.dtype.kind == "f" else a.astype(float)


def _cos_theta(theta) -> np.ndarray:
    return np.clip(np.cos(_real(theta)), 0.0, None)


def _cos_mirror(theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
    """cos of the angle between the mirror direction of ωi and ωo."""
    ti, to = _real(theta_i), _real(theta_o)
    return np.cos(ti) * np.cos(to) - np.sin(ti) * np.sin(to) * np.cos(_real(phi_i) - _real(phi_o))


def _bands_vector(x, n: int | None, what: str) -> np.ndarray:
    v = np.atleast_1d(np.asarray(x, float))
    if v.ndim != 1 or (n is not None and v.size != n) or not np.all(np.isfinite(v)):
        raise SpectralError(f"{what} must be a finite ({n or 'N'},) vector, got shape {v.shape}")
    return v


class _Counted:
    """Counts evaluations: ``n_evaluations`` calls, ``n_samples`` angle samples."""

    n_evaluations = 0
    n_samples = 0

    def _count(self, shape) -> None:
        self.n_evaluations += 1
        self.n_samples += int(np.prod(shape))


class GreyMaterial(_Counted):
    """A Lambertian grey of albedo ``albedo``: c = albedo · w · cos θi.

    Parameters
    ----------
    white_signal : (N,) signal of a perfect white diffuser facing a unit light, H 1 / π.
    albedo : reflectance factor in [0, 1].
    """

    def __init__(self, white_signal, albedo: float = 0.5):
        self.white = _bands_vector(white_signal, None, "white_signal")
        if not 0.0 <= albedo <= 1.0:
            raise SpectralError(f"albedo must be in [0, 1], got {albedo}")
        self.albedo = float(albedo)

    @classmethod
    def from_H(cls, H, albedo: float = 0.5) -> GreyMaterial:
        """Grey for a band model H (N, M): white signal H 1 / π."""
        return cls(np.asarray(H, float).sum(axis=1) / np.pi, albedo)

    @property
    def n_bands(self) -> int:
        return self.white.size

    def evaluate(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        """(..., N) = albedo · white · max(cos θi, 0)."""
        cos_i = _cos_theta(theta_i)
        self._count(cos_i.shape)
        return cos_i[..., None] * (self.albedo * self.white)


class PhongMaterial(_Counted):
    """Per-band Phong in band space: c = (kd + ks · max(cos α, 0)ⁿ) · cos θi.

    α is the angle between the mirror direction of ωi and ωo. The fast analytic
    baseline of the benchmark: a handful of flops per band, no spectral grid.

    Parameters
    ----------
    kd, ks : (N,) diffuse and specular band coefficients (signal per unit irradiance, sr⁻¹).
    exponent : Phong exponent n ≥ 0.
    """

    def __init__(self, kd, ks, exponent: float = 20.0):
        self.kd = _bands_vector(kd, None, "kd")
        self.ks = _bands_vector(ks, self.kd.size, "ks")
        if not exponent >= 0:
            raise SpectralError(f"Phong exponent must be >= 0, got {exponent}")
        self.exponent = float(exponent)

    @classmethod
    def from_spectra(cls, H, diffuse, specular=0.04, exponent: float = 20.0) -> PhongMaterial:
        """Coefficients from reflectances (M,) through a band model H (N, M).

        kd = H ρd / π, ks = H ρs (n + 2) / 2π (the energy-normalised Phong lobe).
        """
        H = np.asarray(H, float)
        rd = np.broadcast_to(np.asarray(diffuse, float), H.shape[1:])
        rs = np.broadcast_to(np.asarray(specular, float), H.shape[1:])
        return cls(H @ rd / np.pi, H @ rs * (exponent + 2) / (2 * np.pi), exponent)

    @property
    def n_bands(self) -> int:
        return self.kd.size

    def evaluate(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        """(..., N) camera signals incl. cos θi; zero below either horizon."""
        cos_i = _cos_theta(theta_i)
        self._count(cos_i.shape)
        lobe = np.clip(_cos_mirror(theta_i, phi_i, theta_o, phi_o), 0.0, None) ** self.exponent
        lobe = np.where(np.cos(_real(theta_o)) > 0, lobe, 0)
        kd, ks = self.kd.astype(lobe.dtype), self.ks.astype(lobe.dtype)
        return cos_i[..., None] * (kd + lobe[..., None] * ks)


class AnalyticMaterial(_Counted):
    """A spectral BRDF model seen through a band model: c = H (f(λ) cos θi), on the fly.

    Parameters
    ----------
    model : callable ``model(wi, wo, wavelengths) -> (..., M)`` sr⁻¹ (see
        :mod:`spectral.analytic`), wi/wo unit vectors (..., 3) in the local frame.
    bands : a band model with ``.H`` (N, M) and ``.wavelengths`` (M,).
    """

    def __init__(self, model, bands):
        self.model = model
        self.bands = bands
        self.H = np.asarray(bands.H, float)
        self.wavelengths = np.asarray(bands.wavelengths, float)
        if self.H.ndim != 2 or self.H.shape[1] != self.wavelengths.size:
            raise SpectralError(f"H must be (N, M={self.wavelengths.size}), got {self.H.shape}")

    @property
    def n_bands(self) -> int:
        return self.H.shape[0]

    def evaluate(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        """(..., N) camera signals; the model is evaluated in chunks of :data:`CHUNK` samples."""
        from spectral.brdf.analytic import angles_to_dirs

        ti, pi, to, po = np.broadcast_arrays(
            *(np.asarray(a, float) for a in (theta_i, phi_i, theta_o, phi_o))
        )
        self._count(ti.shape)
        wi, wo = angles_to_dirs(ti.ravel(), pi.ravel()), angles_to_dirs(to.ravel(), po.ravel())
        out = np.empty((ti.size, self.n_bands))
        Ht = self.H.T
        for s in range(0, ti.size, CHUNK):
            f = self.model(wi[s : s + CHUNK], wo[s : s + CHUNK], self.wavelengths)
            out[s : s + CHUNK] = (f * np.clip(wi[s : s + CHUNK, 2:3], 0.0, None)) @ Ht
        return out.reshape(ti.shape + (self.n_bands,))
