"""Material swatches: a small sphere and a flat patch in a material, through the render stages.

No separate renderer: the swatch builds G-buffer arrays for a unit sphere seen from +z
(orthographic) under one directional light, then runs the pipeline's own pure stages on
them: ``spectral.shade`` (the material table lookup), the relight matrix k Aᵀ W G, and
:func:`app.core.stages.display` (profile and conversion method). A swatch therefore
shows what a part in that material looks like in the viewport, under the same
illuminant, estimation matrix and display.

The light comes from 45° off the view axis (upper left), so the sphere shows the
diffuse body, the specular highlight (half-way between light and eye) and the terminator.
The patch colour is a flat patch facing the light (θi = 0) seen at θo = 45° in the
tangent's plane (φo = 0): a white diffuser there is Y = 100; a specular highlight is not
in view, so the colour is the material's body colour (what matching a CAD colour needs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import cad.frames as frames
import spectral
from app.core import stages

#: unit direction towards the light (world, eye on +z): 45° from the view axis
LIGHT_DIR = np.array([-0.5, 0.5, np.sqrt(0.5)])
#: the patch's local angles (radians): light along the normal, eye at 45° in the tangent plane
PATCH_ANGLES = (0.0, 0.0, np.radians(45.0), 0.0)
GROUP = "key"


@dataclass(frozen=True)
class SwatchSpec:
    """Everything a swatch depends on besides the material (the cache key's second half)."""

    illuminant: str = "D65"
    profile: str = "sRGB"
    method: str = "spectral"
    estimator: str = "wiener"
    prior: str = "ohta"
    noise: str = "camera"
    wavelength_step: float = 5.0
    exposure: float = 1.0
    size: int = 64

    @classmethod
    def of(cls, settings, size: int = 64) -> SwatchSpec:
        """The swatch spec of render settings (their illuminant, display and estimation)."""
        s = settings
        return cls(str(s.illuminant), str(s.display.profile), s.display.method, s.estimator,
                   str(s.prior), str(s.noise), float(s.wavelength_step), float(s.exposure), int(size))


@dataclass(frozen=True, eq=False)
class Swatch:
    """A rendered swatch.

    Attributes
    ----------
    image : (size, size, 3) uint8, the sphere (background black).
    patch_srgb : (3,) uint8, the flat patch's displayed colour.
    patch_XYZ : (3,) float, the patch's XYZ (white diffuser facing the light: Y = 100).
    """

    image: np.ndarray
    patch_srgb: np.ndarray
    patch_XYZ: np.ndarray

    @property
    def hex(self) -> str:
        return "#{:02x}{:02x}{:02x}".format(*(int(v) for v in self.patch_srgb))


def sphere_gbuffer(size: int) -> dict:
    """Local angles of a unit sphere filling a ``size``² image seen from +z, light :data:`LIGHT_DIR`.

    Returns the arrays ``spectral.shade`` takes: theta_i, phi_i, visibility, light_scale
    (1, H, W); theta_o, phi_o, part_id (H, W); hit (H, W) bool. The tangent is world x
    projected on the tangent plane (the frame ``cad.frames`` builds for a mesh).
    """
    c = (np.arange(size) + 0.5) / size * 2.0 - 1.0
    x, y = np.meshgrid(c, -c)  # image rows go down, world y up
    hit = x * x + y * y < 1.0
    n = np.stack([x[hit], y[hit], np.sqrt(1.0 - x[hit] ** 2 - y[hit] ** 2)], axis=1).astype(np.float32)
    view = np.array([[0.0, 0.0, 1.0]], np.float32)
    _, n, t, b = frames.orient_frame(n, n, np.broadcast_to(np.float32([1, 0, 0]), n.shape).copy(), view)
    light = LIGHT_DIR.astype(np.float32)[None]
    ti, pi, cos_i = frames.local_angles(light, n, t, b)
    to, po, _ = frames.local_angles(view, n, t, b)
    per_light = ("theta_i", "phi_i", "visibility", "light_scale")
    out = {k: np.zeros((1, size, size), np.float32) for k in per_light}
    out.update({k: np.zeros((size, size), np.float32) for k in ("theta_o", "phi_o")})
    out["theta_i"][0][hit], out["phi_i"][0][hit] = ti, pi
    out["visibility"][0][hit] = (cos_i > 0).astype(np.float32)
    out["light_scale"][0][hit] = 1.0
    out["theta_o"][hit], out["phi_o"][hit] = to, po
    out["part_id"] = np.where(hit, 0, -1).astype(np.int32)
    out["hit"] = hit
    return out


def patch_gbuffer() -> dict:
    """The 1 × 1 G-buffer of the flat patch (:data:`PATCH_ANGLES`), same keys as :func:`sphere_gbuffer`."""
    ti, pi, to, po = PATCH_ANGLES
    one = lambda v: np.full((1, 1, 1), v, np.float32)  # noqa: E731
    return {"theta_i": one(ti), "phi_i": one(pi), "visibility": one(1.0), "light_scale": one(1.0),
            "theta_o": np.full((1, 1), to, np.float32), "phi_o": np.full((1, 1), po, np.float32),
            "part_id": np.zeros((1, 1), np.int32), "hit": np.ones((1, 1), bool)}


def _displayed(gb: dict, material, spec: SwatchSpec, wl, G, S) -> tuple[np.ndarray, np.ndarray]:
    """(sRGB (H, W, 3) uint8, XYZ (K, 3)) of a G-buffer through shade -> relight -> display."""
    bands = spectral.shade(gb["theta_i"], gb["phi_i"], gb["theta_o"], gb["phi_o"], gb["visibility"],
                           gb["light_scale"], gb["part_id"], gb["hit"], [material], [GROUP])
    hit = gb["hit"]
    index = np.flatnonzero(hit.ravel())
    M = spectral.relight_matrix(G, S, wl, exposure=spec.exposure)
    XYZ = stages.relight(bands, {GROUP: M}, hit, index)
    profile = stages.display_profile(spec.profile, wl)
    shown = stages.display(XYZ, hit, index, profile, spec.method, spectra=lambda: spectral.spectral_radiance(
        bands[GROUP][hit], G, S, wl, exposure=spec.exposure))
    return shown.srgb, np.asarray(XYZ, float)


def render_swatch(material, spec: SwatchSpec) -> Swatch:
    """The sphere image and patch colour of ``material`` (a loaded material object) under ``spec``.

    Parameters
    ----------
    material : ``spectral.MeasuredBRDF`` or any material with ``.evaluate`` and ``.H``.
    spec : illuminant, display and estimation (:class:`SwatchSpec`).
    """
    wl = stages.wavelength_grid(spec.wavelength_step)
    G = stages.estimation_matrix(material, spec.estimator, spec.prior, spec.noise, wl)
    S = spectral.illuminant(spec.illuminant, wl)
    image, _ = _displayed(sphere_gbuffer(spec.size), material, spec, wl, G, S)
    patch, XYZ = _displayed(patch_gbuffer(), material, spec, wl, G, S)
    return Swatch(image, patch.reshape(3), XYZ.reshape(3))
