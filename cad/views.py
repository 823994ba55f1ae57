"""Standard views (iso, front, top, ...) framed on a scene's bounds.

Convention: z is up; the front view looks along +y (the eye is on the −y side),
right looks along −x, top looks down −z with +y up in the image.
"""

from __future__ import annotations

import numpy as np

from cad.camera import Camera, OrthographicCamera

#: name -> (view direction from the eye to the target, image up)
_VIEWS = {
    "iso": ((-1.0, 1.0, -1.0), (0.0, 0.0, 1.0)),
    "front": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "back": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    "left": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "right": ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "top": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
    "bottom": ((0.0, 0.0, 1.0), (0.0, -1.0, 0.0)),
}
VIEW_NAMES = tuple(_VIEWS)
#: Fraction of the image the framed bounds may fill (the rest is margin).
FILL = 0.9


def _corners(bounds) -> np.ndarray:
    lo, hi = (np.asarray(b, dtype=float) for b in bounds)
    if lo.shape != (3,) or hi.shape != (3,) or not (np.all(np.isfinite(lo)) and np.all(hi >= lo)):
        raise ValueError(f"bounds must be finite (lo, hi) with lo <= hi, got {bounds!r}")
    return np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                     for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def standard_view(bounds, name: str = "iso", width: int = 640, height: int = 480,
                  fov_deg: float = 30.0, *, orthographic: bool = False):
    """A camera looking at the centre of ``bounds`` from a named direction, framing them.

    Parameters
    ----------
    bounds : ((3,), (3,)) mm, the (lo, hi) corners (``Scene.bounds``, ``Mesh.bounds``).
    name : one of :data:`VIEW_NAMES`.
    width, height : image size, pixels.
    fov_deg : vertical field of view (perspective).
    orthographic : return an :class:`OrthographicCamera` framing the same box.

    Returns
    -------
    Camera or OrthographicCamera
        The eye is placed so that all eight box corners fall inside ``FILL`` of the image.
    """
    if name not in _VIEWS:
        raise ValueError(f"unknown view {name!r}; expected one of {', '.join(VIEW_NAMES)}")
    corners = _corners(bounds)
    centre = corners.mean(axis=0)
    size = max(float(np.max(corners[-1] - corners[0])), 1e-9)
    forward_dir, up = _VIEWS[name]
    probe = Camera(eye=tuple(centre - np.asarray(forward_dir)), target=tuple(centre), up=up,
                   fov_deg=fov_deg, width=width, height=height)
    right, true_up, forward = probe.basis()
    q = corners - centre
    x, y, z = np.abs(q @ right), np.abs(q @ true_up), q @ forward
    tan_h = np.tan(np.radians(fov_deg) / 2.0) * FILL
    tan_w = tan_h * width / height
    if orthographic:
        view_height = max(2 * y.max(), 2 * x.max() * height / width) / FILL
        distance = size * 2.0  # outside the box: tnear is 0, so the eye must not cut it
        return OrthographicCamera(eye=tuple(centre - distance * forward), target=tuple(centre),
                                  up=up, view_height=max(view_height, 1e-9),
                                  width=width, height=height)
    # Corner q is inside the frustum when |x| <= (d + z) tan_w and |y| <= (d + z) tan_h.
    distance = float(np.max(np.maximum(x / tan_w, y / tan_h) - z))
    distance = max(distance, float(np.max(-z)) + 1e-3 * size, 1e-6)
    return Camera(eye=tuple(centre - distance * forward), target=tuple(centre), up=up,
                  fov_deg=fov_deg, width=width, height=height)
