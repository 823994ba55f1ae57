"""The environment-lit case of the booth comparison (``booth_compare --lighting environment``).

The light is a distant lat-long environment, grey (R = G = B), so that both renderers give
every pixel of it the same spectrum, D65:

* ours splits an RGB map into the light groups ``env:R|G|B`` with the illuminants
  ``mallett2019:R|G|B`` = b_k(λ) · D65(λ); Mallett & Yuksel's basis sums to 1 at every
  wavelength (1 ± 1e-5 over 380–780 nm, :func:`spectra_check`), so a grey pixel emits D65;
* Mitsuba's spectral ``envmap`` upsamples RGB with its sRGB model (a grey is a flat
  spectrum: the sigmoid of a constant) times its D65 whitepoint; :func:`spectra_check`
  evaluates the emitter and finds its spectrum / Mitsuba's D65 constant to float precision.

Structure: :func:`sky_window` is analytic (a sky brighter towards the zenith, a soft-edged
bright window behind the part, a dark ground), written to a temporary EXR per renderer at
that renderer's own pixel positions (:func:`write_maps`): ours has pixel *centres* at
θ = π (i + ½) / H (:mod:`cad.environment`), Mitsuba's envmap interpolates bilinearly between
*nodes* at θ = π i / (H − 1) with column centres at u = (j + ½) / W (its ``eval_spectrum``).
Mitsuba's envmap is y-up, u = atan2(x, −z) / 2π; :data:`ENV_TO_WORLD` (a rotation, det + 1)
takes its local frame onto ours (z up, the image's centre column along +x, unmirrored), so
that column j is the same azimuth in both. :func:`orientation_check` renders maps of one
bright pixel in four directions in both renderers and checks that each lights the side it
should.

Radiance scale: our grey map of radiance L lights an upward white at Y = 100 π L
(:mod:`cad.environment`); Mitsuba's emitter of pixel value L emits L · ``scale`` · D65_mi(λ),
so ``scale`` = ∫ȳ / ∫ȳ D65_mi (:func:`envmap_scale`) puts its film (÷ ∫ȳ, × 100 π, as in
:mod:`bench.accuracy.booth_compare`) on our scale.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

import spectral
from cad.environment import latlong_directions
from spectral import colorimetry
from spectral.io.environment_maps import write_exr_rgb

#: our map: H × 2H pixels (0.7° each)
HEIGHT = 256
#: sky radiance at the horizon and its rise to the zenith (L = a + b cos θ), the ground below
SKY, SKY_RISE, GROUND = 0.10, 0.15, 0.03
#: the window: azimuth and elevation of its centre, half-width and half-height (degrees),
#: radiance; behind the part as the iso camera sees it (the camera is at azimuth −45°)
WINDOW = (135.0, 35.0, 22.0, 15.0, 3.0)
#: width of the soft edges (window, horizon), degrees: smooth against both interpolations
EDGE_DEG = 4.0
#: Mitsuba envmap local (y up, u = atan2(x, −z) / 2π) -> our world (z up): local x -> +y,
#: y -> +z, z -> +x
ENV_TO_WORLD = np.array([[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0],
                         [0.0, 0.0, 0.0, 1.0]])


def _smoothstep(x: np.ndarray) -> np.ndarray:
    t = np.clip(x, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def sky_window(d: np.ndarray) -> np.ndarray:
    """Grey radiance (...,) of unit directions ``d`` (..., 3), z up (see the constants)."""
    d = np.asarray(d, float)
    el = np.degrees(np.arcsin(np.clip(d[..., 2], -1.0, 1.0)))
    az = np.degrees(np.arctan2(d[..., 1], d[..., 0]))
    up = _smoothstep(el / EDGE_DEG + 0.5)
    L = up * (SKY + SKY_RISE * np.clip(d[..., 2], 0.0, 1.0)) + (1.0 - up) * GROUND
    azimuth, elevation, half_w, half_h, radiance = WINDOW
    daz = (az - azimuth + 180.0) % 360.0 - 180.0
    inside = np.minimum(half_w - np.abs(daz) * np.cos(np.radians(el)), half_h - np.abs(el - elevation))
    w = _smoothstep(inside / EDGE_DEG + 0.5)
    return L * (1.0 - w) + radiance * w


def mitsuba_directions(height: int, width: int) -> np.ndarray:
    """(H, W, 3) world directions of the nodes of Mitsuba's envmap of ``height`` rows and
    ``width`` columns, through :data:`ENV_TO_WORLD` (its ``uv_to_direction``:
    θ = π v, φ = 2π u, local (sin φ sin θ, cos θ, −cos φ sin θ); node (i, j) at
    u = (j + ½) / W, v = i / (H − 1))."""
    theta = np.pi * np.arange(height) / (height - 1)
    phi = 2.0 * np.pi * (np.arange(width) + 0.5) / width
    st = np.sin(theta)[:, None]
    local = np.stack(np.broadcast_arrays(np.sin(phi) * st, np.cos(theta)[:, None], -np.cos(phi) * st),
                     axis=-1)
    return local @ ENV_TO_WORLD[:3, :3].T


def grey(L: np.ndarray) -> np.ndarray:
    return np.repeat(np.asarray(L, np.float32)[..., None], 3, axis=-1)


def write_maps(tmp: Path, radiance=sky_window, height: int = HEIGHT) -> tuple[Path, Path]:
    """(ours, Mitsuba's) EXR of ``radiance(d)``, each at its renderer's pixel positions:
    ours H × 2H at the pixel centres, Mitsuba's (H + 1) × 2H at its nodes."""
    ours = write_exr_rgb(tmp / "env-ours.exr", grey(radiance(latlong_directions(height, 2 * height))))
    theirs = write_exr_rgb(tmp / "env-mitsuba.exr",
                           grey(radiance(mitsuba_directions(height + 1, 2 * height))))
    return ours, theirs


def _interactions(mi, wl: np.ndarray):
    """Surface interactions carrying ``wl`` (nm) four at a time (Mitsuba's spectral bundles)."""
    import drjit as dr

    pad = np.concatenate([wl, np.full((-wl.size) % 4, wl[-1])]).reshape(-1, 4)
    si = dr.zeros(mi.SurfaceInteraction3f, pad.shape[0])
    si.wavelengths = mi.Spectrum(*(pad[:, k].copy() for k in range(4)))
    return si


def _unbundle(values, n: int) -> np.ndarray:
    return np.array(values).reshape(4, -1).T.ravel()[:n]


def mitsuba_d65(mi, wl: np.ndarray) -> np.ndarray:
    """Mitsuba's own D65 (the envmap's whitepoint) at wavelengths ``wl`` (nm)."""
    return _unbundle(mi.load_dict({"type": "d65"}).eval(_interactions(mi, wl)), wl.size)


def envmap_scale(mi) -> float:
    """∫ȳ / ∫ȳ D65_mi on a 1 nm grid: Mitsuba's grey pixel L then has film Y = L."""
    wl = spectral.make_grid(380.0, 780.0, 1.0)
    ybar = colorimetry.cmfs(wl)[:, 1]
    return float(ybar.sum() / (ybar @ mitsuba_d65(mi, wl)))


def envmap_dict(path: Path, scale: float) -> dict:
    return {"type": "envmap", "filename": str(path), "to_world": ENV_TO_WORLD, "scale": scale}


def spectra_check(mi) -> dict:
    """The spectra a grey map emits in both renderers, checked (module docstring)."""
    from colour.recovery import MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019 as basis

    wl = spectral.make_grid(380.0, 780.0, 5.0)
    ours = spectral.rgb_basis(wl).sum(axis=0) / spectral.illuminant("D65", wl)
    env = mi.load_dict({"type": "envmap", "bitmap": mi.Bitmap(np.full((8, 16, 3), 0.3, np.float32))})
    si = _interactions(mi, wl)
    si.wi = mi.Vector3f(0.3, -0.5, 0.2)
    theirs = _unbundle(env.eval(si), wl.size) / (0.3 * mitsuba_d65(mi, wl))
    s = basis.values.sum(axis=1)
    return {"mallett2019_basis_sum_min_max": [float(s.min()), float(s.max())],
            "ours_grey_over_D65_over_its_max_min_max": [float(ours.min() / ours.max()), 1.0],
            "mitsuba_grey_over_its_D65_min_max": [float(theirs.min()), float(theirs.max())],
            "mitsuba_D65_over_ours_at_560nm": float(mitsuba_d65(mi, np.array([560.0]))[0]),
            "envmap_scale": envmap_scale(mi)}


@dataclass(frozen=True)
class EnvironmentLighting:
    """The environment as lighting of both renderers (the lighting protocol of
    :mod:`bench.accuracy.booth_scene`)."""

    ours_map: Path
    mitsuba_map: Path
    name = "environment"

    @classmethod
    def write(cls, tmp: Path, radiance=sky_window, height: int = HEIGHT) -> EnvironmentLighting:
        return cls(*write_maps(tmp, radiance, height))

    def ours(self, bounds) -> dict:
        """Pipeline changes: the map as the only light (groups env:R|G|B, their Mallett bases)."""
        from app.core.settings import LightSpec

        return {"lights": (LightSpec(kind="environment", file=str(self.ours_map), group="env"),)}

    def emitters(self, mi, lights) -> dict:
        return {"environment": envmap_dict(self.mitsuba_map, envmap_scale(mi))}

    def describe(self) -> dict:
        return {"lighting": self.name, "height": HEIGHT, "sky": [SKY, SKY_RISE], "ground": GROUND,
                "window_az_el_halfw_halfh_L": list(WINDOW), "edge_deg": EDGE_DEG}

    def checks(self, mi, material: Path, tmp: Path) -> dict:
        return {"spectra": spectra_check(mi), "orientation_check": orientation_check(mi, material, tmp)}


# ---------------------------------------------------------------------- orientation check
#: the bright pixel's directions: azimuths (degrees, from +x towards +y) at one elevation
CHECK_AZIMUTHS, CHECK_ELEVATION, CHECK_HEIGHT = (0.0, 90.0, 180.0, 270.0), 35.0, 32
#: a part pixel "faces" the light when n · d > 0; the share of the part's Y it must hold,
#: and the least cosine between the shadow's offset from the part and −d (horizontal)
FACING_MIN, SHADOW_COS_MIN = 0.9, 0.7


def unit(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    return np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])


def bright_pixel_map(d: np.ndarray, height: int = CHECK_HEIGHT) -> np.ndarray:
    """(H, 2H, 3) black map with one grey pixel, the one of our map nearest ``d``, of
    irradiance 1 at normal incidence (radiance 1 / its solid angle)."""
    from cad.environment import pixel_solid_angles

    dirs = latlong_directions(height, 2 * height)
    i, j = np.unravel_index(np.argmax(dirs @ d), dirs.shape[:2])
    L = np.zeros((height, 2 * height), np.float32)
    L[i, j] = 1.0 / pixel_solid_angles(height, 2 * height)[i]
    return grey(L)


def _sides(Y: np.ndarray, gb, mask, floor_index: int, d: np.ndarray) -> dict:
    """Share of the part's Y on pixels facing ``d``; cosine between the floor shadow's offset
    from the part (world xy) and −d's horizontal part."""
    part = mask & (gb.part_id != floor_index)
    floor = mask & (gb.part_id == floor_index)
    n = gb.shading_normal[part].astype(float)
    facing = float(Y[part][n @ d > 0].sum() / max(Y[part].sum(), 1e-12))
    xy = gb.position[..., :2].astype(float)
    dark = floor & (Y < 0.5 * np.median(Y[floor]))
    offset = xy[dark].mean(axis=0) - xy[part].mean(axis=0)
    away = -d[:2] / np.linalg.norm(d[:2])
    return {"facing_share": facing, "shadow_cos": float(offset @ away / np.linalg.norm(offset))}


def orientation_check(mi, material: Path, tmp: Path, size=(96, 72), spp_ours: int = 16,
                      spp_mi: int = 64) -> dict:
    """One bright pixel (the same file in both renderers) at each of :data:`CHECK_AZIMUTHS`:
    in both, the soap box's lit pixels face it and its shadow falls away from it, and each
    of our images is most like Mitsuba's of the same map (Y correlation)."""
    from bench.accuracy import booth_render as bc
    from bench.accuracy.mitsuba_compare import erode, orient

    ours, theirs, rows = [], [], []
    for az in CHECK_AZIMUTHS:
        d = unit(az, CHECK_ELEVATION)
        path = write_exr_rgb(tmp / f"bright-{az:g}.exr", bright_pixel_map(d))
        light = EnvironmentLighting(path, path)
        pipe, scene, floor_index = bc.scene_pair(mi, "soapbox", material, tmp, size, light)
        frame, _ = bc.ours_at(pipe, spp_ours)
        img, _ = bc.mitsuba_at(mi, scene, spp_mi)
        flip, _ = orient(pipe.coverage(), img[..., 3])
        img = img[:, ::-1] if flip else img
        gb = pipe.gbuffer()
        mask = erode(gb.hit & (img[..., 3] > 0.999))
        ours.append(frame.XYZ[..., 1][mask].astype(float))
        theirs.append(img[..., 1][mask].astype(float))
        rows.append({"azimuth": az, "elevation": CHECK_ELEVATION,
                     "ours": _sides(frame.XYZ[..., 1], gb, mask, floor_index, d),
                     "mitsuba": _sides(img[..., 1], gb, mask, floor_index, d)})
    corr = np.array([[np.corrcoef(o, t)[0, 1] for t in theirs] for o in ours])
    passed = all(r[w]["facing_share"] > FACING_MIN and r[w]["shadow_cos"] > SHADOW_COS_MIN
                 for r in rows for w in ("ours", "mitsuba")) and bool(
        (corr.argmax(axis=1) == np.arange(len(rows))).all())
    return {"directions": rows, "Y_correlation_ours_rows_mitsuba_columns": corr.tolist(),
            "passed": passed, "size": list(size), "spp_ours": spp_ours, "spp_mitsuba": spp_mi}


def main() -> int:
    """Print the spectra and orientation checks (about a minute)."""
    import json
    import tempfile

    from bench.accuracy.mitsuba_compare import MitsubaSample, measured_material, mitsuba

    mi = mitsuba()
    with tempfile.TemporaryDirectory() as tmp:
        mat = Path(tmp) / "mitsuba-roughplastic.h5"
        measured_material(MitsubaSample(mi)).save(mat)
        out = {"spectra": spectra_check(mi), "orientation_check": orientation_check(mi, mat, Path(tmp))}
    print(json.dumps(out, indent=1))
    return 0 if out["orientation_check"]["passed"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
