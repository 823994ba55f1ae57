"""cad.raycast: shading frames, back faces, scale invariance, threads, kernel vs reference."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cad

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the helper module, any import mode
from raycast_meshes import (  # noqa: E402
    assert_no_nan,
    assert_orthonormal_right_handed,
    box,
    box_on_plane,
    grid_plane,
    merged,
    scaled,
    top_camera,
    uv_sphere,
)

ANGLE_TOL = 1e-4  # rad, float32 frame arithmetic


# -- frames --------------------------------------------------------------------------------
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


@settings(max_examples=15, deadline=None)
@given(st.floats(-1, 1), st.floats(0, 2 * np.pi), st.floats(0.5, 3.0))
def test_frames_are_valid_from_any_direction(z, azimuth, distance):
    # Any eye around a sphere-on-box scene with an open plane: no NaN, orthonormal
    # right-handed frames, geometric normals facing the eye.
    mesh = merged(uv_sphere(2.0, (0, 0, 3), 16, 32), box((-2, -2, -1), (2, 2, 1)), grid_plane(12.0))
    r = np.sqrt(1 - z * z)
    eye = 20.0 * distance * np.array([r * np.cos(azimuth), r * np.sin(azimuth), z])
    up = (0, 0, 1) if abs(z) < 0.99 else (0, 1, 0)
    cam = cad.Camera(eye=tuple(eye), target=(0, 0, 1), up=up, fov_deg=40, width=40, height=30)
    gb = cad.raycast(mesh, cam, [cad.DirectionalLight((0.2, 0.4, -1)), cad.PointLight((5, 5, 30))])
    assert gb.hit.any()
    assert_no_nan(gb)
    assert_orthonormal_right_handed(gb)
    towards_eye = np.asarray(eye) - gb.position[gb.hit]
    assert np.all(np.einsum("ij,ij->i", towards_eye, gb.geometric_normal[gb.hit]) >= 0)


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


def test_buffers_are_recycled_only_when_nobody_holds_them():
    mesh, lights = box_on_plane(), [cad.DirectionalLight((1, 0.3, -1))]
    wide = cad.standard_view(mesh.bounds, "iso", 60, 40)
    near = cad.Camera(eye=(30, -30, 30), target=(0, 0, 0), fov_deg=20, width=60, height=40)
    fresh = cad.raycast(mesh, wide, lights)  # its own Tracer: fresh arrays
    reference = {k: v for k, v in fresh.__dict__.items() if isinstance(v, np.ndarray)}
    tracer = cad.Tracer(mesh)
    first = cad.raycast(tracer, near, lights)
    assert not first.stats["recycled_buffers"]
    del first
    again = cad.raycast(tracer, wide, lights)  # `first`'s arrays, cleared and refilled
    assert again.stats["recycled_buffers"]
    for name, value in reference.items():
        np.testing.assert_array_equal(getattr(again, name), value, err_msg=name)
    held = cad.raycast(tracer, near, lights)  # `again` is alive: fresh arrays
    assert not held.stats["recycled_buffers"]
    keep_view = held.position[..., 0]  # a view keeps `held`'s arrays in use
    del again, held
    x = cad.raycast(tracer, near, lights)
    assert x.stats["recycled_buffers"]  # `again`'s arrays; `held`'s are still in use
    assert not cad.raycast(tracer, near, lights).stats["recycled_buffers"]
    assert keep_view.shape == (40, 60)


def test_a_held_hit_mask_does_not_block_recycling_and_is_never_overwritten():
    # Later stages keep the hit mask of the frame they drew (pixel buffers); the G-buffer's
    # other arrays are recycled, with a new mask, and the kept one still says what it said.
    mesh, lights = box_on_plane(), [cad.DirectionalLight((1, 0.3, -1))]
    wide = cad.standard_view(mesh.bounds, "iso", 60, 40)
    near = cad.Camera(eye=(30, -30, 30), target=(0, 0, 0), fov_deg=20, width=60, height=40)
    tracer = cad.Tracer(mesh)
    first = cad.raycast(tracer, near, lights)
    kept = first.hit
    kept_copy = kept.copy()
    del first
    again = cad.raycast(tracer, wide, lights)
    assert again.stats["recycled_buffers"] and again.hit is not kept
    np.testing.assert_array_equal(kept, kept_copy)
    reference = cad.raycast(mesh, wide, lights)  # fresh arrays
    for name, value in reference.__dict__.items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(getattr(again, name), value, err_msg=name)
