"""Analytic spectral BRDF models: ``model(wi, wo, wavelengths) -> f (..., M)`` in sr⁻¹.

wi, wo are unit vectors (..., 3) in the local frame (z = normal, x = tangent),
both pointing away from the surface. Every model is reciprocal, zero below either
horizon, and has directional albedo ∫ f cos θo dωo ≤ 1 (tested by quadrature).

Models
------
* :class:`Lambertian`: f = ρ(λ)/π.
* :class:`AnisotropicSatin`: Ashikhmin & Shirley 2000 anisotropic Phong
  ("An anisotropic Phong BRDF model", J. Graphics Tools 5(2), doi:10.1080/10867651.2000.10487522)
  with its energy-coupled diffuse term; a red fabric reflectance (the seed's red satin).
* :class:`GlossyPlastic`: coloured Ashikhmin–Shirley diffuse + white GGX lobe with
  Schlick Fresnel (F0 = 0.04, n ≈ 1.5).
* :class:`Metal`: GGX conductor (Walter et al. 2007) with a spectral F0 curve (gold,
  copper-like) through Schlick's approximation.

Spectral curves are smooth sigmoids so that they are defined on any grid.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from spectral.brdf.angles import angles_to_direction, direction_to_angles
from spectral.core.errors import SpectralError

EPS = 1e-9


#: Unit vectors (..., 3) from (θ, φ) and back, shared with the measured tables.
angles_to_dirs = angles_to_direction
dirs_to_angles = direction_to_angles


def sigmoid_spectrum(
    wavelengths, low: float, high: float, edge_nm: float, width_nm: float
) -> np.ndarray:
    """Smooth step from ``low`` to ``high`` around ``edge_nm`` (logistic of width ``width_nm``)."""
    wl = np.asarray(wavelengths, float)
    return low + (high - low) / (1.0 + np.exp(-(wl - edge_nm) / width_nm))


def red_fabric_reflectance(wavelengths) -> np.ndarray:
    """Red dyed-fabric diffuse reflectance: ~3 % in the blue-green, rising past 600 nm to ~65 %."""
    return sigmoid_spectrum(wavelengths, 0.03, 0.65, 612.0, 14.0)


def satin_sheen(wavelengths) -> np.ndarray:
    """Specular reflectance of dyed satin fibres: 4 % rising to 20 % past 600 nm (red-tinted)."""
    return sigmoid_spectrum(wavelengths, 0.04, 0.20, 600.0, 20.0)


def blue_plastic_reflectance(wavelengths) -> np.ndarray:
    """Saturated blue plastic body colour: ~55 % below 480 nm falling to 5 % past 530 nm."""
    return sigmoid_spectrum(wavelengths, 0.55, 0.05, 505.0, 18.0)


def _spectrum(value, wavelengths, what: str) -> np.ndarray:
    """A reflectance given as a scalar, an (M,) array or a callable of wavelengths."""
    wl = np.asarray(wavelengths, float)
    v = np.asarray(value(wl) if callable(value) else value, float)
    v = np.broadcast_to(v, wl.shape) if v.ndim == 0 else v
    if v.shape != wl.shape:
        raise SpectralError(
            f"{what}: {v.shape[-1] if v.ndim else 1} values for {wl.size} wavelengths"
        )
    if np.any(v < 0) or np.any(v > 1) or not np.all(np.isfinite(v)):
        raise SpectralError(f"{what}: reflectance must be in [0, 1]")
    return v


def _cosines(wi, wo):
    wi, wo = np.asarray(wi, float), np.asarray(wo, float)
    if wi.shape[-1:] != (3,) or wo.shape[-1:] != (3,):
        raise SpectralError(f"directions must be (..., 3), got {wi.shape} and {wo.shape}")
    ci, co = wi[..., 2], wo[..., 2]
    return wi, wo, ci, co, (ci > 0) & (co > 0)


def _half(wi, wo) -> tuple[np.ndarray, np.ndarray]:
    """Half vector h (..., 3) and k·h (..., )."""
    h = wi + wo
    h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), EPS)
    return h, np.clip(np.sum(wi * h, axis=-1), 0.0, 1.0)


def _schlick(F0: np.ndarray, cos_d: np.ndarray) -> np.ndarray:
    """Schlick Fresnel (..., M) for F0 (M,) and cos of the difference angle (...)."""
    return F0 + (1.0 - F0) * ((1.0 - cos_d) ** 5)[..., None]


def _as_diffuse(ci, co, Rd: np.ndarray, Rs: np.ndarray) -> np.ndarray:
    """Ashikhmin–Shirley energy-coupled diffuse (..., M): 28 Rd/(23π)(1−Rs)(1−(1−c/2)⁵)²."""
    g = (1.0 - (1.0 - 0.5 * ci) ** 5) * (1.0 - (1.0 - 0.5 * co) ** 5)
    return (28.0 / (23.0 * np.pi)) * (Rd * (1.0 - Rs)) * g[..., None]


def ggx_lobe(wi, wo, alpha_x: float, alpha_y: float) -> np.ndarray:
    """Anisotropic GGX D·G2 / (4 cos θi cos θo) (...), height-correlated Smith G2, no Fresnel."""
    wi, wo, ci, co, up = _cosines(wi, wo)
    h, _ = _half(wi, wo)
    ax2, ay2 = alpha_x**2, alpha_y**2
    d = h[..., 0] ** 2 / ax2 + h[..., 1] ** 2 / ay2 + h[..., 2] ** 2
    D = 1.0 / (np.pi * alpha_x * alpha_y * d**2)

    def lam(w, c):
        t2 = (ax2 * w[..., 0] ** 2 + ay2 * w[..., 1] ** 2) / np.maximum(c * c, EPS)
        return 0.5 * (np.sqrt(1.0 + t2) - 1.0)

    G = 1.0 / (1.0 + lam(wi, ci) + lam(wo, co))
    return np.where(up, D * G / np.maximum(4.0 * ci * co, EPS), 0.0)


class Lambertian:
    """f = ρ(λ)/π; ρ a scalar, an (M,) array (on the call's grid) or a callable of λ."""

    def __init__(self, reflectance: float | np.ndarray | Callable = 1.0):
        self.reflectance = reflectance

    def __call__(self, wi, wo, wavelengths) -> np.ndarray:
        """(..., M) sr⁻¹."""
        rho = _spectrum(self.reflectance, wavelengths, "Lambertian reflectance")
        _, _, _, _, up = _cosines(wi, wo)
        return np.where(up[..., None], rho / np.pi, 0.0)


class AnisotropicSatin:
    """Ashikhmin–Shirley anisotropic Phong: a glossy fabric with threads along the tangent.

    Parameters
    ----------
    diffuse : Rd(λ), default :func:`red_fabric_reflectance`.
    specular : Rs(λ) (normal-incidence specular reflectance), default a weak red-tinted
        sheen 0.04 + 0.16·step(600 nm): light reflected by the dyed fibres keeps some colour.
    nu, nv : Phong exponents along the tangent (x) and bitangent (y); nu > nv gives a
        highlight stretched across the threads, as on satin.
    """

    def __init__(
        self, diffuse=red_fabric_reflectance, specular=None, nu: float = 200.0, nv: float = 12.0
    ):
        if nu <= 0 or nv <= 0:
            raise SpectralError(f"Phong exponents must be > 0, got nu={nu}, nv={nv}")
        self.diffuse = diffuse
        self.specular = satin_sheen if specular is None else specular
        self.nu, self.nv = float(nu), float(nv)

    def __call__(self, wi, wo, wavelengths) -> np.ndarray:
        """(..., M) sr⁻¹."""
        Rd = _spectrum(self.diffuse, wavelengths, "satin diffuse")
        Rs = _spectrum(self.specular, wavelengths, "satin specular")
        wi, wo, ci, co, up = _cosines(wi, wo)
        h, kh = _half(wi, wo)
        hz = np.clip(h[..., 2], 0.0, 1.0)
        sin2 = np.maximum(1.0 - hz * hz, EPS)
        expo = (self.nu * h[..., 0] ** 2 + self.nv * h[..., 1] ** 2) / sin2
        lobe = np.sqrt((self.nu + 1) * (self.nv + 1)) / (8 * np.pi) * hz**expo
        lobe = lobe / np.maximum(kh * np.maximum(ci, co), EPS)
        f = lobe[..., None] * _schlick(Rs, kh) + _as_diffuse(ci, co, Rd, Rs)
        return np.where(up[..., None], f, 0.0)


class GlossyPlastic:
    """Coloured diffuse under a clear coat: AS diffuse + white GGX lobe, Schlick F0 = 0.04.

    Parameters
    ----------
    diffuse : Rd(λ), default a saturated blue plastic.
    roughness : GGX α (isotropic).
    f0 : normal-incidence reflectance of the coat (0.04 for n ≈ 1.5).
    """

    def __init__(self, diffuse=None, roughness: float = 0.12, f0: float = 0.04):
        if not 0 < roughness <= 1:
            raise SpectralError(f"roughness must be in (0, 1], got {roughness}")
        self.diffuse = blue_plastic_reflectance if diffuse is None else diffuse
        self.roughness, self.f0 = float(roughness), float(f0)

    def __call__(self, wi, wo, wavelengths) -> np.ndarray:
        """(..., M) sr⁻¹."""
        Rd = _spectrum(self.diffuse, wavelengths, "plastic diffuse")
        Rs = np.full(np.shape(wavelengths), self.f0)
        wi, wo, ci, co, up = _cosines(wi, wo)
        _, kh = _half(wi, wo)
        spec = ggx_lobe(wi, wo, self.roughness, self.roughness)[..., None] * _schlick(Rs, kh)
        return np.where(up[..., None], spec + _as_diffuse(ci, co, Rd, Rs), 0.0)


def gold_f0(wavelengths) -> np.ndarray:
    """Gold-like normal-incidence reflectance: ~0.35 in the blue rising to ~0.95 past 560 nm."""
    return sigmoid_spectrum(wavelengths, 0.33, 0.96, 520.0, 22.0)


def copper_f0(wavelengths) -> np.ndarray:
    """Copper-like normal-incidence reflectance: ~0.5 in the blue rising to ~0.93 past 600 nm."""
    return sigmoid_spectrum(wavelengths, 0.50, 0.94, 585.0, 18.0)


class Metal:
    """GGX conductor with a spectral F0 (Schlick), anisotropic if alpha_x ≠ alpha_y."""

    def __init__(self, f0=gold_f0, roughness: float = 0.2, roughness_y: float | None = None):
        ry = roughness if roughness_y is None else roughness_y
        if not (0 < roughness <= 1 and 0 < ry <= 1):
            raise SpectralError(f"roughness must be in (0, 1], got {roughness}, {ry}")
        self.f0, self.alpha_x, self.alpha_y = f0, float(roughness), float(ry)

    def __call__(self, wi, wo, wavelengths) -> np.ndarray:
        """(..., M) sr⁻¹."""
        F0 = _spectrum(self.f0, wavelengths, "metal F0")
        _, kh = _half(np.asarray(wi, float), np.asarray(wo, float))
        return ggx_lobe(wi, wo, self.alpha_x, self.alpha_y)[..., None] * _schlick(F0, kh)


#: Registry: model name -> class (names used by the material generator and docs).
MODELS = {
    "lambertian": Lambertian,
    "anisotropic-satin": AnisotropicSatin,
    "glossy-plastic": GlossyPlastic,
    "metal": Metal,
}
