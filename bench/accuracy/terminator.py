"""Shadow terminator: a Lambertian sphere lit at 90° to the view against the analytic answer.

The scene: a UV sphere of radius :data:`RADIUS` mm with exact vertex normals (4k or 40k
triangles, :data:`SPHERES`), seen along +y, lit by a directional light at 90° to the view (:data:`LIGHT`), so
the terminator runs through the middle of the disc. The analytic answer of a pixel is the
true sphere hit by the pixel's centre ray: Y = 100 ρ max(0, N·l) (a white diffuser facing a
unit light is Y = 100). Ours is the same Lambertian of the G-buffer: Y = 100 ρ cos θi V
(θi against the shading normal, V the shadow ray's visibility); a flat grey's colour is that
of the white, so ΔE00 compares lightness only and nothing but the geometry (tessellation,
shading normal, shadow rays) is measured. Pixels both hit are compared; the terminator band
is the analytic cos θi < :data:`BAND_COS`.

``python -m bench.accuracy.terminator [--size 640] [--off]`` prints the figures as JSON.
"""

from __future__ import annotations

import numpy as np

import cad
import spectral
from spectral import colorimetry

RADIUS = 5.0
#: name -> (rings, segments): 2 · rings · segments triangles
SPHERES = {"4k": (32, 64), "40k": (100, 200)}
ALBEDO = 0.8
#: the terminator band: analytic cos θi below this (lit side) and the dark pixels next to it
BAND_COS = 0.05
#: shading-normal cos θi bins of the visibility profile
COS_BINS = (0.0, 0.02, 0.05, 0.1, 0.2)
#: travelling along −x tilted 35° down about the view axis: at 90° to the view, and the
#: terminator crosses the sphere's rings and segments (along −x it would follow a meridian
#: of triangle edges and no triangle would straddle it)
LIGHT = cad.DirectionalLight(direction=(-np.cos(np.radians(35.0)), 0.0, -np.sin(np.radians(35.0))))


def uv_sphere(rings: int, segments: int, radius: float = RADIUS) -> cad.Mesh:
    """A UV sphere at the origin with exact normals (p/r), tangents ∂P/∂φ (0 at the poles)."""
    th = np.linspace(0, np.pi, rings + 1)
    ph = np.linspace(0, 2 * np.pi, segments + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1).reshape(-1, 3)
    tang = np.stack([-np.sin(P), np.cos(P), np.zeros_like(P)], -1).reshape(-1, 3)
    tang[np.isclose(np.sin(T).ravel(), 0)] = 0
    i = (np.arange(rings)[:, None] * (segments + 1) + np.arange(segments)[None, :]).ravel()
    tris = np.concatenate([np.stack([i, i + segments + 1, i + segments + 2], 1),
                           np.stack([i, i + segments + 2, i + 1], 1)])
    keep = ~np.isclose(np.linalg.norm(np.cross(n[tris[:, 1]] - n[tris[:, 0]],
                                               n[tris[:, 2]] - n[tris[:, 0]]), axis=1), 0)
    tris = tris[keep].astype(np.int32)  # the poles' zero-area triangles
    uv = np.stack([P.ravel(), T.ravel()], 1)
    return cad.Mesh(radius * n, tris, n, uv, tang, np.zeros(len(tris), np.int32),
                    np.zeros(len(tris), np.int32), ("sphere",))


def sphere(name: str) -> cad.Mesh:
    return uv_sphere(*SPHERES[name])


def view(size: int = 320) -> cad.Camera:
    """The sphere filling ~85 % of a square view along +y."""
    return cad.Camera(eye=(0.0, -40.0, 0.0), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0),
                      fov_deg=17.0, width=size, height=size)


def analytic_cos(camera: cad.Camera, light=LIGHT, radius: float = RADIUS) -> tuple:
    """(hit (H, W) bool, cos θi (H, W)) of the true sphere at each pixel centre."""
    o, d = camera.rays()
    b = np.einsum("ij,ij->i", o, d)
    disc = b * b - (np.einsum("ij,ij->i", o, o) - radius * radius)
    hit = disc > 0
    t = -b - np.sqrt(np.where(hit, disc, 0.0))
    normal = (o + t[:, None] * d) / radius
    cos = normal @ -np.asarray(light.direction, float) / np.linalg.norm(light.direction)
    shape = (camera.height, camera.width)
    return hit.reshape(shape), np.where(hit, cos, 0.0).reshape(shape)


def ours_cos(gb, k: int = 0) -> np.ndarray:
    """(H, W) cos θi · V of light k (the Lambertian's geometric factor), 0 at misses."""
    return np.where(gb.hit, np.cos(gb.theta_i[k]) * gb.visibility[k], 0.0)


def delta_E(cos_a, cos_b, albedo: float = ALBEDO) -> np.ndarray:
    """ΔE00 of two grey Lambertian pixels with geometric factors ``cos_a``, ``cos_b``."""
    white = colorimetry.illuminant_white_XYZ(spectral.illuminant("D65"))
    grey = lambda c: albedo * np.clip(c, 0, None)[..., None] * white  # noqa: E731
    return colorimetry.delta_E00_XYZ(grey(cos_a), grey(cos_b), white)


def measure(name: str, size: int = 320, *, terminator: bool = True) -> dict:
    """ΔE00 (all pixels both hit, and the terminator band) and visibility near the terminator."""
    cam = view(size)
    gb = cad.raycast(sphere(name), cam, [LIGHT], terminator=terminator)
    hit_a, cos_a = analytic_cos(cam)
    both = gb.hit & hit_a
    d = delta_E(ours_cos(gb)[both], cos_a[both])
    band = (cos_a[both] < BAND_COS) & (cos_a[both] > -BAND_COS)
    cos_s = np.cos(gb.theta_i[0])[both]
    vis = gb.visibility[0][both]
    profile = {}
    for lo, hi in zip(COS_BINS[:-1], COS_BINS[1:], strict=True):
        sel = (cos_s > lo) & (cos_s <= hi)
        profile[f"{lo:g}-{hi:g}"] = float(vis[sel].mean()) if sel.any() else float("nan")
    lit_geo = np.einsum("...q,q->...", gb.geometric_normal, -np.asarray(LIGHT.direction))[both]
    return {"sphere": name, "triangles": int(gb.stats["n_triangles"]), "size": size,
            "terminator": terminator, "pixels": int(both.sum()),
            "dE00_p95": float(np.percentile(d, 95)), "dE00_max": float(d.max()),
            "dE00_mean": float(d.mean()), "band_pixels": int(band.sum()),
            "band_dE00_p95": float(np.percentile(d[band], 95)),
            "band_dE00_max": float(d[band].max()),
            "visibility_by_shading_cos": profile,
            "lit_where_analytic_dark": int(((cos_a[both] <= 0) & (vis > 0)).sum()),
            "lit_where_flat_triangle_dark": int(((lit_geo < 0) & (vis > 0)).sum())}


def main(argv=None) -> int:
    import argparse
    import json

    ap = argparse.ArgumentParser(description="Lambertian sphere terminator vs the analytic answer.")
    ap.add_argument("--size", type=int, default=320)
    ap.add_argument("--off", action="store_true", help="shadow rays from the flat triangle")
    args = ap.parse_args(argv)
    res = [measure(n, args.size, terminator=not args.off) for n in SPHERES]
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
