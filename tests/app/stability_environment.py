"""Stability rows for environment light (issue 12), rows of ``test_stability``'s table.

Two hostile environments, lat-long :data:`HEIGHT` × 2 :data:`HEIGHT`, grey:

* a **grazing band**: radiance :data:`BAND_L` in the pixel rows whose centres lie within
  :data:`BAND_DEG` above the horizon (θ 87.2–90°), black elsewhere (and the same band just
  *below* the horizon, for the leak check);
* a **sun** :data:`SUN_RATIO` times brighter than a uniform sky (one pixel, 0.7°, at
  :data:`SUN_AZ_EL`).

They light a sphere resting on the booth floor (:func:`cad.with_floor`), glossy
(``glossy-plastic``) or diffuse (``matte-paint``), through the product pipeline, and an
open plane through ``cad`` alone. Renders are cached per (material, map, view, passes):
the rows of one scene share them.

What handles the sun: the sampler (:mod:`cad.environment`) draws directions in proportion
to the summed map times each pixel's solid angle, so every sample carries the same
irradiance ∫ e dω, sun or sky; the sun gets its power share of the samples (the
scrambled Halton points stratify that share) and no sample is a firefly. Measured by the
sun rows against the same sky without the sun (docs/bench/stability.md): no clamp needed.
"""

from __future__ import annotations

import tempfile
from functools import cache, lru_cache
from pathlib import Path

import numpy as np

import cad
from cad.environment import EnvironmentLight, latlong_directions, pixel_solid_angles

HEIGHT = 256
#: the band: rows within this many degrees of the horizon, and its radiance
BAND_DEG, BAND_L = 3.0, 20.0
#: the sun: its radiance over the sky's, where it is (azimuth, elevation, degrees), the sky's radiance
SUN_RATIO, SUN_AZ_EL, SKY_L = 1e4, (120.0, 40.0), 0.3
SPHERE_R = 10.0  # mm
SIZE = (48, 36)
#: passes of the convergence check (cumulative: one accumulation, read at each; the leak
#: checks' other views take the first)
LADDER = (64, 256)
#: the sun's four disjoint blocks of passes
BLOCK, BLOCKS = 32, 4
MATERIALS = {"glossy": "glossy-plastic", "diffuse": "matte-paint"}
_WORKDIR: list = []


def _workdir() -> Path:
    if not _WORKDIR:  # removed when the process ends (TemporaryDirectory's finaliser)
        _WORKDIR.append(tempfile.TemporaryDirectory(prefix="stability-env-"))
    return Path(_WORKDIR[0].name)


def _theta(height: int = HEIGHT) -> np.ndarray:
    return np.degrees(np.arccos(latlong_directions(height, 2 * height)[..., 2]))


def band_map(below: bool = False, height: int = HEIGHT) -> np.ndarray:
    """(H, 2H) radiance: :data:`BAND_L` on the rows within :data:`BAND_DEG` of the horizon."""
    t = _theta(height)
    rows = (t > 90.0) & (t < 90.0 + BAND_DEG) if below else (t < 90.0) & (t > 90.0 - BAND_DEG)
    return np.where(rows, BAND_L, 0.0).astype(np.float32)


def band_edges(height: int = HEIGHT) -> tuple[float, float]:
    """θ (radians) of the above-horizon band's outer edges: its rows' bounds."""
    t = _theta(height)[:, 0]
    rows = np.flatnonzero((t < 90.0) & (t > 90.0 - BAND_DEG))
    return np.pi * rows[0] / height, np.pi * (rows[-1] + 1) / height


def sun_map(sun: bool = True, height: int = HEIGHT) -> np.ndarray:
    """(H, 2H) radiance: a uniform sky of :data:`SKY_L` (upper hemisphere) and one sun pixel."""
    d = latlong_directions(height, 2 * height)
    L = np.where(d[..., 2] > 0, SKY_L, 0.0)
    if sun:
        az, el = np.radians(SUN_AZ_EL)
        i, j = np.unravel_index(np.argmax(d @ [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az),
                                                np.sin(el)]), L.shape)
        L[i, j] = SKY_L * SUN_RATIO
    return L.astype(np.float32)


@cache
def _map_file(name: str) -> str:
    from spectral.io.environment_maps import write_exr_rgb

    maps = {"band": band_map, "band-below": lambda: band_map(below=True), "sun": sun_map,
            "sky": lambda: sun_map(sun=False)}
    L = maps[name]()
    return str(write_exr_rgb(_workdir() / f"{name}.exr", np.repeat(L[..., None], 3, axis=-1)))


@lru_cache(maxsize=1)
def _sphere_file() -> str:
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeSphere
    from OCP.BRepTools import BRepTools
    from OCP.gp import gp_Pnt

    path = _workdir() / "sphere.brep"
    BRepTools.Write_s(BRepPrimAPI_MakeSphere(gp_Pnt(0.0, 0.0, SPHERE_R), SPHERE_R).Shape(), str(path))
    return str(path)


@cache
def renders(material: str, env: str, view: str = "iso", ladder: tuple = LADDER) -> tuple:
    """(G-buffer of pass 0, XYZ frames at each of ``ladder``'s pass counts, band images at the
    last) of the sphere on the floor lit by the map ``env`` only."""
    from app.core.pipeline import Pipeline
    from app.core.settings import CameraSpec, LightSpec

    p = Pipeline.from_file(_sphere_file(), size=SIZE, material=MATERIALS[material], spp=ladder[-1])
    p.update(lights=(LightSpec(kind="environment", file=_map_file(env), group="env"),),
             floor=True, camera=CameraSpec(view=view))
    frames = [p.render(passes=n).XYZ.astype(np.float64) for n in ladder]
    return p.gbuffer(), frames, {g: np.asarray(b) for g, b in p.render().bands.items()}


def _floor(gb) -> np.ndarray:
    return gb.hit & (gb.part_id == gb.part_names.index("floor"))


def _interior(gb) -> np.ndarray:
    """Pixels whose 4 neighbours show the same part (silhouettes are jittered between passes)."""
    p = np.where(gb.hit, gb.part_id, -1)
    same = np.ones_like(gb.hit)
    for axis in (0, 1):
        for shift in (1, -1):
            same &= np.roll(p, shift, axis=axis) == p
    same[0], same[-1], same[:, 0], same[:, -1] = False, False, False, False
    return same & gb.hit


# ---------------------------------------------------------------------- the rows' measures
def open_plane_band() -> tuple[float, np.ndarray]:
    """Irradiance of an open plane under the band, mean over passes, against the exact
    ∫ L cos θ dω = π L (cos² θa − cos² θb) (θa, θb the band's row edges)."""
    from raycast_meshes import grid_plane, top_camera

    env = EnvironmentLight(band_map()[..., None], prefix="band")
    mesh, cam = grid_plane(10.0, n=8), top_camera(distance=30.0, fov=2.0, w=8, h=8)
    tracer = cad.Tracer(mesh)
    outs = []
    for p in range(LADDER[-1]):
        gb = cad.raycast(tracer, cam, list(env.samples(1, start=p)))
        outs.append((gb.visibility[0] * gb.light_scale[0] * np.cos(gb.theta_i[0]))[gb.hit])
    ta, tb = band_edges()
    exact = np.pi * BAND_L * (np.cos(ta) ** 2 - np.cos(tb) ** 2)
    return abs(float(np.mean(outs)) / exact - 1.0), np.concatenate(outs)


def band_leaks(material: str) -> tuple[float, np.ndarray]:
    """Negative signals or Y, plus lit pixels where no light can be: the floor's underside
    seen from below under the band above the horizon, the floor's top under the band below
    (interior pixels: a silhouette pixel's jittered passes also see the sphere, which light
    from below the horizon does reach past the floor's edge)."""
    gb, frames, bands = renders(material, "band")
    _, below, _ = renders(material, "band", view="bottom", ladder=(LADDER[0],))
    gb_top, from_below, _ = renders(material, "band-below", ladder=(LADDER[0],))
    negative = sum(int((b < 0).sum()) for b in bands.values()) + int((frames[-1][..., 1] < 0).sum())
    floor_top = _floor(gb_top) & _interior(gb_top)
    leaks = int((below[0][..., 1] > 0).sum()) + int((from_below[0][..., 1][floor_top] > 0).sum())
    return float(negative + leaks), np.concatenate([f.ravel() for f in (*frames, *below, *from_below)])


def band_convergence(material: str) -> tuple[float, np.ndarray]:
    """Largest relative change of the mean Y of the part and of the floor from
    :data:`LADDER`'s first to its last pass count."""
    gb, frames, _ = renders(material, "band")
    floor = _floor(gb)
    regions = (gb.hit & ~floor, floor)
    change = [abs(frames[0][..., 1][m].mean() / frames[-1][..., 1][m].mean() - 1.0) for m in regions]
    return float(max(change)), frames[-1]


def block_noise(material: str, env: str = "sun") -> tuple[float, np.ndarray]:
    """p99 over interior pixels of the relative std of Y over :data:`BLOCKS` disjoint
    blocks of :data:`BLOCK` passes (differences of the cumulative means: relighting is linear)."""
    ladder = tuple(BLOCK * (k + 1) for k in range(BLOCKS))
    gb, frames, _ = renders(material, env, ladder=ladder)
    sums = [n * f[..., 1] for n, f in zip(ladder, frames, strict=True)]
    blocks = np.stack([(s - prev) / BLOCK for s, prev in zip(sums, [0.0, *sums[:-1]], strict=True)])
    m = _interior(gb)
    mean = blocks.mean(axis=0)[m]
    rel = blocks.std(axis=0, ddof=1)[m] / np.maximum(mean, 1e-6 * mean.max())
    return float(np.percentile(rel, 99)), blocks


def sun_share() -> tuple[float, np.ndarray]:
    """|share of :data:`LADDER`[1] samples in the sun pixel / its share of ∫ e dω − 1|."""
    L = sun_map()
    env = EnvironmentLight(L[..., None])
    omega, E = env.directions(LADDER[-1])
    h = L.shape[0]
    power = L * pixel_solid_angles(h, 2 * h)[:, None]
    i, j = np.unravel_index(np.argmax(L), L.shape)
    in_sun = (latlong_directions(h, 2 * h)[i, j] @ omega.T) > np.cos(np.radians(180.0 / h))
    return abs(float(in_sun.mean()) / float(power[i, j] / power.sum()) - 1.0), E


def rows():
    """(case, method, fn, tolerance, what) of each environment row."""
    lo, hi = np.degrees(band_edges())
    band = f"grazing environment light (band θ {lo:.1f}–{hi:.0f}°)"
    yield band, f"open plane, {LADDER[-1]} passes", open_plane_band, 0.02, \
        "irradiance vs the exact band integral (relative)"
    for material in MATERIALS:
        yield band, f"{material} sphere + floor, {LADDER[-1]} passes", \
            lambda m=material: band_leaks(m), 0.0, \
            "negative signals or Y + lit pixels under the floor or by light from below it"
        yield band, f"{material} sphere + floor, mean Y {LADDER[0]} vs {LADDER[-1]} passes", \
            lambda m=material: band_convergence(m), 0.05, "relative change, part or floor"
    sun = f"sun {SUN_RATIO:.0e} × the sky (one 0.7° pixel)"
    yield sun, f"sampler, {LADDER[-1]} samples", sun_share, 0.1, \
        "samples in the sun vs its power share (relative)"
    for material in MATERIALS:
        yield sun, f"{material} sphere + floor, {BLOCKS} × {BLOCK} passes", \
            lambda m=material: block_noise(m), 0.5, "p99 relative std of Y over blocks"
    for material in MATERIALS:  # the sun rows' baseline: the same sky without its sun
        yield "the same sky without the sun", f"{material} sphere + floor, {BLOCKS} × {BLOCK} passes", \
            lambda m=material: block_noise(m, "sky"), 0.5, "p99 relative std of Y over blocks"
