"""cad.raycast against analytic geometry: planes, boxes, spheres built here with numpy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cad

DEPTH_RTOL = 1e-5  # float32 ray distances in the unit-size frame
ANGLE_TOL = 1e-4  # rad, float32 frame arithmetic
UNIT_TOL = 1e-5  # length / orthogonality of float32 frame vectors


# -- meshes -------------------------------------------------------------------------------

def mesh_from(vertices, triangles, normals, tangents, uv=None, part=0, face=0) -> cad.Mesh:
    v = np.asarray(vertices, float)
    t = np.asarray(triangles, np.int32)
    uv = v[:, :2].copy() if uv is None else np.asarray(uv, float)
    return cad.Mesh(v, t, np.asarray(normals, float), uv, np.asarray(tangents, float),
                    np.full(len(t), part, np.int32), np.full(len(t), face, np.int32),
                    tuple(f"part{i}" for i in range(part + 1)))


def grid_plane(size=10.0, z=0.0, n=1) -> cad.Mesh:
    """A square of edge ``size`` at height z, normal +z, tangent +x; n×n cells, 2 triangles each."""
    s = np.linspace(-size / 2, size / 2, n + 1)
    x, y = np.meshgrid(s, s)
    v = np.stack([x.ravel(), y.ravel(), np.full(x.size, z)], axis=1)
    i = np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]
    i = i.ravel()
    tris = np.concatenate([np.stack([i, i + 1, i + n + 2], 1),
                           np.stack([i, i + n + 2, i + n + 1], 1)])
    return mesh_from(v, tris, np.tile([0, 0, 1.0], (len(v), 1)), np.tile([1.0, 0, 0], (len(v), 1)))


def box(lo, hi, part=0) -> cad.Mesh:
    """An axis-aligned box, 4 vertices per face (flat normals), outward winding."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    verts, tris, normals, tangents = [], [], [], []
    for axis in range(3):
        for sign in (-1, 1):
            n = np.zeros(3)
            n[axis] = sign
            a, b = (axis + 1) % 3, (axis + 2) % 3
            if sign < 0:
                a, b = b, a  # keep (a, b, n) right-handed so the winding faces outward
            centre = (lo + hi) / 2 + n * (hi - lo) / 2
            ea, eb = np.zeros(3), np.zeros(3)
            ea[a], eb[b] = (hi - lo)[a] / 2, (hi - lo)[b] / 2
            base = len(verts)
            verts += [centre - ea - eb, centre + ea - eb, centre + ea + eb, centre - ea + eb]
            tris += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
            normals += [n] * 4
            tangents += [ea / np.linalg.norm(ea)] * 4
    return mesh_from(verts, tris, normals, tangents, part=part)


def uv_sphere(radius=5.0, centre=(0, 0, 0), n_theta=48, n_phi=96) -> cad.Mesh:
    """A UV sphere with exact normals (p - c)/r and tangents ∂P/∂φ (degenerate at the poles)."""
    th = np.linspace(0, np.pi, n_theta + 1)
    ph = np.linspace(0, 2 * np.pi, n_phi + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1).reshape(-1, 3)
    tang = np.stack([-np.sin(P), np.cos(P), np.zeros_like(P)], -1).reshape(-1, 3)
    tang[np.isclose(np.sin(T).ravel(), 0)] = 0  # the poles: let the tracer fall back
    i = (np.arange(n_theta)[:, None] * (n_phi + 1) + np.arange(n_phi)[None, :]).ravel()
    tris = np.concatenate([np.stack([i, i + n_phi + 1, i + n_phi + 2], 1),
                           np.stack([i, i + n_phi + 2, i + 1], 1)])
    v = np.asarray(centre, float) + radius * n
    uv = np.stack([P.ravel(), T.ravel()], 1)
    return mesh_from(v, tris, n, tang, uv=uv)


def merged(*meshes) -> cad.Mesh:
    offsets = np.cumsum([0] + [m.n_vertices for m in meshes[:-1]])
    cat = lambda name: np.concatenate([getattr(m, name) for m in meshes])  # noqa: E731
    tris = np.concatenate([m.triangles + o for m, o in zip(meshes, offsets, strict=True)])
    parts = np.concatenate([np.full(m.n_triangles, k, np.int32) for k, m in enumerate(meshes)])
    faces = np.arange(len(tris), dtype=np.int32)
    return cad.Mesh(cat("vertices"), tris.astype(np.int32), cat("normals"), cat("uv"),
                    cat("tangents"), parts, faces, tuple(f"part{k}" for k in range(len(meshes))))


def scaled(mesh: cad.Mesh, factor: float, shift=(0, 0, 0)) -> cad.Mesh:
    return cad.Mesh(mesh.vertices * factor + shift, mesh.triangles, mesh.normals, mesh.uv,
                    mesh.tangents, mesh.part_ids, mesh.face_ids, mesh.part_names)


def top_camera(distance=50.0, fov=10.0, w=64, h=48, target=(0, 0, 0)):
    t = np.asarray(target, float)
    return cad.Camera(eye=tuple(t + (0, 0, distance)), target=tuple(t), up=(0, 1, 0),
                      fov_deg=fov, width=w, height=h)


def box_on_plane() -> cad.Mesh:
    return merged(grid_plane(100.0, n=4), box((-5, -5, 0), (5, 5, 10)))


def assert_no_nan(gb: cad.GBuffer) -> None:
    for name, arr in gb.__dict__.items():
        if isinstance(arr, np.ndarray) and arr.dtype.kind == "f":
            values = arr[..., gb.hit] if name in ("theta_i", "phi_i", "visibility",
                                                   "light_scale") else arr[gb.hit]
            assert np.all(np.isfinite(values)), name


# -- depth, position, misses ----------------------------------------------------------------

@pytest.mark.parametrize("distance", [7.5, 50.0, 400.0])
def test_plane_depth_is_exact(distance):
    cam = top_camera(distance, fov=2 * np.degrees(np.arctan(6.0 / distance)))
    gb = cad.raycast(grid_plane(10.0), cam)
    o, d = cam.rays()
    expected = (distance / -d[:, 2]).reshape(gb.shape)
    foot = (o + expected.reshape(-1, 1) * d).reshape(*gb.shape, 3)
    inside = np.all(np.abs(foot[..., :2]) < 5.0, axis=-1)
    assert np.array_equal(gb.hit, inside) and 0 < gb.hit.sum() < gb.hit.size
    np.testing.assert_allclose(gb.depth[gb.hit], expected[gb.hit], rtol=DEPTH_RTOL)
    np.testing.assert_allclose(gb.position[..., 2], 0.0, atol=distance * DEPTH_RTOL)
    assert_no_nan(gb)


def test_missed_pixels_have_documented_values():
    gb = cad.raycast(grid_plane(2.0), top_camera(50.0), [cad.DirectionalLight()])
    miss = ~gb.hit
    assert 0 < miss.sum() < miss.size
    assert np.all(np.isinf(gb.depth[miss])) and np.all(gb.part_id[miss] == -1)
    assert np.all(gb.face_id[miss] == -1)
    for arr in (gb.position, gb.shading_normal, gb.tangent, gb.uv, gb.theta_o):
        assert np.all(arr[miss] == 0)
    assert np.all(gb.visibility[:, miss] == 0) and np.all(gb.light_scale[:, miss] == 0)


def test_orthographic_depth_and_area():
    cam = cad.OrthographicCamera(eye=(0, 0, 30), target=(0, 0, 0), up=(0, 1, 0),
                                 view_height=20.0, width=200, height=200)
    gb = cad.raycast(grid_plane(10.0, z=-2.0), cam)
    np.testing.assert_allclose(gb.depth[gb.hit], 32.0, rtol=DEPTH_RTOL)
    assert gb.hit.sum() == 100 * 100  # 10 mm square at 0.1 mm pixels, aligned to the grid
    np.testing.assert_allclose(gb.theta_o[gb.hit], 0.0, atol=1e-3)


def test_ids_and_uv_come_from_the_hit_triangle():
    mesh = merged(grid_plane(10.0), box((-1, -1, 0), (1, 1, 2)))
    gb = cad.raycast(mesh, top_camera(50.0, w=96, h=96))
    on_box = gb.hit & (gb.position[..., 2] > 1.0)
    assert np.all(gb.part_id[on_box] == 1) and np.all(gb.part_id[gb.hit & ~on_box] == 0)
    assert gb.part_names == ("part0", "part1")
    plane = gb.hit & ~on_box & (gb.part_id == 0)
    np.testing.assert_allclose(gb.uv[plane], gb.position[plane][:, :2], atol=1e-4)


# -- light angles -------------------------------------------------------------------------------

@pytest.mark.parametrize("incidence_deg", [0.0, 20.0, 45.0, 80.0])
def test_directional_theta_i_is_the_incidence_angle(incidence_deg):
    a = np.radians(incidence_deg)
    light = cad.DirectionalLight(direction=(np.sin(a), 0.0, -np.cos(a)))
    gb = cad.raycast(grid_plane(10.0), top_camera(50.0), [light])
    np.testing.assert_allclose(gb.theta_i[0][gb.hit], a, atol=ANGLE_TOL)
    if incidence_deg > 0:  # towards the light is −x: φ = π from the +x tangent
        np.testing.assert_allclose(gb.phi_i[0][gb.hit], np.pi, atol=ANGLE_TOL)
    assert np.all(gb.visibility[0][gb.hit] == 1)
    assert np.all(gb.light_scale[0][gb.hit] == 1)


@pytest.mark.parametrize("hair", [1e-4, 1e-9])
@pytest.mark.parametrize("compiled", [True, False])
def test_phi_wraps_into_zero_two_pi(hair, compiled):
    # Towards the light: +x with a hair of −y, so φ is just below 2π (not −ε), and for
    # the finest hair so close that float32 would round it up to 2π itself.
    light = cad.DirectionalLight(direction=(-1.0, hair, -1.0))
    gb = cad.raycast(grid_plane(10.0), top_camera(50.0), [light], compiled=compiled)
    phi = gb.phi_i[0][gb.hit]
    assert np.all((phi >= 0) & (phi < 2 * np.pi))
    expected = 2 * np.pi - hair * np.sqrt(2)
    circular = np.minimum(np.abs(phi - expected), 2 * np.pi - np.abs(phi - expected))
    assert circular.max() < ANGLE_TOL


@settings(max_examples=25, deadline=None)
@given(st.floats(0.05, 3.1), st.floats(0.0, 2 * np.pi))
def test_angles_reconstruct_the_light_direction(theta, phi):
    towards = np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
    gb = cad.raycast(grid_plane(10.0), top_camera(50.0, w=8, h=6), [cad.DirectionalLight(-towards)])
    th, ph = gb.theta_i[0][gb.hit], gb.phi_i[0][gb.hit]
    assert np.all((ph >= 0) & (ph < 2 * np.pi)) and np.all((th >= 0) & (th <= np.pi))
    local = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    np.testing.assert_allclose(local, np.broadcast_to(towards, local.shape), atol=ANGLE_TOL)
    assert np.all(gb.visibility[0][gb.hit] == (theta < np.pi / 2))


def test_point_light_falls_off_as_inverse_square_metres():
    lights = [cad.PointLight((0, 0, 1000.0), intensity=2.0), cad.PointLight((0, 0, 500.0))]
    gb = cad.raycast(grid_plane(10.0), top_camera(50.0), lights)
    p = gb.position[gb.hit].astype(float)
    for k, light in enumerate(lights):
        r_m = np.linalg.norm(np.asarray(light.position) - p, axis=1) / 1000.0
        np.testing.assert_allclose(gb.light_scale[k][gb.hit], light.intensity / r_m**2, rtol=1e-5)
    centre = gb.light_scale[:, 24, 32]
    np.testing.assert_allclose(centre, [2.0, 4.0], rtol=1e-4)


def test_point_light_below_surface_and_between_is_dark():
    gb = cad.raycast(grid_plane(10.0), top_camera(50.0), [cad.PointLight((0, 0, -10.0))])
    assert np.all(gb.visibility[0][gb.hit] == 0)


# -- shadows --------------------------------------------------------------------------------

def test_box_shadow_covers_the_projected_area():
    # 45° light travelling +x: the 10 mm box throws a 10 mm shadow beyond its +x face.
    cam = cad.OrthographicCamera(eye=(0, 0, 50), target=(0, 0, 0), up=(0, 1, 0),
                                 view_height=40.0, width=400, height=400)
    light = cad.DirectionalLight(direction=(1.0, 0.0, -1.0))
    gb = cad.raycast(box_on_plane(), cam, [light])
    ground = gb.hit & (gb.position[..., 2] < 1e-3)
    shadow = ground & (gb.visibility[0] == 0)
    pixel_area = (40.0 / 400) ** 2
    area = shadow.sum() * pixel_area
    assert area == pytest.approx(10.0 * 10.0, rel=0.03)
    x, y = gb.position[shadow][:, 0], gb.position[shadow][:, 1]
    assert x.min() > 5 - 0.2 and x.max() < 15 + 0.2 and np.abs(y).max() < 5 + 0.2
    top = gb.hit & (gb.position[..., 2] > 10 - 1e-3)
    assert top.sum() > 0 and np.all(gb.visibility[0][top] == 1)


def test_shadows_off_keeps_only_the_horizon():
    light = cad.DirectionalLight(direction=(1.0, 0.0, -1.0))
    gb = cad.raycast(box_on_plane(), top_camera(80.0, fov=30), [light], shadows=False)
    assert np.all(gb.visibility[0][gb.hit & (gb.position[..., 2] < 1e-3)] == 1)


@pytest.mark.parametrize("elevation_deg", [1.0, 0.1])
def test_grazing_light_gives_no_acne_on_a_flat_plane(elevation_deg):
    e = np.radians(elevation_deg)
    for mesh in (grid_plane(10.0, n=40), scaled(grid_plane(10.0, n=40), 3800.0)):
        light = cad.DirectionalLight(direction=(np.cos(e), 0.3, -np.sin(e)))
        lo, hi = mesh.bounds
        cam = cad.views.standard_view((lo, hi), "iso", 96, 72)
        gb = cad.raycast(mesh, cam, [light])
        assert gb.hit.sum() > 1000
        assert np.all(gb.visibility[0][gb.hit] == 1)


# -- frames ---------------------------------------------------------------------------------

def assert_orthonormal_right_handed(gb):
    n, t, b = (a[gb.hit].astype(float) for a in (gb.shading_normal, gb.tangent, gb.bitangent))
    for v in (n, t, b, gb.geometric_normal[gb.hit]):
        np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=UNIT_TOL)
    for a, c in ((n, t), (n, b), (t, b)):
        np.testing.assert_allclose(np.einsum("ij,ij->i", a, c), 0.0, atol=UNIT_TOL)
    np.testing.assert_allclose(np.cross(n, t), b, atol=UNIT_TOL)


def test_sphere_frames_and_normals():
    mesh = uv_sphere(5.0, centre=(1, 2, 3))
    lo, hi = mesh.bounds
    for view in ("iso", "top", "bottom"):  # top/bottom look at the degenerate-tangent poles
        gb = cad.raycast(mesh, cad.views.standard_view((lo, hi), view, 120, 90),
                         [cad.DirectionalLight((0, 0, -1))])
        assert_no_nan(gb)
        assert_orthonormal_right_handed(gb)
        exact = (gb.position[gb.hit] - (1, 2, 3)) / 5.0
        facet = np.pi / 48  # angular size of one tessellation cell
        cos = np.einsum("ij,ij->i", exact, gb.shading_normal[gb.hit])
        assert np.all(cos > np.cos(facet))
        np.testing.assert_allclose(gb.theta_i[0][gb.hit],
                                   np.arccos(np.clip(gb.shading_normal[gb.hit][:, 2], -1, 1)),
                                   atol=ANGLE_TOL)


def test_open_shell_seen_from_behind_gets_a_flipped_frame():
    cam = cad.Camera(eye=(0, 0, -50), target=(0, 0, 0), up=(0, 1, 0), fov_deg=10, width=64,
                     height=48)
    below, above = cad.DirectionalLight((0.2, 0, 1)), cad.DirectionalLight((0.2, 0, -1))
    gb = cad.raycast(grid_plane(10.0), cam, [below, above])
    assert gb.hit.sum() > 1000
    np.testing.assert_allclose(gb.geometric_normal[gb.hit], [[0, 0, -1]] * gb.hit.sum(), atol=1e-6)
    np.testing.assert_allclose(gb.shading_normal[gb.hit][:, 2], -1.0, atol=1e-6)
    assert np.all(gb.theta_o[gb.hit] < np.pi / 2)
    assert_orthonormal_right_handed(gb)
    assert np.all(gb.visibility[0][gb.hit] == 1) and np.all(gb.visibility[1][gb.hit] == 0)


def test_zero_or_nan_vertex_attributes_fall_back_without_nan():
    plane = grid_plane(10.0, n=2)
    normals, tangents = plane.normals.copy(), plane.tangents.copy()
    normals[::2], tangents[1::2] = 0.0, np.nan
    bad = cad.Mesh(plane.vertices, plane.triangles, normals, plane.uv, tangents,
                   plane.part_ids, plane.face_ids, plane.part_names)
    gb = cad.raycast(bad, top_camera(50.0), [cad.DirectionalLight(), cad.PointLight((0, 0, 9))])
    assert_no_nan(gb)
    assert_orthonormal_right_handed(gb)


# -- robustness: scale, threads, reuse, bad input --------------------------------------------

@pytest.mark.parametrize("factor, shift", [(1e-3, (0, 0, 0)), (1e3, (0, 0, 0)),
                                           (4e3, (0, 0, 0)), (1.0, (38000.0, -5000.0, 0.0))])
def test_scaled_scenes_match_the_10_mm_one(factor, shift):
    base = merged(grid_plane(10.0, n=3), box((-1, -1, 0), (1, 1, 2)), uv_sphere(1.0, (2.5, 2.5, 1)))
    eye, light = np.array([12.0, -15.0, 14.0]), cad.DirectionalLight((1.0, 0.5, -1.0))
    cams = [cad.Camera(eye=tuple(eye * f + s), target=tuple(np.zeros(3) + s), fov_deg=30,
                       width=80, height=60) for f, s in ((1.0, 0.0), (factor, np.asarray(shift)))]
    meshes = (base, scaled(base, factor, shift))
    ref, gb = (cad.raycast(m, c, [light]) for m, c in zip(meshes, cams, strict=True))
    differ = ref.hit != gb.hit
    assert differ.sum() <= 2, "hit masks must agree (a pixel or two on silhouette edges)"
    both = ref.hit & gb.hit
    for name in ("theta_o", "phi_o"):
        close = np.isclose(getattr(ref, name)[both], getattr(gb, name)[both], atol=1e-3)
        assert close.mean() > 0.995, name
    np.testing.assert_allclose(gb.depth[both], ref.depth[both] * factor, rtol=1e-3)
    assert (ref.visibility[0][both] != gb.visibility[0][both]).sum() <= 0.002 * both.sum() + 2


def test_threads_do_not_change_the_result():
    mesh, light = box_on_plane(), cad.DirectionalLight((1, 0.3, -1))
    cam = cad.views.standard_view(mesh.bounds, "iso", 120, 90)
    one, three = (cad.raycast(mesh, cam, [light], threads=k) for k in (1, 3))
    for name in ("hit", "depth", "shading_normal", "theta_i", "visibility"):
        np.testing.assert_array_equal(getattr(one, name), getattr(three, name))
    assert one.stats["threads"] == 1 and three.stats["threads"] == 3


def test_tracer_reuse_skips_the_bvh_and_stats_count_rays():
    tracer = cad.Tracer(box_on_plane())
    cam = cad.views.standard_view(tracer.mesh.bounds, "front", 40, 30)
    gb = cad.raycast(tracer, cam, [cad.DirectionalLight((0, 1, -1))])
    s = gb.stats
    assert s["bvh_build_ms"] == 0 and s["n_primary_rays"] == 1200
    assert 0 < s["n_shadow_rays"] <= s["n_hits"] == gb.hit.sum()
    assert all(s[k] >= 0 for k in ("primary_rays_ms", "shadow_rays_ms", "frames_angles_ms"))
    assert gb.light_groups == ("key",)


def test_empty_mesh_and_no_lights():
    none = np.zeros(0, np.int32)
    empty = cad.Mesh(np.zeros((0, 3)), np.zeros((0, 3), np.int32), np.zeros((0, 3)),
                     np.zeros((0, 2)), np.zeros((0, 3)), none, none)
    gb = cad.raycast(empty, top_camera(), [])
    assert not gb.hit.any() and gb.theta_i.shape == (0, 48, 64)


def test_bad_input_is_refused():
    plane = grid_plane()
    with pytest.raises(ValueError, match="triangle indices"):
        cad.raycast(cad.Mesh(plane.vertices, plane.triangles + 10, plane.normals, plane.uv,
                             plane.tangents, plane.part_ids, plane.face_ids), top_camera())
    with pytest.raises(ValueError, match="normals"):
        cad.raycast(cad.Mesh(plane.vertices, plane.triangles, plane.normals[:2], plane.uv,
                             plane.tangents, plane.part_ids, plane.face_ids), top_camera())
    with pytest.raises(ValueError, match="direction"):
        cad.DirectionalLight((0, 0, 0))
    with pytest.raises(ValueError, match="intensity"):
        cad.PointLight((0, 0, 1), intensity=-1)


def test_tessellated_cadquery_sphere_normals():
    import cadquery as cq

    radius, deflection = 5.0, 0.02
    scene = cad.Scene([cad.Part("sphere", cq.Workplane().sphere(radius).val().wrapped)])
    mesh = cad.tessellate(scene, deflection)
    light = cad.DirectionalLight((0.3, 0.2, -1.0))
    gb = cad.raycast(mesh, cad.standard_view(scene.bounds, "iso", 96, 72), [light])
    assert gb.hit.sum() > 1000
    assert_no_nan(gb)
    assert_orthonormal_right_handed(gb)
    p = gb.position[gb.hit].astype(float)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), radius, atol=2 * deflection)
    # Normals interpolated from exact surface normals: within the chord angle √(8δ/r).
    cos = np.einsum("ij,ij->i", p / np.linalg.norm(p, axis=1, keepdims=True),
                    gb.shading_normal[gb.hit])
    assert np.all(cos > np.cos(np.sqrt(8 * deflection / radius)))
    # A lit convex body never shadows itself where its normal faces the light.
    towards = -np.asarray(light.direction)
    facing = gb.shading_normal[gb.hit] @ towards > 0.05
    assert np.all(gb.visibility[0][gb.hit][facing] == 1)


@pytest.mark.parametrize("view", ["iso", "top"])
def test_compiled_kernel_matches_the_numpy_reference(view):
    lifted = scaled(grid_plane(5.0), 1, (0, 20, 1))
    mesh = merged(box_on_plane(), uv_sphere(3.0, (20, 20, 3)), lifted)
    lights = [cad.DirectionalLight((1, 0.3, -1)), cad.PointLight((30, -20, 40), 3.0, "fill")]
    for cam in (cad.standard_view(mesh.bounds, view, 96, 72),
                cad.standard_view(mesh.bounds, view, 96, 72, orthographic=True)):
        fast, ref = (cad.raycast(mesh, cam, lights, compiled=c) for c in (True, False))
        assert fast.stats["compiled"] and not ref.stats["compiled"]
        np.testing.assert_array_equal(fast.hit, ref.hit)
        # The two ray generators differ in the last float32 bit: a ray exactly on a shared
        # edge may pick the other triangle (same surface, so every value below still agrees).
        same = fast.hit & (fast.face_id == ref.face_id)  # merged(): one face id per triangle
        assert same.sum() > 0.99 * fast.hit.sum()
        for name in ("depth", "position", "geometric_normal", "shading_normal", "tangent",
                     "bitangent", "uv", "light_scale", "theta_o", "theta_i"):
            a, b = getattr(fast, name), getattr(ref, name)
            per_light = name in ("light_scale", "theta_i")  # (L, H, W)
            a, b = (a[:, same], b[:, same]) if per_light else (a[same], b[same])
            # float32 arccos in the reference loses ~3e-4 rad next to the normal
            atol = 5e-4 if name.startswith("theta") else 1e-4
            np.testing.assert_allclose(a, b, rtol=1e-4, atol=atol, err_msg=name)
        dphi = np.abs(fast.phi_i - ref.phi_i)
        dphi = np.minimum(dphi, 2 * np.pi - dphi)[:, same & (fast.theta_i.min(0) > 1e-2)]
        assert dphi.max() < 1e-3
        assert (fast.visibility != ref.visibility).mean() < 1e-3


def test_robust_mode_closes_the_cracks_at_shared_vertices():
    # Rays aimed exactly at interior vertices of a fine grid: Embree's fast mode lets many
    # slip between the triangles sharing the vertex; robust (watertight) mode does not.
    n, count = 50, 20000
    plane = grid_plane(1.0, n=n)
    rng = np.random.default_rng(1)
    k = rng.integers(1, n, size=(count, 2))
    targets = np.column_stack([-0.5 + k / n, np.zeros(count)])
    eye = np.array([0.93, -2.31, 3.9])
    misses = {}
    for robust in (True, False):
        tracer = cad.Tracer(plane, robust=robust)
        d = targets - eye
        d = (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)
        o = np.broadcast_to(tracer.to_frame(eye).astype(np.float32), d.shape)
        misses[robust] = int((tracer.scene.run(o, d, output=1)["primID"] < 0).sum())
    assert misses[True] <= 0.01 * count and misses[True] * 10 < misses[False]
