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
    forward_dir, up = _VIEWS[name]
    if not orthographic:
        return fit_bounds(bounds, forward_dir, up, width, height, fov_deg)
    corners = _corners(bounds)
    centre = corners.mean(axis=0)
    size = max(float(np.max(corners[-1] - corners[0])), 1e-9)
    probe = Camera(eye=tuple(centre - np.asarray(forward_dir)), target=tuple(centre), up=up,
                   fov_deg=fov_deg, width=width, height=height)
    right, true_up, forward = probe.basis()
    q = corners - centre
    x, y = np.abs(q @ right), np.abs(q @ true_up)
    view_height = max(2 * y.max(), 2 * x.max() * height / width) / FILL
    distance = size * 2.0  # outside the box: tnear is 0, so the eye must not cut it
    return OrthographicCamera(eye=tuple(centre - distance * forward), target=tuple(centre),
                              up=up, view_height=max(view_height, 1e-9),
                              width=width, height=height)


def fit_bounds(bounds, direction, up, width: int = 640, height: int = 480,
               fov_deg: float = 30.0) -> Camera:
    """A perspective camera looking along ``direction`` at the centre of ``bounds``, framing them.

    What View ▸ Fit does: the view direction and image up stay, the eye moves so that the
    whole box is in view again (after a pan or a zoom out, say).

    Parameters
    ----------
    bounds : ((3,), (3,)) mm, the (lo, hi) corners (``Scene.bounds``, ``Mesh.bounds``).
    direction : (3,) view direction, eye to target (any length but zero).
    up : (3,) image up (not parallel to ``direction``).
    width, height : image size, pixels.
    fov_deg : vertical field of view.

    Returns
    -------
    Camera
        Eye placed so that all eight box corners fall inside ``FILL`` of the image.
    """
    direction = np.asarray(direction, dtype=float)
    if direction.shape != (3,) or not np.linalg.norm(direction) > 0:
        raise ValueError(f"view direction must be a non-zero 3-vector, got {direction!r}")
    corners = _corners(bounds)
    centre = corners.mean(axis=0)
    size = max(float(np.max(corners[-1] - corners[0])), 1e-9)
    probe = Camera(eye=tuple(centre - direction), target=tuple(centre), up=tuple(map(float, up)),
                   fov_deg=fov_deg, width=width, height=height)
    right, true_up, forward = probe.basis()
    q = corners - centre
    x, y, z = np.abs(q @ right), np.abs(q @ true_up), q @ forward
    tan_h = np.tan(np.radians(fov_deg) / 2.0) * FILL
    tan_w = tan_h * width / height
    # Corner q is inside the frustum when |x| <= (d + z) tan_w and |y| <= (d + z) tan_h.
    distance = float(np.max(np.maximum(x / tan_w, y / tan_h) - z))
    distance = max(distance, float(np.max(-z)) + 1e-3 * size, 1e-6)
    return Camera(eye=tuple(centre - distance * forward), target=tuple(centre), up=probe.up,
                  fov_deg=fov_deg, width=width, height=height)
