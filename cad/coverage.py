"""Which pixels a primary ray can hit anything through: conservative screen coverage.

Most pixels of a CAD view show background, yet Embree walks its BVH for each of their
rays: for the soap box at 1024 × 768 (17 % of the pixels hit) the misses cost as much
as the hits. A ray through a pixel centre can only hit a triangle whose projection
contains that centre (or the camera's jittered sample point: the boxes are moved by
the jitter), so the projected bounding box of every triangle, padded by
:data:`PAD_PX`, bounds the pixels whose rays can hit it. Casting only the rays of
pixels inside some box gives the same G-buffer as casting every ray (the tests compare
both); the pad covers float32 ray directions and Embree's robust edge tests by orders
of magnitude (their errors are ~1e-4 pixel at this size).

The boxes are binned by block of image rows once per frame (:func:`bin_boxes`); each
worker then lists its block's pixels (:func:`cad.kernels.block_pixels`).
"""

from __future__ import annotations

import numpy as np

from cad import kernels

#: Padding of each projected box, pixels.
PAD_PX = 1.0
#: A vertex closer than this (unit frame) to the pinhole's eye plane makes the projection
#: of its triangle unbounded: the whole image is then cast.
DEPTH_EPS = 1e-6


def triangle_boxes(tracer, camera) -> np.ndarray | None:
    """Padded pixel boxes of the triangles a primary ray of ``camera`` can hit.

    Parameters
    ----------
    tracer : cad.raycast.Tracer
        Its corner table holds the unit-frame positions Embree intersects.
    camera : cad.Camera or cad.OrthographicCamera

    Returns
    -------
    (T', 4) int64 rows (col0, col1, row0, row1), inclusive, clipped to the image, of the
    triangles whose padded box meets the image; None when a triangle crosses the
    pinhole's eye plane (every pixel must then be cast).
    """
    W, H = camera.width, camera.height
    if camera.orthographic:
        half_h = camera.view_height / 2.0 / tracer.scale
    else:
        half_h = float(np.tan(np.radians(camera.fov_deg) / 2.0))
    boxes = np.empty((len(tracer.corners), 4), np.int64)
    n = kernels.screen_boxes(tracer.corners, tracer.to_frame(camera.eye), *camera.basis(),
                             bool(camera.orthographic), half_h * W / H, half_h, W, H,
                             *camera.jitter, PAD_PX, DEPTH_EPS, boxes)
    return None if n < 0 else boxes[:n]


def bin_boxes(boxes: np.ndarray, rows_per_block: int, n_blocks: int):
    """Box indices per block of ``rows_per_block`` image rows.

    Returns
    -------
    order : (K,) int64 box indices grouped by block; starts : (n_blocks + 1,) int64,
    block k's boxes are ``order[starts[k]:starts[k + 1]]``.
    """
    b0, b1 = boxes[:, 2] // rows_per_block, boxes[:, 3] // rows_per_block
    counts = b1 - b0 + 1
    first = np.cumsum(counts) - counts
    block = np.repeat(b0 - first, counts) + np.arange(int(counts.sum()))
    box_id = np.repeat(np.arange(len(boxes)), counts)
    order = np.argsort(block, kind="stable")
    starts = np.searchsorted(block[order], np.arange(n_blocks + 1))
    return box_id[order], starts
