"""Shadow terminator: shadow rays from the smooth surface the shading normals imply.

A tessellated convex surface lies *inside* the smooth surface its vertex normals describe.
Near the terminator the interpolated shading normal still faces the light while the flat
triangle does not, and a shadow ray from the flat hit point runs into the neighbouring
triangles: a jagged black band where the smooth answer is a soft fall-off (on a 4,000-triangle
sphere, visibility 0.62 at cos θi < 0.02). Hanika's fix moves the shadow-ray origin from the
hit point P towards the barycentric mean of P projected onto the three vertices' tangent
planes, for the planes P lies below of only (convex corners); concave and flat corners, and
flat faces (all vertex normals equal the face normal), keep P. The product moves it
:data:`LIFT` (half) of the way: that lands on the smooth surface itself to second order.

The product never trusts the moved origin alone (:func:`retry_rays`): the ray from the flat
hit point is cast as before, and only a blocked one is tested again and cleared when the
flat surface itself was the blocker. Light is only ever added, and only where nothing but
the tessellation lies in the way.

This module is the numpy reference; :func:`cad.kernels._smooth_origin` is the same arithmetic
in the compiled per-hit kernel, and the tests compare the two.

References
----------
J. Hanika, "Hacking the Shadow Terminator", in *Ray Tracing Gems II*, ch. 4, Apress 2021,
doi:10.1007/978-1-4842-7185-8_4. T. Boubekeur, M. Alexa, "Phong Tessellation", ACM Trans.
Graph. 27(5), 2008 (the same projection, with a shape factor).
"""

from __future__ import annotations

import numpy as np

from cad.frames import dot

#: Self-shadowing by the flat surface is trusted within this factor of the convex bound
#: h / cos θi (:func:`self_shadow_reach`): P' approximates the smooth point, not exactly.
SELF_SHADOW_REACH = 2.0
#: Fraction of Hanika's offset the product applies. His point is the Phong-tessellation
#: surface, which lies twice as far out as the smooth surface to second order (on a curve
#: of curvature κ a chord of length L is κ L² t(1 - t) / 2 deep, the projections lift it by
#: κ L² t(1 - t)): 1/2 puts the origin on the smooth surface itself, so an occluder just
#: above the real surface is not skipped (bench.accuracy.terminator measures both).
LIFT = 0.5
_NO_TFAR = 1e37  # embreex's "no limit" ray length
_SAME_POINT = 1e-6  # unit frame: a ray origin lifted to the back lies 4e-5 from the front one


def smooth_origin(corners_p, corners_n, bary, side, lift: float = 1.0) -> np.ndarray:
    """Hanika's shadow-ray origin P' for each hit.

    Parameters
    ----------
    corners_p : (n, 3, 3) float, the triangle's corner positions (any length unit).
    corners_n : (n, 3, 3) float, the corner (vertex) shading normals, any length (normalised
        here; a zero normal contributes nothing).
    bary : (n, 3) float, barycentric weights (w, u, v) of corners 0, 1, 2 at the hit.
    side : (n,) float, +1 or -1: the sign that turns the vertex normals to the side the
        shading normal was oriented to (the viewer's side of the surface).
    lift : the fraction of Hanika's offset applied (1: his P'; :data:`LIFT`: the product's).

    Returns
    -------
    (n, 3) float64, P' = P - lift Σ_k w_k min(0, (P - P_k)·n_k) n_k with P = Σ_k w_k P_k, in
    the unit of ``corners_p``. P' = P where P is on or above every corner's tangent plane.
    """
    corners_p = np.asarray(corners_p, float)
    n = np.asarray(corners_n, float) * np.asarray(side, float)[:, None, None]
    length = np.linalg.norm(n, axis=2, keepdims=True)
    n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    w = np.asarray(bary, float)
    p = np.einsum("nk,nkq->nq", w, corners_p)
    below = np.minimum(0.0, np.einsum("nkq,nkq->nk", p[:, None, :] - corners_p, n))
    return p - lift * np.einsum("nk,nkq->nq", w * below, n)


def lift_sign(n_interp, ng) -> np.ndarray:
    """(n,) +1 where the interpolated (raw) vertex normal agrees with the oriented geometric
    normal ``ng``, -1 where the frame flipped it (as :func:`cad.frames.orient_frame` does)."""
    return np.where(dot(np.asarray(n_interp, float), np.asarray(ng, float)) < 0, -1.0, 1.0)


def self_shadow_reach(gap, cos_i) -> np.ndarray:
    """(m,) float32: how far from the hit point the flat surface can shadow itself.

    On a convex smooth surface a ray from a point at depth h below it, rising at elevation e
    above the tangent plane (sin e = the shading cos θi), leaves the smooth surface within
    h / sin e; the flat triangles lie inside that surface, so they can block it only nearer
    than that. ``gap`` (m, 3): smooth origin − hit point (its length stands for h);
    :data:`SELF_SHADOW_REACH` times h / cos θi is returned.
    """
    h = np.sqrt(np.einsum("ij,ij->i", gap, gap))
    return (SELF_SHADOW_REACH * h / np.asarray(cos_i, float)).astype(np.float32)


def retry_rays(blocked, origins, dirs, tfar, smooth, base, reach) -> tuple:
    """The second test of the shadow rays that the flat surface blocked.

    A blocked ray clears when three tests agree that the flat surface itself blocked it
    (:func:`still_blocked`): the flat surface is the blocker (the hit's own triangle faces
    away from the light, or the ray is blocked within the self-shadow ``reach`` already: a
    blocker further away is another part of the scene), the ray from the smooth origin is
    not blocked, and neither is the gap from the hit point to the smooth origin (an
    occluder nearer than the smooth surface, a crevice). So the fix only adds light, and
    only where nothing but the flat surface lies in the way.

    Parameters
    ----------
    blocked : (b,) int, the indices of the blocked rays among the light's m rays.
    origins : (m, 3) float32, the rays' origins: ``base``, or the hit point lifted to the
        back where the light is behind the flat triangle (2 ``cad.cast.SHADOW_OFFSET``
        from ``base``, far above float32 rounding in the unit frame).
    dirs : (m, 3) or (1, 3) float32 unit directions towards the light.
    tfar : (m,) float32 ray lengths or None (directional light: unbounded).
    smooth, base : (m, 3) float32, the smooth origins and the hit points, both lifted off
        the surface along the oriented geometric normal.
    reach : (m,) float32, :func:`self_shadow_reach` (unit-frame lengths).

    Returns
    -------
    origins (3b, 3), directions (3b, 3), lengths (3b,) float32, C-contiguous: the b near
    tests, the b retries from the smooth origins, then the b gaps.
    """
    b = len(blocked)
    d = np.broadcast_to(dirs, (len(dirs), 3))[blocked if len(dirs) > 1 else np.zeros(b, int)]
    o, p = smooth[blocked], base[blocked]
    gap = o - p
    length = np.sqrt(np.einsum("ij,ij->i", gap, gap))
    up = np.divide(gap, length[:, None], out=np.zeros_like(gap), where=length[:, None] > 0)
    up[length == 0] = (0.0, 0.0, 1.0)  # no gap: a zero-length test that cannot hit
    far = np.full(b, np.float32(_NO_TFAR)) if tfar is None else tfar[blocked]
    start = origins[blocked]
    behind = np.einsum("ij,ij->i", start - p, start - p) > _SAME_POINT**2
    near = np.where(behind, far, np.minimum(reach[blocked], far))  # behind: blocked as it was
    cat = lambda *a: np.ascontiguousarray(np.concatenate(a), np.float32)  # noqa: E731
    return cat(start, o, p), cat(d, d, up), cat(near, far, length)


def still_blocked(hits) -> np.ndarray:
    """(b,) bool from the 3b answers of :func:`retry_rays`' rays (True: blocked)."""
    near, retry, gap = np.split(np.asarray(hits, bool), 3)
    return ~near | retry | gap
