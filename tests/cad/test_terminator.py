"""Shadow terminator (issue 15.2): shadow rays from Hanika's smooth-surface point.

What is tested: on a Lambertian UV sphere with exact vertex normals (4k and 40k triangles)
lit at 90° to the view, the visibility where the shading normal faces the light, and ΔE00 of
the grey Lambertian (cos θi · V) against the analytic sphere, all pixels both hit and the
terminator band (|analytic cos θi| < 0.05). No new light: pixels whose true (or shading)
cos θi ≤ 0 stay at visibility 0 (pixels whose *flat* triangle faces away from the light are
exactly the ones the fix lights, so that is not a criterion); a plate between the light and
the sphere still shadows all of it; a strip hovering just above the smooth surface of a
coarse sphere (inside the self-shadow reach) still shadows where both the flat and the true
surface point are behind it; a concave surface (a sphere seen from inside) is not changed.
The compiled and the numpy frame paths agree (both retry through :mod:`cad.terminator`),
and the smooth origin's own invariants hold on random triangles (hypothesis).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cad
from bench.accuracy import terminator as T
from cad.terminator import LIFT, lift_sign, smooth_origin

#: ΔE00 p95 (all pixels, and the terminator band) and max against the analytic sphere
P95_TOL, MAX_TOL = 1.0, 5.0
#: visibility where the shading normal is 0 < cos θi ≤ 0.02 (was 0.62 at 4k, 0.82 at 40k)
GRAZING_VIS = 0.99
SIZE = 200
#: float64 tolerance of the reference's geometric identities (unit-size coordinates)
EXACT = 1e-12
#: the half offset's distance to the sphere, as a fraction of P's depth (0.13 over 20,000
#: random triangles of up to 0.3 rad)
SMOOTH_TOL = 0.25


def _render(name, terminator=True, compiled=True, lights=(T.LIGHT,), mesh=None, camera=None):
    mesh = T.sphere(name) if mesh is None else mesh
    return cad.raycast(mesh, camera or T.view(SIZE), list(lights), terminator=terminator,
                       compiled=compiled)


@pytest.mark.parametrize("name", list(T.SPHERES))
def test_lambertian_sphere_matches_the_analytic_terminator(name):
    r = T.measure(name, SIZE)
    assert r["dE00_p95"] <= P95_TOL
    assert r["band_dE00_p95"] <= P95_TOL
    assert r["dE00_max"] <= MAX_TOL and r["band_dE00_max"] <= MAX_TOL
    assert r["visibility_by_shading_cos"]["0-0.02"] >= GRAZING_VIS
    assert r["visibility_by_shading_cos"]["0.02-0.05"] == 1.0


def test_without_the_fix_the_flat_triangles_blacken_the_terminator():
    r = T.measure("4k", SIZE, terminator=False)
    assert r["band_dE00_max"] > MAX_TOL
    assert r["visibility_by_shading_cos"]["0-0.02"] < 0.8


@pytest.mark.parametrize("name", list(T.SPHERES))
def test_no_light_where_the_true_or_shading_cosine_is_not_positive(name):
    gb = _render(name)
    hit_a, cos_a = T.analytic_cos(T.view(SIZE))
    both = gb.hit & hit_a
    vis = gb.visibility[0]
    assert not vis[both & (cos_a <= 0)].any()
    assert not vis[gb.hit & (np.cos(gb.theta_i[0]) <= 0)].any()


def _plate(distance=8.0, half=20.0) -> cad.Mesh:
    """A square plate facing the light (+x side of the sphere, across its direction)."""
    d = -np.asarray(T.LIGHT.direction, float)
    d /= np.linalg.norm(d)
    a = np.cross(d, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(d, a)
    c = d * (T.RADIUS + distance)
    v = np.array([c - half * a - half * b, c + half * a - half * b, c + half * a + half * b,
                  c - half * a + half * b])
    n = np.tile(-d, (4, 1))
    return cad.Mesh(v, np.array([[0, 1, 2], [0, 2, 3]], np.int32), n, v[:, :2],
                    np.tile(a, (4, 1)), np.zeros(2, np.int32), np.zeros(2, np.int32), ("plate",))


def _merged(a: cad.Mesh, b: cad.Mesh) -> cad.Mesh:
    cat = lambda k: np.concatenate([getattr(a, k), getattr(b, k)])  # noqa: E731
    return cad.Mesh(cat("vertices"), np.concatenate([a.triangles, b.triangles + a.n_vertices]),
                    cat("normals"), cat("uv"), cat("tangents"),
                    np.concatenate([a.part_ids, b.part_ids + 1]), cat("face_ids"),
                    ("sphere", "plate"))


@pytest.mark.parametrize("name", list(T.SPHERES))
def test_an_occluder_still_shadows_the_whole_sphere(name):
    # the plate (beyond the sphere on the light's side) hides no pixel from the camera,
    # and every sphere point's ray towards the light meets it
    gb = _render(name, mesh=_merged(T.sphere(name), _plate()))
    on_sphere = gb.hit & (gb.part_id == 0)
    assert on_sphere.sum() > 0.5 * (gb.hit & T.analytic_cos(T.view(SIZE))[0]).sum()
    assert not gb.visibility[0][on_sphere].any()


def test_a_concave_surface_is_not_lifted():
    """Inside a sphere (normals inward, towards the viewer): every hit lies on or above its
    corners' tangent planes, so the shadow rays are those of the flat triangles."""
    inside = T.sphere("4k")
    inside = cad.Mesh(inside.vertices, inside.triangles, -inside.normals, inside.uv,
                      inside.tangents, inside.part_ids, inside.face_ids, inside.part_names)
    cam = cad.Camera(eye=(0.0, 0.0, 0.0), target=(0.0, -1.0, -0.3), up=(0.0, 0.0, 1.0),
                     fov_deg=60.0, width=64, height=64)
    lamp = [cad.PointLight(position=(0.5, 1.0, 1.5))]
    on, off = (_render("4k", t, mesh=inside, camera=cam, lights=lamp) for t in (True, False))
    assert on.hit.all()
    np.testing.assert_array_equal(on.visibility, off.visibility)
    assert on.visibility.all()


@pytest.mark.parametrize("name", list(T.SPHERES))
def test_the_compiled_path_matches_the_numpy_reference(name):
    fast, ref = _render(name), _render(name, compiled=False)
    np.testing.assert_array_equal(fast.hit, ref.hit)
    # float32 (kernel) and float64-then-float32 (reference) frames may settle a ray that
    # grazes a neighbour differently: a few pixels in 40 000
    assert (fast.visibility != ref.visibility).sum() <= 2
    assert fast.stats["terminator"] and ref.stats["terminator"]


# ---------------------------------------------------------------- the reference's invariants
_unit = st.floats(-1.0, 1.0, allow_nan=False)
_vec = st.tuples(_unit, _unit, _unit).filter(lambda v: 0.1 < np.linalg.norm(v))
_bary = st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0)).filter(lambda b: sum(b) <= 1.0)


def _weights(b):
    return np.array([[1.0 - b[0] - b[1], b[0], b[1]]])


@settings(max_examples=60, deadline=None)
@given(st.tuples(_vec, _vec, _vec), _vec, _bary)
def test_a_flat_face_keeps_the_hit_point(corners, normal, b):
    p, w = np.array([corners], float), _weights(b)
    n = np.repeat(np.array([[normal]], float), 3, axis=1)
    face = np.cross(p[0, 1] - p[0, 0], p[0, 2] - p[0, 0])
    if np.linalg.norm(face) < 1e-3:
        return  # degenerate triangle: no face normal to compare with
    n[:] = face / np.linalg.norm(face)
    for side in (1.0, -1.0):
        out = smooth_origin(p, n, w, np.array([side]))
        np.testing.assert_allclose(out, w @ p[0], atol=EXACT)


@settings(max_examples=60, deadline=None)
@given(st.tuples(_vec, _vec, _vec), st.floats(0.01, 0.3), _bary)
def test_on_a_sphere_the_point_lands_on_the_smooth_surface(dirs, spread, b):
    """Corners on the unit sphere near a common direction, exact normals: P' is further out
    than P along every corner normal; Hanika's full offset lands about as far outside the
    sphere as P is inside it, the product's half offset on it (to second order)."""
    centre = np.array(dirs[0]) / np.linalg.norm(dirs[0])
    n = np.array([centre + spread * np.array(d) for d in dirs])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    w = _weights(b)
    p = w @ n
    depth = 1.0 - np.linalg.norm(p)
    full, half = (smooth_origin(n[None], n[None], w, np.array([1.0]), f)[0] for f in (1.0, LIFT))
    assert np.all((half - p[0]) @ n.T >= -EXACT)
    assert abs(np.linalg.norm(full) - 1.0) <= depth * (1.0 + 1e-6) + EXACT
    assert abs(np.linalg.norm(half) - 1.0) <= SMOOTH_TOL * depth + EXACT


def test_lift_sign_follows_the_frame():
    ng = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    np.testing.assert_array_equal(lift_sign([[0.1, 0.0, 0.9], [0.0, 0.2, -0.5]], ng), [1.0, -1.0])


# ---------------------------------------------------------------- a near occluder
STRIP_HALF = (0.3, 0.3)  # mm, across and along


def _strip_over_a_triangle(height: float):
    """A coarse sphere, one of its triangles (normal n, centroid c, depth h of the sphere
    above it) and a thin strip parallel to it ``height`` × h above the centroid."""
    mesh = T.uv_sphere(8, 16)
    p = mesh.vertices[mesh.triangles]
    ng = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    ng /= np.linalg.norm(ng, axis=1, keepdims=True)
    tri = int(np.argmax(ng @ np.array([1.0, 0.0, 0.2]) / np.linalg.norm([1.0, 0.0, 0.2])))
    n, c = ng[tri], p[tri].mean(axis=0)
    h = T.RADIUS - np.linalg.norm(c)
    a = np.cross(n, [0.0, 0.0, 1.0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    s0 = c + height * h * n
    v = np.array([s0 + sa * STRIP_HALF[0] * a + sb * STRIP_HALF[1] * b
                  for sa, sb in ((-1, -1), (-1, 1), (1, 1), (1, -1))])
    strip = cad.Mesh(v, np.array([[0, 2, 1], [0, 3, 2]], np.int32), np.tile(n, (4, 1)), v[:, :2],
                     np.tile(a, (4, 1)), np.zeros(2, np.int32), np.zeros(2, np.int32), ("strip",))
    return _merged(mesh, strip), (n, a, b, c, s0)


def _crosses(points, w, frame) -> np.ndarray:
    n, a, b, _, s0 = frame
    t = ((s0 - points) @ n) / (w @ n)
    q = points + t[:, None] * w - s0
    return (t > 0) & (np.abs(q @ a) < STRIP_HALF[0]) & (np.abs(q @ b) < STRIP_HALF[1])


def test_an_occluder_just_above_the_smooth_surface_still_shadows():
    """The strip hovers half the sphere's depth above the smooth surface, within the
    self-shadow reach: the pixels whose shadow rays from the flat hit point and from the
    true sphere both cross it stay dark (the retry from the smooth origin crosses it too)."""
    mesh, frame = _strip_over_a_triangle(1.5)
    n, a, b, c, _ = frame
    w = np.cos(np.radians(60)) * n + np.sin(np.radians(60)) * a  # towards the light
    cam = cad.Camera(eye=tuple(c + 20.0 * n), target=tuple(c), up=tuple(b), fov_deg=5.0,
                     width=96, height=96)
    gb = _render("coarse", mesh=mesh, camera=cam, lights=[cad.DirectionalLight(direction=tuple(-w))])
    o, d = cam.rays()
    k = -np.einsum("ij,ij->i", o, d)  # the true sphere along each primary ray
    true = o + (k - np.sqrt(np.maximum(k * k - (np.einsum("ij,ij->i", o, o) - T.RADIUS**2), 0)))[:, None] * d
    on_sphere = (gb.hit & (gb.part_id == 0)).ravel()
    flat = gb.position.reshape(-1, 3)[on_sphere].astype(float)
    deep = _crosses(flat, w, frame) & _crosses(true[on_sphere], w, frame)
    vis = gb.visibility[0].ravel()[on_sphere]
    assert deep.sum() > 50  # the strip's shadow is in view
    assert not vis[deep].any()
    clear = ~_crosses(flat, w, frame) & ~_crosses(true[on_sphere], w, frame)
    assert vis[clear].all()


def test_a_retry_clears_only_what_the_flat_surface_blocked():
    """near: blocked within the self-shadow reach; retry: from the smooth origin; gap: from
    the hit point to it. Only (near, not retry, not gap) clears."""
    near = np.array([True, True, True, False])
    retry = np.array([False, True, False, False])
    gap = np.array([False, False, True, False])
    from cad.terminator import still_blocked

    np.testing.assert_array_equal(still_blocked(np.concatenate([near, retry, gap])),
                                  [False, True, True, True])
