"""cad.tessellate, cad.deflection_for and cad.MeshCache against analytic geometry."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox, BRepPrimAPI_MakeCylinder, BRepPrimAPI_MakeSphere
from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt, gp_Trsf, gp_Vec
from OCP.TopLoc import TopLoc_Location

import cad
from cad import Camera, OrthographicCamera, Part, Scene

CENTRE = np.array([3.0, -2.0, 5.0])
RADIUS = 10.0
DEFLECTION = 0.05  # mm
# Surface normals are evaluated at each node's uv, so only node placement error remains.
NORMAL_TOL = 1e-6
# Vertices lie on the surface up to the kernel's tolerance.
POSITION_TOL = 1e-6
FRAME_TOL = 1e-9


def sphere_scene(centre=CENTRE, radius=RADIUS) -> Scene:
    shape = BRepPrimAPI_MakeSphere(gp_Pnt(*centre), radius).Shape()
    return Scene(parts=[Part("ball", shape)])


@pytest.fixture(scope="module")
def sphere_mesh():
    return cad.tessellate(sphere_scene(), DEFLECTION)


def test_sphere_normals_are_radial(sphere_mesh):
    m = sphere_mesh
    radial = (m.vertices - CENTRE) / RADIUS
    np.testing.assert_allclose(np.linalg.norm(m.vertices - CENTRE, axis=1), RADIUS,
                               atol=POSITION_TOL)
    np.testing.assert_allclose(m.normals, radial, atol=NORMAL_TOL)


def test_sphere_triangles_wind_outward(sphere_mesh):
    m = sphere_mesh
    a, b, c = (m.vertices[m.triangles[:, k]] for k in range(3))
    face_n = np.cross(b - a, c - a)
    outward = (a + b + c) / 3 - CENTRE
    assert np.all(np.sum(face_n * outward, axis=1) > 0)


def test_sphere_chord_error_within_deflection(sphere_mesh):
    m = sphere_mesh
    centroids = m.vertices[m.triangles].mean(axis=1)
    sagitta = RADIUS - np.linalg.norm(centroids - CENTRE, axis=1)
    assert sagitta.max() <= DEFLECTION * 1.5  # the centroid is near, not at, the deepest point


def test_frames_are_orthonormal(sphere_mesh):
    m = sphere_mesh
    np.testing.assert_allclose(np.linalg.norm(m.normals, axis=1), 1, atol=FRAME_TOL)
    np.testing.assert_allclose(np.linalg.norm(m.tangents, axis=1), 1, atol=FRAME_TOL)
    np.testing.assert_allclose(np.sum(m.normals * m.tangents, axis=1), 0, atol=FRAME_TOL)


def test_tangent_follows_u_on_the_sphere(sphere_mesh):
    """OCCT's sphere: u is longitude about the z axis, so ∂P/∂u is horizontal, eastward."""
    m = sphere_mesh
    rel = m.vertices - CENTRE
    off_pole = np.hypot(rel[:, 0], rel[:, 1]) > 1e-3 * RADIUS
    east = np.stack([-rel[:, 1], rel[:, 0], np.zeros(len(rel))], axis=1)[off_pole]
    east /= np.linalg.norm(east, axis=1, keepdims=True)
    np.testing.assert_allclose(m.tangents[off_pole], east, atol=1e-6)
    longitude = np.arctan2(rel[off_pole, 1], rel[off_pole, 0])
    wrapped = np.angle(np.exp(1j * (m.uv[off_pole, 0] - longitude)))  # the seam: 0 ≡ 2π
    np.testing.assert_allclose(wrapped, 0, atol=1e-6)
    latitude = np.arcsin(np.clip(rel[off_pole, 2] / RADIUS, -1, 1))
    np.testing.assert_allclose(m.uv[off_pole, 1], latitude, atol=1e-6)


def test_tangents_defined_at_the_poles(sphere_mesh):
    m = sphere_mesh
    rel = m.vertices - CENTRE
    pole = np.hypot(rel[:, 0], rel[:, 1]) < 1e-6 * RADIUS
    assert pole.any(), "the mesh should have vertices at the poles"
    assert np.all(np.isfinite(m.tangents[pole]))


def test_mesh_arrays_consistent(sphere_mesh):
    m = sphere_mesh
    assert m.triangles.dtype == np.int32 and m.part_ids.dtype == np.int32
    assert m.face_ids.dtype == np.int32
    assert m.triangles.min() == 0 and m.triangles.max() == m.n_vertices - 1
    assert m.uv.shape == (m.n_vertices, 2) and m.tangents.shape == (m.n_vertices, 3)
    assert m.part_names == ("ball",) and set(m.part_ids) == {0}
    assert m.stats["triangles"] == m.n_triangles
    assert m.stats["triangles_per_part"] == {"ball": m.n_triangles}


def test_reversed_face_cube_normals_point_out(data_dir):
    with pytest.warns(cad.CADWarning):
        scene = cad.load(data_dir / "cad_broken" / "dodgy_Tsh010_reversed_face_normal.stp")
    m = cad.tessellate(scene, 0.01)
    centre = np.full(3, 0.5)
    out = m.vertices - centre
    assert np.all(np.sum(m.normals * out, axis=1) > 0)
    a, b, c = (m.vertices[m.triangles[:, k]] for k in range(3))
    face_out = (a + b + c) / 3 - centre
    assert np.all(np.sum(np.cross(b - a, c - a) * face_out, axis=1) > 0)
    assert len(np.unique(m.face_ids)) == 6


def test_reversed_solid_flips_winding_and_normals():
    """A solid reversed as a whole: every face REVERSED, the material outside the ball."""
    inside_out = sphere_scene().parts[0].shape.Reversed()
    m = cad.tessellate(Scene([Part("void", inside_out)]), DEFLECTION)
    np.testing.assert_allclose(m.normals, -(m.vertices - CENTRE) / RADIUS, atol=NORMAL_TOL)
    a, b, c = (m.vertices[m.triangles[:, k]] for k in range(3))
    assert np.all(np.sum(np.cross(b - a, c - a) * ((a + b + c) / 3 - CENTRE), axis=1) < 0)


def test_located_shape_is_placed():
    """Normals and tangents rotate with the part's location, positions move with it."""
    trsf = gp_Trsf()
    trsf.SetRotation(gp_Ax2(gp_Pnt(0, 0, 0), gp_Dir(1, 0, 0)).Axis(), np.pi / 2)
    trsf.SetTranslationPart(gp_Vec(100, 0, 0))
    cyl = BRepPrimAPI_MakeCylinder(5.0, 20.0).Shape().Moved(TopLoc_Location(trsf))
    m = cad.tessellate(Scene([Part("cyl", cyl)]), 0.01)
    # axis z rotated 90° about x becomes -y; the cylinder now runs from y=0 to y=-20 at x=100
    lo, hi = m.bounds
    np.testing.assert_allclose([lo[1], hi[1]], [-20, 0], atol=1e-6)
    side = np.abs(np.hypot(m.vertices[:, 0] - 100, m.vertices[:, 2]) - 5) < 1e-6
    side &= np.abs(m.normals[:, 1]) < 1e-9  # lateral face nodes (caps have normals ±y)
    radial = np.stack([m.vertices[:, 0] - 100, np.zeros(m.n_vertices), m.vertices[:, 2]], 1) / 5
    np.testing.assert_allclose(m.normals[side], radial[side], atol=NORMAL_TOL)
    np.testing.assert_allclose(np.sum(m.tangents * m.normals, axis=1), 0, atol=FRAME_TOL)


def test_mirrored_instance_keeps_normals_outward():
    """A mirrored location turns ∂P/∂u × ∂P/∂v inward; normals and winding must stay outward."""
    trsf = gp_Trsf()
    trsf.SetMirror(gp_Ax2(gp_Pnt(50, 0, 0), gp_Dir(1, 0, 0)))
    mirrored = BRepPrimAPI_MakeSphere(gp_Pnt(*CENTRE), RADIUS).Shape().Moved(TopLoc_Location(trsf))
    m = cad.tessellate(Scene([Part("mirror", mirrored)]), DEFLECTION)
    centre = CENTRE * [-1, 1, 1] + [100, 0, 0]
    np.testing.assert_allclose(m.normals, (m.vertices - centre) / RADIUS, atol=NORMAL_TOL)
    a, b, c = (m.vertices[m.triangles[:, k]] for k in range(3))
    assert np.all(np.sum(np.cross(b - a, c - a) * ((a + b + c) / 3 - centre), axis=1) > 0)


def test_coarser_deflection_gives_fewer_triangles():
    scene = sphere_scene()
    counts = [cad.tessellate(scene, d).n_triangles for d in (0.01, 0.04, 0.16, 0.64)]
    assert all(a > b for a, b in zip(counts, counts[1:], strict=False)), counts


def test_parts_subset_keeps_scene_ids():
    box = BRepPrimAPI_MakeBox(gp_Pnt(30, 0, 0), 1, 2, 3).Shape()
    scene = Scene([Part("ball", sphere_scene().parts[0].shape), Part("box", box)])
    full = cad.tessellate(scene, 0.1)
    only_box = cad.tessellate(scene, 0.1, parts=["box"])
    assert set(only_box.part_ids) == {1} and only_box.part_names == ("ball", "box")
    assert set(only_box.face_ids) == set(full.face_ids[full.part_ids == 1])
    assert len(set(full.face_ids)) == 1 + 6  # one spherical face + six planes
    with pytest.raises(KeyError):
        cad.tessellate(scene, 0.1, parts=["nope"])


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_deflection(bad):
    with pytest.raises(ValueError, match="deflection"):
        cad.tessellate(sphere_scene(), bad)


# --- deflection_for -------------------------------------------------------------------------

def camera_at(distance: float, direction=(1.0, 0.3, 0.2)) -> Camera:
    d = np.asarray(direction) / np.linalg.norm(direction)
    return Camera(eye=tuple(CENTRE + d * distance), target=tuple(CENTRE), up=(0, 0, 1),
                  fov_deg=30, width=640, height=480)


def test_deflection_halves_when_twice_as_close():
    scene = sphere_scene()
    far = cad.deflection_for(scene, camera_at(400.0))
    near = cad.deflection_for(scene, camera_at(200.0))
    # distances to the bounding sphere (radius 17 mm), not the centre: the ratio is nearly 2
    assert near == pytest.approx(far / 2, rel=0.1)


def test_deflection_is_half_a_pixel_at_the_nearest_point():
    scene = sphere_scene()
    cam = Camera(eye=(CENTRE[0], CENTRE[1], CENTRE[2] + 200.0), target=tuple(CENTRE),
                 up=(0, 1, 0), fov_deg=30, width=640, height=480)
    bounding_radius = np.sqrt(3) * RADIUS  # the sphere around the bounding box
    expected = 0.5 * cam.pixel_size_at(200.0 - bounding_radius)
    assert cad.deflection_for(scene, cam) == pytest.approx(expected, rel=1e-9)


def test_deflection_orthographic_ignores_distance():
    scene = sphere_scene()
    cams = [OrthographicCamera(eye=tuple(CENTRE + [0, -d, 0]), target=tuple(CENTRE),
                               view_height=50.0) for d in (50.0, 500.0)]
    values = [cad.deflection_for(scene, c) for c in cams]
    assert values[0] == values[1] == pytest.approx(0.5 * 50.0 / 480)


def test_deflection_clamped_inside_and_far():
    scene = sphere_scene()
    inside = cad.deflection_for(scene, camera_at(0.1))
    far = cad.deflection_for(scene, camera_at(1e9))
    assert 0 < inside < far <= 0.02 * scene.size
    with pytest.raises(ValueError):
        cad.deflection_for(scene, camera_at(100.0), pixel_fraction=0)


# --- MeshCache -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def orbit():
    """A sphere scene and a cache warmed by one view at 150 mm from the centre."""
    scene, cache = sphere_scene(), cad.MeshCache()
    cache.get(scene, cad.deflection_for(scene, camera_at(150.0)))
    return scene, cache


@settings(max_examples=25, deadline=None)
@given(azimuth=st.floats(0, 2 * np.pi), elevation=st.floats(-1.2, 1.2))
def test_cache_orbit_never_retessellates(orbit, azimuth, elevation):
    scene, cache = orbit
    d = (np.cos(azimuth) * np.cos(elevation), np.sin(azimuth) * np.cos(elevation),
         np.sin(elevation))
    cache.get(scene, cad.deflection_for(scene, camera_at(150.0, d)))
    assert cache.stats["tessellations"] == 1


def test_cache_zoom_beyond_2x_retessellates_finer():
    scene, cache = sphere_scene(), cad.MeshCache()
    far = cache.get(scene, cad.deflection_for(scene, camera_at(800.0)))
    again = cache.get(scene, cad.deflection_for(scene, camera_at(800.0)))
    assert again is far and cache.stats["tessellations"] == 1 and cache.stats["hits"] == 1
    near = cache.get(scene, cad.deflection_for(scene, camera_at(100.0)))
    assert cache.stats["tessellations"] == 2
    assert near.n_triangles > far.n_triangles and near.deflection < far.deflection
    back = cache.get(scene, cad.deflection_for(scene, camera_at(800.0)))
    assert back is far and cache.stats["tessellations"] == 2


def test_cache_level_is_never_coarser_than_asked():
    scene, cache = sphere_scene(), cad.MeshCache()
    for wanted in (0.013, 0.05, 0.3):
        assert wanted / 2 < cache.get(scene, wanted).deflection <= wanted


def test_cache_coarser_level_really_has_fewer_triangles():
    """BRepMesh keeps a finer triangulation on the shape unless it is cleaned first."""
    scene, cache = sphere_scene(), cad.MeshCache()
    fine = cache.get(scene, 0.01).n_triangles
    coarse = cache.get(scene, 0.5).n_triangles
    assert coarse < fine / 4


def test_cache_is_shared_safely_between_threads():
    scene, cache = sphere_scene(), cad.MeshCache()
    with ThreadPoolExecutor(4) as pool:
        meshes = list(pool.map(lambda _: cache.get(scene, 0.05), range(8)))
    assert cache.stats["tessellations"] == 1 and all(m is meshes[0] for m in meshes)


def test_cache_parts_subset_shares_part_meshes():
    box = BRepPrimAPI_MakeBox(gp_Pnt(30, 0, 0), 1, 2, 3).Shape()
    scene, cache = Scene([Part("ball", sphere_scene().parts[0].shape), Part("box", box)]), \
        cad.MeshCache()
    both = cache.get(scene, 0.1)
    box_only = cache.get(scene, 0.1, parts=["box"])
    assert cache.stats["tessellations"] == 2
    assert box_only.n_triangles == both.stats["triangles_per_part"]["box"]


# --- real parts ----------------------------------------------------------------------------

SOLID_FILES = ["as1-oc-214-mat.stp", "bottle.brep", "bug27693_cornetta-step.stp",
               "bug3883_xr2-ct-214_l-bracket.stp", "ec_soapbox-A.stp", "featuretype.STEP",
               "red_cube_blue_cylinder.step", "screw.step"]
# the kernel's own volume is slow on B-spline solids (1 s for the soap box): analytic ones only
VOLUME_CHECKED = {"bottle.brep", "bug3883_xr2-ct-214_l-bracket.stp", "featuretype.STEP",
                  "red_cube_blue_cylinder.step", "screw.step"}
VOLUME_RTOL = 0.03  # chordal error at 4e-3 × the scene diagonal: at most 1.6 % seen


def mesh_volumes(m) -> np.ndarray:
    """Signed volume per part by the divergence theorem: positive iff triangles wind outward."""
    a, b, c = (m.vertices[m.triangles[:, k]] for k in range(3))
    return np.bincount(m.part_ids, np.einsum("ij,ij->i", a, np.cross(b, c)) / 6,
                       minlength=len(m.part_names))


@pytest.mark.parametrize("name", SOLID_FILES)
def test_real_solids_wind_outward_and_keep_their_volume(data_dir, name):
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    scene = cad.load(data_dir / "cad" / name)
    m = cad.tessellate(scene, scene.size * 4e-3)
    volumes = mesh_volumes(m)
    assert np.all(volumes > 0)
    a, b, c = (m.vertices[m.triangles[:, k]] for k in range(3))
    agree = np.sum(np.cross(b - a, c - a) * m.normals[m.triangles].sum(axis=1), axis=1)
    assert np.all(agree > 0), "vertex normals and winding disagree"
    if name in VOLUME_CHECKED:
        props = GProp_GProps()
        BRepGProp.VolumeProperties_s(scene.parts[0].shape, props)
        assert volumes[0] == pytest.approx(props.Mass(), rel=VOLUME_RTOL)


def test_cache_keeps_only_recent_levels():
    scene, cache = sphere_scene(), cad.MeshCache(max_levels=2)
    first = cache.get(scene, 0.4)
    cache.get(scene, 0.2)
    assert cache.get(scene, 0.4) is first  # still cached, and now the most recent
    cache.get(scene, 0.1)  # evicts 0.2, the least recently used
    assert cache.stats["evictions"] == 1
    assert cache.get(scene, 0.4) is first
    cache.get(scene, 0.2)
    assert cache.stats["tessellations"] == 4
    with pytest.raises(ValueError):
        cad.MeshCache(max_levels=0)
