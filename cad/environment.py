"""A distant lat-long environment as light: K scalar radiance maps, one light group each.

An environment is K components (three for an RGB map: ``"<prefix>:R"``, ``":G"``,
``":B"``), each a scalar radiance map e_k(ω) on an equirectangular (lat-long) grid of
H × W pixels, z up:

* row i covers θ ∈ [π i / H, π (i + 1) / H] from +z (row 0 is the zenith);
* column j covers φ ∈ [π − 2π (j + 1) / W, π − 2π j / W] plus ``rotation_deg``, φ from
  +x towards +y; the image's centre column looks along +x and the image reads
  unmirrored from inside the sphere (left edge behind, right hand at −y).

The pipeline integrates it progressively like an area light: per pass p the environment
gives one direction ω (sample p) and one :class:`cad.DirectionalLight` per component
along −ω. ω is drawn by importance from the summed map e(ω) = Σ_k e_k(ω) with the exact
solid angle of each pixel, Ω_ij = Δφ (cos θ_i − cos θ_{i+1}), uniform in (φ, cos θ)
inside the pixel, so the density is piecewise constant, pdf(ω) = e_ij / Σ e Ω, and
component k's sample has the irradiance at normal incidence

    intensity_k = e_k(ω) / pdf(ω) = e_k,ij / e_ij · Σ_ij e_ij Ω_ij

(for one component, ∫ e dω for every sample). cos θi and the visibility come from ray
casting and shading as for any directional light, so the mean over passes converges to
E_k(x) = ∫ e_k(ω) cos θi V(x, ω) dω. A constant environment of radiance L gives an
unoccluded upward surface E = π L (and a white diffuser, f = 1/π, reflects radiance L).
Sharing ω between the components (rather than one draw per component map) keeps grey
parts of the map free of colour noise: their three samples are one light.

Samples come from a 2-D Halton sequence scrambled with :data:`ENV_SAMPLE_SEED`
(decorrelated from the area lights'): sample i is the same direction in every process.

References
----------
Pharr, M., Jakob, W., Humphreys, G. (2016). Physically Based Rendering, 3rd ed.,
§13.6.7 (piecewise-constant 2-D distributions) and §14.2.4 (infinite area lights).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cached_property
from typing import ClassVar

import numpy as np
from scipy.stats import qmc

from cad.lights import DirectionalLight, _check_common

#: Seed of the environment's scrambled Halton sequence.
ENV_SAMPLE_SEED = 4711
#: Largest map accepted (pixels): 8192 × 4096, 400 MB as float32 RGB.
MAX_PIXELS = 8192 * 4096
#: Component names of a three-channel map.
RGB = ("R", "G", "B")


def check_radiance_map(radiance) -> np.ndarray:
    """A lat-long map as (H, W, K) float32, checked: finite, ≥ 0, W = 2 H, at most :data:`MAX_PIXELS`.

    ``radiance``: (H, W, K) (K = 3: RGB) or (H, W) (one component). Raises ``ValueError``.
    """
    arr = np.asarray(radiance)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.ndim != 3 or arr.shape[2] < 1 or arr.shape[0] < 1:
        raise ValueError(f"environment map must be (H, W) or (H, W, K), got shape {arr.shape}")
    h, w, _ = arr.shape
    if w != 2 * h:
        raise ValueError(f"environment map must be lat-long, width = 2 × height, got {w} × {h}")
    if h * w > MAX_PIXELS:
        raise ValueError(f"environment map has {h * w} pixels, more than {MAX_PIXELS}")
    arr = np.ascontiguousarray(arr, dtype=np.float32)
    if not np.all(np.isfinite(arr)):
        raise ValueError("environment map has non-finite values (NaN or inf)")
    if np.any(arr < 0):
        raise ValueError(f"environment map has negative values (min {float(arr.min()):g})")
    return arr


def pixel_solid_angles(height: int, width: int) -> np.ndarray:
    """(H,) solid angle (sr) of one pixel of each row; the rows sum to 4π / W."""
    cos_edges = np.cos(np.linspace(0.0, np.pi, height + 1))
    return (cos_edges[:-1] - cos_edges[1:]) * (2.0 * np.pi / width)


def latlong_directions(height: int, width: int, rotation_deg: float = 0.0) -> np.ndarray:
    """(H, W, 3) unit directions of the pixel centres (the module's convention)."""
    theta = np.pi * (np.arange(height) + 0.5) / height
    phi = np.pi - 2.0 * np.pi * (np.arange(width) + 0.5) / width + np.radians(rotation_deg)
    st = np.sin(theta)[:, None]
    return np.stack(np.broadcast_arrays(st * np.cos(phi), st * np.sin(phi),
                                        np.cos(theta)[:, None]), axis=-1)


@dataclass(frozen=True)
class _Distribution:
    """Piecewise-constant 2-D distribution of one component over its pixels (pbrt's Distribution2D)."""

    row_cdf: np.ndarray   # (H + 1,)
    col_cdf: np.ndarray   # (H, W + 1), each row normalised (uniform where the row is black)
    total: float          # Σ e Ω = ∫ e dω

    @classmethod
    def of(cls, e: np.ndarray) -> _Distribution:
        h, w = e.shape
        weights = e.astype(np.float64) * pixel_solid_angles(h, w)[:, None]
        rows = weights.sum(axis=1)
        total = float(rows.sum())
        row_cdf = _cdf(rows)
        col_cdf = np.stack([_cdf(r) for r in weights]) if h else np.zeros((0, w + 1))
        return cls(row_cdf, col_cdf, total)

    def sample(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(θ, φ₀, pixel (row, col)) of unit-square points (n, 2); φ₀ before flip and rotation."""
        i, fi = _invert(self.row_cdf, uv[:, 0])
        cols = [_invert(self.col_cdf[r], np.array([v])) for r, v in zip(i, uv[:, 1], strict=True)]
        j = np.array([c[0][0] for c in cols], dtype=int)
        fj = np.array([c[1][0] for c in cols], dtype=float)
        h, w = self.col_cdf.shape[0], self.col_cdf.shape[1] - 1
        c0, c1 = np.cos(np.pi * i / h), np.cos(np.pi * (i + 1) / h)
        theta = np.arccos(np.clip(c0 + fi * (c1 - c0), -1.0, 1.0))  # uniform in cos θ
        return theta, 2.0 * np.pi * (j + fj) / w, np.stack([i, j], axis=1)


def _cdf(weights: np.ndarray) -> np.ndarray:
    total = weights.sum()
    if not total > 0:
        return np.linspace(0.0, 1.0, weights.size + 1)
    cdf = np.concatenate([[0.0], np.cumsum(weights)]) / total
    cdf[-1] = 1.0
    return cdf


def _invert(cdf: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bin index of each u and its fraction inside the bin (zero-weight bins are never chosen)."""
    idx = np.clip(np.searchsorted(cdf, u, side="right") - 1, 0, cdf.size - 2)
    width = cdf[idx + 1] - cdf[idx]
    frac = np.where(width > 0, (u - cdf[idx]) / np.where(width > 0, width, 1.0), 0.5)
    return idx, np.clip(frac, 0.0, 1.0 - 1e-12)


def environment_samples(count: int, start: int = 0) -> np.ndarray:
    """Points ``start ..`` of the environment's scrambled Halton sequence: (count, 2) in [0, 1)."""
    if int(count) != count or count < 0 or int(start) != start or start < 0:
        raise ValueError(f"count and start must be integers >= 0, got {count!r}, {start!r}")
    engine = qmc.Halton(d=2, scramble=True, seed=ENV_SAMPLE_SEED)
    if start:
        engine.fast_forward(int(start))
    return engine.random(int(count))


@dataclass(frozen=True)
class EnvironmentLight:
    """A distant environment, lat-long, z up: K components, one light group each.

    Parameters
    ----------
    radiance : (H, W, K) or (H, W) array
        Radiance of each component (relative units, as :class:`cad.RectLight`), W = 2 H.
        Stored as a read-only float32 copy; equality and hashing use its SHA-256
        (:attr:`digest`), not the array.
    rotation_deg : float
        Rotation of the map about +z (counter-clockwise seen from above).
    scale : float ≥ 0
        Factor on every radiance.
    prefix : str
        Group names are ``"<prefix>:<component>"``.
    components : tuple of str, optional
        Component names; default ``("R", "G", "B")`` for K = 3, else ``("0", "1", ...)``.
    """

    radiance: np.ndarray = field(compare=False, repr=False)
    rotation_deg: float = 0.0
    scale: float = 1.0
    prefix: str = "env"
    components: tuple | None = None
    digest: str = field(init=False, default="")

    kind: ClassVar[str] = "environment"

    def __post_init__(self):
        arr = check_radiance_map(self.radiance)
        arr.setflags(write=False)
        object.__setattr__(self, "radiance", arr)
        object.__setattr__(self, "digest", hashlib.sha256(arr.tobytes() + str(arr.shape).encode())
                           .hexdigest())
        k = arr.shape[2]
        names = self.components or (RGB if k == 3 else tuple(str(i) for i in range(k)))
        if len(names) != k or len(set(names)) != k:
            raise ValueError(f"components must name the {k} channels once each, got {names!r}")
        object.__setattr__(self, "components", tuple(str(n) for n in names))
        if not np.isfinite(self.rotation_deg):
            raise ValueError(f"rotation_deg must be finite, got {self.rotation_deg!r}")
        _check_common(self.scale, self.prefix)

    @property
    def groups(self) -> tuple[str, ...]:
        """Light group of each component, ``"<prefix>:<component>"``."""
        return tuple(f"{self.prefix}:{c}" for c in self.components)

    @cached_property
    def _distribution(self) -> _Distribution:
        return _Distribution.of(self.radiance.sum(axis=2, dtype=np.float64))

    def integrals(self) -> np.ndarray:
        """(K,) ∫ e_k dω (sr · radiance) of each component, ``scale`` applied."""
        h, w, _ = self.radiance.shape
        omega = pixel_solid_angles(h, w)[:, None, None]
        return (self.radiance * omega).sum(axis=(0, 1)) * self.scale

    def directions(self, count: int, start: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Samples ``start ..``: (count, 3) unit directions ω *towards* the environment and
        (count, K) irradiances ``e_k(ω) / pdf(ω)`` (``scale`` applied)."""
        dist = self._distribution
        theta, phi0, pix = dist.sample(environment_samples(count, start))
        phi = np.pi - phi0 + np.radians(self.rotation_deg)
        st = np.sin(theta)
        omega = np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta)], axis=1)
        e = self.radiance[pix[:, 0], pix[:, 1]].astype(np.float64)
        total = e.sum(axis=1, keepdims=True)
        share = np.divide(e, total, out=np.zeros_like(e), where=total > 0)
        return omega, share * dist.total * self.scale

    def _pixels(self, omega) -> tuple[np.ndarray, np.ndarray]:
        """(row, column) of the map pixel each unit direction (n, 3) looks at."""
        h, w, _ = self.radiance.shape
        d = np.asarray(omega, float)
        theta = np.arccos(np.clip(d[:, 2], -1.0, 1.0))
        phi = np.arctan2(d[:, 1], d[:, 0])
        col = np.mod((np.pi - phi + np.radians(self.rotation_deg)) * w / (2.0 * np.pi), w)
        return (np.clip((theta / np.pi * h).astype(np.int64), 0, h - 1),
                np.clip(col.astype(np.int64), 0, w - 1))

    def lookup(self, omega) -> tuple[np.ndarray, np.ndarray]:
        """(:meth:`radiance_at`, :meth:`pdf`) of unit directions ω (n, 3), one pixel lookup."""
        i, j = self._pixels(omega)
        e = self.radiance[i, j].astype(np.float64)
        total = self._distribution.total
        pdf = e.sum(axis=1) / total if total > 0 else np.zeros(len(e))
        return e * self.scale, pdf

    def radiance_at(self, omega) -> np.ndarray:
        """(n, K) radiance of each component towards unit directions ω (n, 3), ``scale`` applied."""
        i, j = self._pixels(omega)
        return self.radiance[i, j].astype(np.float64) * self.scale

    def pdf(self, omega) -> np.ndarray:
        """(n,) solid-angle density (sr⁻¹) with which :meth:`directions` draws ω (n, 3):
        e(ω) / ∫ e dω of the summed map (piecewise constant; 0 where the map is black)."""
        dist = self._distribution
        if not dist.total > 0:
            return np.zeros(len(np.asarray(omega)))
        i, j = self._pixels(omega)
        return self.radiance[i, j].sum(axis=1, dtype=np.float64) / dist.total

    def samples(self, count: int, start: int = 0) -> tuple[DirectionalLight, ...]:
        """``count`` directions (indices ``start`` ..), each giving one directional light
        per component (sample-major: K lights of sample ``start``, then ``start + 1``).

        Each travels along −ω with irradiance ``e_k(ω) / pdf(ω) / count`` (module docstring).
        """
        omega, irradiance = self.directions(count, start)
        return tuple(DirectionalLight(direction=tuple(-w), intensity=float(e_k) / max(count, 1), group=g)
                     for w, row in zip(omega, irradiance, strict=True)
                     for g, e_k in zip(self.groups, row, strict=True))
