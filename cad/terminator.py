"""Shadow terminator: shadow-ray origins on the smooth surface the shading normals imply.

A tessellated convex surface lies *inside* the smooth surface its vertex normals describe.
Near the terminator the interpolated shading normal still faces the light while the flat
triangle does not, and a shadow ray from the flat hit point runs into the neighbouring
triangles: a jagged black band where the smooth answer is a soft fall-off (on a 4,000-triangle
sphere, visibility 0.57 at cos θi < 0.02). Hanika's fix moves the shadow-ray origin from the
hit point P to the barycentric mean of P projected onto the three vertices' tangent planes,
for the planes P lies below of only (convex corners); concave and flat corners, and flat
faces (all vertex normals equal the face normal), keep P.

This module is the numpy reference; :func:`cad.kernels.smooth_origin` is the same arithmetic
in the compiled per-hit kernel, and the tests compare the two.

References
----------
J. Hanika, "Hacking the Shadow Terminator", in *Ray Tracing Gems II*, ch. 4, Apress 2021,
doi:10.1007/978-1-4842-7185-8_4.
"""

from __future__ import annotations

import numpy as np

from cad.frames import dot


def smooth_origin(corners_p, corners_n, bary, side) -> np.ndarray:
    """Hanika's shadow-ray origin P' for each hit.

    Parameters
    ----------
    corners_p : (n, 3, 3) float, the triangle's corner positions (any length unit).
    corners_n : (n, 3, 3) float, the corner (vertex) shading normals, any length (normalised
        here; a zero normal contributes nothing).
    bary : (n, 3) float, barycentric weights (w, u, v) of corners 0, 1, 2 at the hit.
    side : (n,) float, +1 or -1: the sign that turns the vertex normals to the side the
        shading normal was oriented to (the viewer's side of the surface).

    Returns
    -------
    (n, 3) float64, P' = P - Σ_k w_k min(0, (P - P_k)·n_k) n_k with P = Σ_k w_k P_k, in the
    unit of ``corners_p``. P' = P where P is on or above every corner's tangent plane.
    """
    corners_p = np.asarray(corners_p, float)
    n = np.asarray(corners_n, float) * np.asarray(side, float)[:, None, None]
    length = np.linalg.norm(n, axis=2, keepdims=True)
    n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    w = np.asarray(bary, float)
    p = np.einsum("nk,nkq->nq", w, corners_p)
    below = np.minimum(0.0, np.einsum("nkq,nkq->nk", p[:, None, :] - corners_p, n))
    return p - np.einsum("nk,nkq->nq", w * below, n)


def lift_sign(n_interp, ng) -> np.ndarray:
    """(n,) +1 where the interpolated (raw) vertex normal agrees with the oriented geometric
    normal ``ng``, -1 where the frame flipped it (as :func:`cad.frames.orient_frame` does)."""
    return np.where(dot(np.asarray(n_interp, float), np.asarray(ng, float)) < 0, -1.0, 1.0)
