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

#: Light kinds in the kernel's light table (see :func:`light_table`).
DIRECTIONAL, POINT = 0, 1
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
    tfar, s = _NO_TFAR, lights[k, 4]
    if lights[k, 0] == POINT:
        d = (w[0] - p[0], w[1] - p[1], w[2] - p[2])
        r = math.sqrt(_dot(d, d))
        w = _scaled(d, 1.0 / r) if r > 0.0 else (0.0, 0.0, 0.0)
        r_m = max(r * scale, _MIN_DISTANCE_MM) / _MM_PER_M
        s = s / (r_m * r_m)
        tfar = r * margin
    theta, phi, cos = _angles(w, n, t, b)
    th_i[k, i], ph_i[k, i], lscale[k, i] = theta, phi, s
    lit = cos > 0.0
    vis[k, i] = 1.0 if lit else 0.0
    if lit and shadows:
        side = offset if _dot(ng, w) >= 0.0 else -offset  # lift towards the light's side
        m = sh_count[k]
        for q in range(3):
            sh_org[k, m, q] = p[q] + side * ng[q]
            sh_dir[k, m, q] = w[q]
        sh_tfar[k, m], sh_sel[k, m] = tfar, i
        sh_count[k] = m + 1


def _fill_block(base, prim, bary_u, bary_v, tfar, part_ids, face_ids, corners, tri_n, eye,
                view_dir, ortho, scale, origin, out, lights, shadows, offset, margin, sh):
    """Write every G-buffer value of the pixels ``base + j`` from Embree's hit record j.

    hit, depth and ids are written for every pixel (they come uninitialised); the other
    outputs only for hits: they come zeroed, and untouched zero pages cost nothing.
    ``out`` = (hit, depth, part_id, face_id, pos, ng, n, t, b, uv, theta_o, phi_o, theta_i,
    phi_i, light_scale, visibility), flat (n_pixels, ...) / (L, n_pixels); ``lights``
    (L, 5) rows of (kind, x, y, z, intensity) in the unit frame; ``sh`` = per-light
    shadow-ray buffers (origins (L, m, 3), dirs (L, m, 3), tfar (L, m), pixel (L, m),
    count (L,)).
    """
    hit, depth, part, face, pos, ng_o, n_o, t_o, b_o, uv_o, th_o, ph_o, th_i, ph_i, lscale, vis \
        = out
    for k in range(lights.shape[0]):
        sh[4][k] = 0
    view = (float(view_dir[0]), float(view_dir[1]), float(view_dir[2]))
    for j in range(prim.shape[0]):
        i = base + j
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


if numba is not None:
    _jit = numba.njit(nogil=True, cache=True, inline="always", error_model="numpy")
    _dot, _scaled, _unit_or, _lerp3 = (_jit(f) for f in (_dot, _scaled, _unit_or, _lerp3))
    _angles, _frame, _light = _jit(_angles), _jit(_frame), _jit(_light)
    fill_block = numba.njit(nogil=True, cache=True, error_model="numpy")(_fill_block)
    pinhole_rays = numba.njit(nogil=True, cache=True)(_pinhole_rays)
else:  # pragma: no cover
    fill_block = pinhole_rays = None


def light_table(lights, origin, scale) -> np.ndarray:
    """(L, 5) float64 rows (kind, x, y, z, intensity) for :func:`fill_block`.

    Directional lights store the unit direction towards the light; point lights their
    position in the tracer's unit frame ``(x - origin) / scale``.
    """
    table = np.zeros((len(lights), 5))
    for k, light in enumerate(lights):
        if isinstance(light, PointLight):
            table[k, 0] = POINT
            table[k, 1:4] = (np.asarray(light.position) - origin) / scale
        else:
            table[k, 0] = DIRECTIONAL
            table[k, 1:4] = -np.asarray(light.direction)
        table[k, 4] = light.intensity
    return table
