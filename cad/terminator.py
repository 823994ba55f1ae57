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

Everything here runs on the blocked rays only (numpy, after the compiled kernel and the
first shadow pass): a frame with no self-shadowing costs nothing more.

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
#: a gap below this fraction of the rays' lift is a flat face: nothing to retry
_MIN_GAP = 0.1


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
    """(b,) float64: how far from the hit point the flat surface can shadow itself.

    On a convex smooth surface a ray from a point at depth h below it, rising at elevation e
    above the tangent plane (sin e = the shading cos θi), leaves the smooth surface within
    h / sin e; the flat triangles lie inside that surface, so they can block it only nearer
    than that. ``gap`` (b, 3): smooth origin − hit point (its length stands for h);
    :data:`SELF_SHADOW_REACH` times h / cos θi is returned.
    """
    h = np.sqrt(np.einsum("ij,ij->i", gap, gap))
    return SELF_SHADOW_REACH * h / np.asarray(cos_i, float)


def retry_rays(origins, dirs, tfar, corners, u, v, ng, cos_i, offset: float):
    """The second test of shadow rays that the scene blocked, or None if none can clear.

    A blocked ray clears when three tests agree that the flat surface itself blocked it
    (:func:`still_blocked`): the flat surface is the blocker (the hit's own triangle faces
    away from the light, or the ray is blocked within the self-shadow reach already: a
    blocker further away is another part of the scene), the ray from the smooth origin is
    not blocked, and neither is the gap from the hit point to the smooth origin (an
    occluder nearer than the smooth surface, a crevice). So the fix only adds light, and
    only where nothing but the flat surface lies in the way. Flat faces (no gap) are not
    retried: their second test could only repeat the first.

    Parameters
    ----------
    origins : (b, 3) float32, the blocked rays' origins (unit frame).
    dirs : (b, 3) or (1, 3) float32, their unit directions towards the light.
    tfar : (b,) float32 lengths, or None (directional light: unbounded).
    corners : (b, 3, >=6) float32, the hit triangles' corner positions and normals
        (:attr:`cad.Tracer.corners`); ``u``, ``v`` (b,): the hits' barycentrics.
    ng : (b, 3) float32, the oriented geometric normals (the viewer's side).
    cos_i : (b,) float, the shading cos θi of the light (> 0: the rays were cast).
    offset : the rays' lift off the surface (:data:`cad.cast.SHADOW_OFFSET`).

    Returns
    -------
    None, or (retried (b,) bool, origins (3c, 3), directions (3c, 3), lengths (3c,)) for the
    c retried rays, float32 C-contiguous: the near tests, the retries from the smooth
    origins, then the gaps.
    """
    u, v = (np.asarray(a, float) for a in (u, v))
    bary = np.stack([1.0 - u - v, u, v], axis=1)
    cp, cn = (np.asarray(corners[:, :, k], float) for k in (slice(0, 3), slice(3, 6)))
    ng = np.asarray(ng, float)
    p = np.einsum("nk,nkq->nq", bary, cp)
    o = smooth_origin(cp, cn, bary, lift_sign(np.einsum("nk,nkq->nq", bary, cn), ng), LIFT)
    gap = o - p
    h = np.sqrt(np.einsum("ij,ij->i", gap, gap))
    retried = h > _MIN_GAP * offset
    if not retried.any():
        return None
    c = np.flatnonzero(retried)
    w = np.broadcast_to(np.asarray(dirs, float), (len(retried), 3))[c]
    far = np.full(len(c), _NO_TFAR) if tfar is None else np.asarray(tfar, float)[c]
    behind = np.einsum("ij,ij->i", w, ng[c]) < 0  # the own triangle faces away from the light
    near = np.where(behind, far, np.minimum(self_shadow_reach(gap[c], cos_i[c]), far))
    lift = offset * ng[c]
    cat = lambda *a: np.ascontiguousarray(np.concatenate(a), np.float32)  # noqa: E731
    return (retried, cat(origins[c], o[c] + lift, p[c] + lift), cat(w, w, gap[c] / h[c, None]),
            cat(near, far, h[c]))


def still_blocked(hits) -> np.ndarray:
    """(c,) bool from the 3c answers of :func:`retry_rays`' rays (True: blocked)."""
    near, retry, gap = np.split(np.asarray(hits, bool), 3)
    return ~near | retry | gap
