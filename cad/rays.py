"""Rays from surface points in given directions: how far each travels before it hits the mesh.

For directions drawn per pixel (BRDF sampling in :mod:`app.core.mis`) rather than towards
a light. The origin is lifted off the surface exactly as a shadow ray's is
(:data:`cad.cast.SHADOW_OFFSET` of the scene extent, to the side of the geometric normal
the ray leaves by), so a direction and a light sample in that direction see the same
occluders.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from cad.cast import BLOCK_RAYS, SHADOW_OFFSET

#: embree's answer for a ray that hits nothing (``query="DISTANCE"``)
_MISS = 1e30


def trace_distance(tracer, points_mm, geometric_normals, directions, *,
                   threads: int | None = None) -> np.ndarray:
    """Distance (mm) along each ray to the first triangle of ``tracer``; inf where it escapes.

    Parameters
    ----------
    tracer : cad.Tracer
    points_mm : (n, 3) ray origins on the surface, world mm.
    geometric_normals : (n, 3) unit geometric normals there (either orientation).
    directions : (n, 3) unit directions.
    threads : worker threads (default ``os.cpu_count()``); embree releases the GIL.

    Returns
    -------
    (n,) float64, mm from the lifted origin; ``inf`` for rays that leave the scene.
    """
    p = np.asarray(points_mm, np.float64)
    d = np.ascontiguousarray(directions, np.float32)
    n = len(p)
    out = np.full(n, np.inf)
    if n == 0 or tracer.scene is None:
        return out
    g = np.asarray(geometric_normals, np.float32)
    side = np.where(np.einsum("ij,ij->i", g, d) < 0, -SHADOW_OFFSET, SHADOW_OFFSET)
    origins = np.ascontiguousarray(tracer.to_frame(p).astype(np.float32) + side[:, None] * g)

    def block(start: int) -> None:
        stop = min(start + BLOCK_RAYS, n)
        t = np.asarray(tracer.scene.run(origins[start:stop], d[start:stop], query="DISTANCE"),
                       np.float64)
        out[start:stop] = np.where(t < _MISS, t * tracer.scale, np.inf)

    with ThreadPoolExecutor(max(1, int(threads or os.cpu_count() or 1))) as pool:
        list(pool.map(block, range(0, n, BLOCK_RAYS)))
    return out
