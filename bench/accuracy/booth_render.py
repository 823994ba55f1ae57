"""One render of the booth scene (:mod:`bench.accuracy.booth_scene`) in each renderer, timed.

Used by :mod:`bench.accuracy.booth_compare` (ladders, references) and by the environment's
orientation check (:func:`bench.accuracy.booth_environment.orientation_check`).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from bench.accuracy.booth_scene import FLOOR_ALBEDO, SCENES, floor_rect, load_scene, part_only, scene_dict
from bench.accuracy.mitsuba_compare import write_ply

EXPOSURE = 1.0


def our_pipeline(path: Path, material: Path, size, lighting, sampling: str = "auto"):
    """Our pipeline on the booth scene (floor, ``lighting``, ``quality.sampling``), rendered
    once (cold)."""
    from app.core.pipeline import Pipeline

    pipe = Pipeline.from_file(path, size=size, material=str(material), illuminant="D65")
    bounds = tuple(tuple(map(float, np.ravel(b))) for b in pipe.scene.bounds)
    pipe.update(**lighting.ours(bounds), floor=True, floor_albedo=FLOOR_ALBEDO,
                exposure=EXPOSURE, spp=1, sampling=sampling)
    pipe.render()
    return pipe


def ours_at(pipe, spp: int):
    """(frame, wall ms) of a new render at ``spp`` passes (mesh and BVH kept)."""
    pipe.update(spp=int(spp))
    pipe._cache.clear()
    t0 = time.perf_counter()
    frame = pipe.render()
    return frame, (time.perf_counter() - t0) * 1e3


def mitsuba_at(mi, scene, spp: int, seed: int = 0):
    """(XYZA image (H, W, 4) on our XYZ scale, wall ms)."""
    t0 = time.perf_counter()
    img = np.array(mi.render(scene, spp=int(spp), seed=int(seed)))
    ms = (time.perf_counter() - t0) * 1e3
    img[..., :3] *= 100.0 * np.pi * EXPOSURE
    return img, ms


def scene_pair(mi, name: str, material: Path, tmp: Path, size, lighting, sampling: str = "auto") -> tuple:
    """(our pipeline rendered once, Mitsuba's scene with its JIT warmed up, floor's part index)."""
    pipe = our_pipeline(SCENES[name], material, size, lighting, sampling)
    mesh = pipe._last_mesh
    floor_index = mesh.part_names.index("floor")
    ply = tmp / f"{name}.ply"
    write_ply(part_only(mesh, floor_index), ply)
    scene = load_scene(mi, scene_dict(ply, floor_rect(mesh, floor_index), pipe.camera(),
                                      lighting.emitters(mi, pipe.settings.lights.sources), 1))
    mitsuba_at(mi, scene, 1)  # JIT warm-up
    return pipe, scene, floor_index
