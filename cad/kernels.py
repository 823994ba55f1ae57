"""Compiled (numba) per-hit kernel: shading frame, positions, local angles, shadow rays.

The same arithmetic as :mod:`cad.frames` (the numpy reference, which tests compare
this against), fused into one pass over the hits of a block so no (n, 3) temporary
is ever written: numpy needed ~60 array operations per block and was 5–10× slower
than the ray casting it follows. numba comes with cadquery; without it the tracer
falls back to the numpy path. ``nogil=True`` lets the tracer's threads run it in
parallel; ``cache=True`` keeps the compiled code between processes.
"""

from __future__ import annotations

import math

import numpy as np

from cad.lights import PointLight

try:
    import numba
except ImportError:  # pragma: no cover - numba ships with cadquery
    numba = None

#: Light kinds in the kernel's light table (see :func:`light_table`): PATCH is a point
#: light with a normal (one-sided cosine emitter).
DIRECTIONAL, POINT, PATCH = 0, 1, 2
#: Columns of a light-table row.
LIGHT_COLUMNS = ("kind", "x", "y", "z", "intensity", "nx", "ny", "nz", "min_distance_mm")
_TWO_PI = 2.0 * math.pi
_TWO_PI_F32 = 6.2831854820251465  # float32(2π), slightly above 2π: see cad.frames.TWO_PI_F32
_DEGENERATE = 1e-6
_MM_PER_M = 1000.0
_MIN_DISTANCE_MM = 1e-6
_NO_TFAR = 1e37  # embreex's "no limit" ray length


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _scaled(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def _unit_or(a, fallback):
    """``a`` normalised, or ``fallback`` when shorter than the degeneracy threshold."""
    length = math.sqrt(_dot(a, a))
    return _scaled(a, 1.0 / length) if length > _DEGENERATE else fallback


def _lerp3(c, k, u, v):
    """Barycentric interpolation of columns k..k+2 of a (3, 11) corner block."""
    w = 1.0 - u - v
    return (w * c[0, k] + u * c[1, k] + v * c[2, k],
            w * c[0, k + 1] + u * c[1, k + 1] + v * c[2, k + 1],
            w * c[0, k + 2] + u * c[1, k + 2] + v * c[2, k + 2])


def _angles(w, n, t, b):
    """θ, φ (in [0, 2π) also after float32 rounding) and cos θ of a unit direction."""
    z = _dot(w, n)
    theta = math.acos(min(1.0, max(-1.0, z)))
    phi = math.atan2(_dot(w, b), _dot(w, t))
    if phi < 0.0:
        phi += _TWO_PI
    if np.float32(phi) >= _TWO_PI_F32:  # just below 2π rounds up to float32(2π)
        phi = 0.0
    return theta, phi, z


def _frame(c, u, v, ng, view):
    """The viewer-facing frame (ng, n, t, b) of one hit, as cad.frames.orient_frame."""
    if _dot(ng, view) < 0.0:
        ng = _scaled(ng, -1.0)
    n = _unit_or(_lerp3(c, 3, u, v), ng)
    if _dot(n, ng) < 0.0:
        n = _scaled(n, -1.0)
    t = _lerp3(c, 6, u, v)
    d = _dot(t, n)
    t = (t[0] - d * n[0], t[1] - d * n[1], t[2] - d * n[2])
    # fallback: cross with the world axis least aligned with n (frames.any_perpendicular)
    perp = (0.0, -n[2], n[1]) if abs(n[0]) < 0.9 else (n[2], 0.0, -n[0])
    t = _unit_or(t, _unit_or(perp, (1.0, 0.0, 0.0)))
    b = (n[1] * t[2] - n[2] * t[1], n[2] * t[0] - n[0] * t[2], n[0] * t[1] - n[1] * t[0])
    return ng, n, t, b


def _light(k, p, ng, n, t, b, i, lights, shadows, offset, margin, scale, out, sh):
    """Angles, intensity, horizon visibility and (if lit) the shadow ray of light k."""
    th_i, ph_i, lscale, vis = out
    sh_org, sh_dir, sh_tfar, sh_sel, sh_count = sh
    w = (lights[k, 1], lights[k, 2], lights[k, 3])
    kind, tfar, s = lights[k, 0], _NO_TFAR, lights[k, 4]
    if kind == POINT or kind == PATCH:
        d = (w[0] - p[0], w[1] - p[1], w[2] - p[2])
        r = math.sqrt(_dot(d, d))
        w = _scaled(d, 1.0 / r) if r > 0.0 else (0.0, 0.0, 0.0)
        r_m = max(r * scale, lights[k, 8], _MIN_DISTANCE_MM) / _MM_PER_M
        s = s / (r_m * r_m)
        tfar = r * margin
    if kind == PATCH:  # one-sided: cos θe = n·(p - light) / r = -n·w
        s = s * max(0.0, -(w[0] * lights[k, 5] + w[1] * lights[k, 6] + w[2] * lights[k, 7]))
    theta, phi, cos = _angles(w, n, t, b)
    th_i[k, i], ph_i[k, i], lscale[k, i] = theta, phi, s
    lit = cos > 0.0 and (kind != PATCH or s > 0.0)  # behind a patch: no shadow ray
    vis[k, i] = 1.0 if lit else 0.0
    if lit and shadows:
        side = offset if _dot(ng, w) >= 0.0 else -offset  # lift towards the light's side
        m = sh_count[k]
        for q in range(3):
            sh_org[k, m, q] = p[q] + side * ng[q]
            sh_dir[k, m, q] = w[q]
        sh_tfar[k, m], sh_sel[k, m] = tfar, i
        sh_count[k] = m + 1


def _fill_block(pix, prim, bary_u, bary_v, tfar, part_ids, face_ids, corners, tri_n, eye,
                view_dir, ortho, scale, origin, out, lights, shadows, offset, margin, sh):
    """Write every G-buffer value of the pixels ``pix[j]`` from Embree's hit record j.

    hit, depth and ids are written for every cast pixel; the other outputs only for
    hits: they come zeroed, and untouched zero pages cost nothing.
    ``out`` = (hit, depth, part_id, face_id, pos, ng, n, t, b, uv, theta_o, phi_o, theta_i,
    phi_i, light_scale, visibility), flat (n_pixels, ...) / (L, n_pixels); ``lights``
    (L, 9) rows of :data:`LIGHT_COLUMNS` in the unit frame (:func:`light_table`); ``sh`` = per-light
    shadow-ray buffers (origins (L, m, 3), dirs (L, m, 3), tfar (L, m), pixel (L, m),
    count (L,)).
    """
    hit, depth, part, face, pos, ng_o, n_o, t_o, b_o, uv_o, th_o, ph_o, th_i, ph_i, lscale, vis \
        = out
    for k in range(lights.shape[0]):
        sh[4][k] = 0
    view = (float(view_dir[0]), float(view_dir[1]), float(view_dir[2]))
    for j in range(prim.shape[0]):
        i = pix[j]
        tri = prim[j]
        if tri < 0:
            hit[i], depth[i], part[i], face[i] = False, np.inf, -1, -1
            continue
        hit[i], depth[i] = True, tfar[j] * scale
        part[i], face[i] = part_ids[tri], face_ids[tri]
        c = corners[tri]
        u, v = bary_u[j], bary_v[j]
        p = _lerp3(c, 0, u, v)
        if not ortho:
            view = _unit_or((eye[0] - p[0], eye[1] - p[1], eye[2] - p[2]), (0.0, 0.0, 1.0))
        ng0 = (float(tri_n[tri, 0]), float(tri_n[tri, 1]), float(tri_n[tri, 2]))
        ng, n, t, b = _frame(c, u, v, ng0, view)
        for q in range(3):
            pos[i, q] = p[q] * scale + origin[q]
            ng_o[i, q], n_o[i, q], t_o[i, q], b_o[i, q] = ng[q], n[q], t[q], b[q]
        uv_o[i, 0] = (1.0 - u - v) * c[0, 9] + u * c[1, 9] + v * c[2, 9]
        uv_o[i, 1] = (1.0 - u - v) * c[0, 10] + u * c[1, 10] + v * c[2, 10]
        th_o[i], ph_o[i], _ = _angles(view, n, t, b)
        for k in range(lights.shape[0]):
            _light(k, p, ng, n, t, b, i, lights, shadows, offset, margin, scale,
                   (th_i, ph_i, lscale, vis), sh)


def _pinhole_rays(xs, ys, right, up, forward, out):
    """Unit directions ``forward + x right + y up`` for the pixel grid ys × xs into ``out``."""
    w = xs.shape[0]
    for r in range(ys.shape[0]):
        y = ys[r]
        for c in range(w):
            x = xs[c]
            inv = 1.0 / math.sqrt(1.0 + x * x + y * y)  # the basis is orthonormal
            for k in range(3):
                out[r * w + c, k] = (forward[k] + x * right[k] + y * up[k]) * inv


def _pinhole_rays_at(xs, ys, pix, right, up, forward, out):
    """:func:`_pinhole_rays` for the flat pixel indices ``pix`` only (same arithmetic)."""
    w = xs.shape[0]
    for j in range(pix.shape[0]):
        x, y = xs[pix[j] % w], ys[pix[j] // w]
        inv = 1.0 / math.sqrt(1.0 + x * x + y * y)
        for k in range(3):
            out[j, k] = (forward[k] + x * right[k] + y * up[k]) * inv


def _block_pixels(boxes, ids, r0, r1, w, pix):
    """Flat indices (ascending) of the pixels of rows [r0, r1) inside any of the boxes
    ``boxes[ids]`` (cad.coverage), written to ``pix``; returns how many.

    Each box adds +1 / -1 at its ends on every row it spans; a running sum along the row
    is then the number of boxes covering each pixel.
    """
    diff = np.zeros((r1 - r0, w + 1), np.int32)
    for q in range(ids.shape[0]):
        c0, c1, b0, b1 = boxes[ids[q], 0], boxes[ids[q], 1], boxes[ids[q], 2], boxes[ids[q], 3]
        for r in range(max(b0, r0), min(b1 + 1, r1)):
            diff[r - r0, c0] += 1
            diff[r - r0, c1 + 1] -= 1
    n = 0
    for r in range(r1 - r0):
        count = 0
        for c in range(w):
            count += diff[r, c]
            if count > 0:
                pix[n] = (r0 + r) * w + c
                n += 1
    return n


def _screen_boxes(corners, eye, right, up, forward, ortho, half_w, half_h, w, h, jx, jy, pad,
                  eps, out):
    """Padded pixel boxes of the triangles a primary ray can hit (:mod:`cad.coverage`).

    ``corners`` (T, 3, >=3) unit-frame corner positions; writes (col0, col1, row0, row1)
    rows, clipped to the image, of the triangles whose box meets it into ``out`` (T, 4)
    and returns how many, or -1 when a triangle crosses a pinhole's eye plane. Ortho:
    offsets on the image plane are a, b themselves; a pinhole divides them by depth.
    ``jx, jy``: the camera's jitter (pixel (c, r) samples c + 0.5 + jx, r + 0.5 + jy).
    """
    n = 0
    for tri in range(corners.shape[0]):
        c_lo, c_hi, r_lo, r_hi = math.inf, -math.inf, math.inf, -math.inf
        n_behind = 0
        for k in range(3):
            v = (corners[tri, k, 0] - eye[0], corners[tri, k, 1] - eye[1],
                 corners[tri, k, 2] - eye[2])
            a, b, depth = _dot(v, right), _dot(v, up), _dot(v, forward)
            if ortho:
                n_behind += depth < -eps
            elif depth < eps:
                n_behind += 1
                continue
            else:
                a, b = a / depth, b / depth
            col = (a / half_w + 1.0) * (w / 2.0) - 0.5 - jx  # inverse of Camera._screen_offsets
            row = (1.0 - b / half_h) * (h / 2.0) - 0.5 - jy
            c_lo, c_hi = min(c_lo, col), max(c_hi, col)
            r_lo, r_hi = min(r_lo, row), max(r_hi, row)
        if n_behind == 3:
            continue  # wholly behind the eye (plane): no ray reaches it
        if n_behind and not ortho:
            return -1
        c0, c1 = math.floor(c_lo - pad), math.ceil(c_hi + pad)
        r0, r1 = math.floor(r_lo - pad), math.ceil(r_hi + pad)
        if c1 < 0 or c0 > w - 1 or r1 < 0 or r0 > h - 1:
            continue
        out[n, 0], out[n, 1] = max(c0, 0), min(c1, w - 1)
        out[n, 2], out[n, 3] = max(r0, 0), min(r1, h - 1)
        n += 1
    return n


def _clear_hits(lo, hi, pix, prim, previous, out):
    """Zero the hit-only outputs (see _fill_block) of the pixels [lo, hi) of a recycled
    G-buffer that its previous frame hit (``previous``) and this one misses.

    ``pix``/``prim``: the cast pixels and their Embree triangles; ``hit`` (all False on
    [lo, hi) when called) gets this frame's hits, and :func:`_fill_block` rewrites every
    hit-only output there.
    """
    hit, _, _, _, pos, ng_o, n_o, t_o, b_o, uv_o, th_o, ph_o, th_i, ph_i, lscale, vis = out
    for j in range(pix.shape[0]):
        if prim[j] >= 0:
            hit[pix[j]] = True
    for i in range(lo, hi):
        if hit[i] or not previous[i]:
            continue
        for q in range(3):
            pos[i, q] = ng_o[i, q] = n_o[i, q] = t_o[i, q] = b_o[i, q] = 0.0
        uv_o[i, 0] = uv_o[i, 1] = th_o[i] = ph_o[i] = 0.0
        for k in range(th_i.shape[0]):
            th_i[k, i] = ph_i[k, i] = lscale[k, i] = vis[k, i] = 0.0


if numba is not None:
    _jit = numba.njit(nogil=True, cache=True, inline="always", error_model="numpy")
    _dot, _scaled, _unit_or, _lerp3 = (_jit(f) for f in (_dot, _scaled, _unit_or, _lerp3))
    _angles, _frame, _light = _jit(_angles), _jit(_frame), _jit(_light)
    fill_block = numba.njit(nogil=True, cache=True, error_model="numpy")(_fill_block)
    pinhole_rays = numba.njit(nogil=True, cache=True)(_pinhole_rays)
    pinhole_rays_at = numba.njit(nogil=True, cache=True)(_pinhole_rays_at)
    block_pixels = numba.njit(nogil=True, cache=True)(_block_pixels)
    clear_hits = numba.njit(nogil=True, cache=True)(_clear_hits)
    screen_boxes = numba.njit(nogil=True, cache=True, error_model="numpy")(_screen_boxes)
else:  # pragma: no cover
    fill_block = pinhole_rays = pinhole_rays_at = block_pixels = clear_hits = None
    screen_boxes = None


def light_table(lights, origin, scale) -> np.ndarray:
    """(L, 9) float64 rows :data:`LIGHT_COLUMNS` for :func:`fill_block`.

    Directional lights store the unit direction towards the light; point lights their
    position in the tracer's unit frame ``(x - origin) / scale``; point lights with a
    normal are kind PATCH with the unit normal in columns 5–7 (0 otherwise); column 8 is a
    point light's ``min_distance_mm`` (0 otherwise).
    """
    table = np.zeros((len(lights), len(LIGHT_COLUMNS)))
    for k, light in enumerate(lights):
        if isinstance(light, PointLight):
            table[k, 0] = POINT if light.normal is None else PATCH
            table[k, 1:4] = (np.asarray(light.position) - origin) / scale
            if light.normal is not None:
                table[k, 5:8] = light.normal
            table[k, 8] = light.min_distance_mm
        else:
            table[k, 0] = DIRECTIONAL
            table[k, 1:4] = -np.asarray(light.direction)
        table[k, 4] = light.intensity
    return table
