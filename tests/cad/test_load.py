"""cad.load: every sample file loads into named parts; every broken file fails cleanly or warns."""

from __future__ import annotations

import numpy as np
import pytest

import cad
from cad import CADLoadError, CADWarning

# file -> number of parts (solids, or shells for surface models)
PART_COUNTS = {
    "as1-oc-214-mat.stp": 18,
    "bottle.brep": 1,
    "bug27693_cornetta-step.stp": 1,
    "bug3883_xr2-ct-214_l-bracket.stp": 1,
    "ec_soapbox-A.stp": 1,
    "featuretype.STEP": 1,
    "red_cube_blue_cylinder.step": 2,
    "screw.step": 1,
    "sunglasses_lens.igs": 1,
}
COLOR_TOL = 1e-3  # colours go through float32 in OCCT


def srgb_to_linear(c):
    c = np.asarray(c, float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


@pytest.fixture(scope="module")
def loaded(data_dir):
    return {name: cad.load(data_dir / "cad" / name) for name in PART_COUNTS}


def test_every_sample_file_is_in_the_table(data_dir):
    assert sorted(p.name for p in (data_dir / "cad").iterdir()) == sorted(PART_COUNTS)


@pytest.mark.parametrize("name", sorted(PART_COUNTS))
def test_sample_loads_with_expected_parts(loaded, name):
    scene = loaded[name]
    assert len(scene.parts) == PART_COUNTS[name]
    assert scene.warnings == []
    assert len(set(scene.part_names)) == len(scene.parts), "part names must be unique"
    lo, hi = scene.bounds
    assert np.all(hi > lo) and np.all(np.isfinite(lo))


def test_red_cube_blue_cylinder_names_and_colours(loaded):
    parts = {p.name: p for p in loaded["red_cube_blue_cylinder.step"].parts}
    assert set(parts) == {"red_cube", "blue_cylinder"}
    # the file's COLOUR_RGB values are sRGB; OCCT hands them back linear
    np.testing.assert_allclose(parts["red_cube"].color,
                               srgb_to_linear([0.8666666746, 0.3215686381, 0.1568627506]),
                               atol=COLOR_TOL)
    np.testing.assert_allclose(parts["blue_cylinder"].color,
                               srgb_to_linear([0.2313725501, 0.380392164, 0.7058823705]),
                               atol=COLOR_TOL)


def test_as1_assembly_names_colours_materials(loaded):
    parts = loaded["as1-oc-214-mat.stp"].parts
    leaf = [p.name.split("/")[-1] for p in parts]
    assert sorted(set(leaf)) == ["bolt_1", "l-bracket_1", "nut_1", "nut_2", "nut_3", "plate_1",
                                 "rod_1"]
    assert leaf.count("bolt_1") == 6 and leaf.count("nut_3") == 6
    by_leaf = {}
    for p, n in zip(parts, leaf, strict=True):
        by_leaf.setdefault(n, set()).add((p.color, p.material))
    assert by_leaf["bolt_1"] == {((0.0, 0.0, 1.0), "STEEL")}
    assert by_leaf["l-bracket_1"] == {((0.0, 1.0, 0.0), "ALUMINIUM")}
    assert {m for _, m in by_leaf["plate_1"]} == {"BRONZE"}
    assert by_leaf["nut_1"] == {((1.0, 0.0, 0.0), None)}


def test_placeholder_names_give_way_to_the_file_name(loaded):
    # ec_soapbox-A.stp names its product "the product name"; the IGES lens has bare faces
    assert loaded["ec_soapbox-A.stp"].part_names == ("ec_soapbox-A",)
    assert loaded["sunglasses_lens.igs"].part_names == ("sunglasses_lens",)
    assert loaded["bottle.brep"].part_names == ("bottle",)


def test_as1_instances_are_placed_apart(loaded):
    bolts = [p for p in loaded["as1-oc-214-mat.stp"].parts if p.name.endswith("bolt_1")]
    centres = np.array([np.mean(p.bounds(), axis=0) for p in bolts])
    gaps = np.linalg.norm(centres[:, None] - centres[None], axis=-1)
    assert np.all(gaps[~np.eye(len(bolts), dtype=bool)] > 1.0), "instances share one placement"


def test_step_in_metres_is_converted_to_mm(tmp_path, data_dir):
    text = (data_dir / "cad" / "bug3883_xr2-ct-214_l-bracket.stp").read_text()
    assert "SI_UNIT(.MILLI.,.METRE.)" in text
    metres = tmp_path / "bracket_m.step"
    metres.write_text(text.replace("SI_UNIT(.MILLI.,.METRE.)", "SI_UNIT($,.METRE.)"))
    mm = cad.load(data_dir / "cad" / "bug3883_xr2-ct-214_l-bracket.stp")
    m = cad.load(metres)
    np.testing.assert_allclose(m.bounds[1] - m.bounds[0], 1000 * (mm.bounds[1] - mm.bounds[0]),
                               rtol=1e-6)


def test_extension_is_case_insensitive(tmp_path, data_dir):
    upper = tmp_path / "SCREW.STP"
    upper.write_bytes((data_dir / "cad" / "screw.step").read_bytes())
    assert len(cad.load(upper).parts) == 1


# --- bad input ---------------------------------------------------------------------------

def test_truncated_step(data_dir):
    with pytest.raises(CADLoadError, match="truncated") as err:
        cad.load(data_dir / "cad_broken" / "DERIVED_truncated_ec_soapbox-A.stp")
    assert err.value.path.name == "DERIVED_truncated_ec_soapbox-A.stp"


def test_empty_outer_shell(data_dir):
    with pytest.raises(CADLoadError, match="empty shell"):
        cad.load(data_dir / "cad_broken" / "dodgy_Bo001_empty_outer_shell.stp")


def test_reversed_face_is_repaired_with_a_warning(data_dir):
    with pytest.warns(CADWarning, match="incorrectly oriented"):
        scene = cad.load(data_dir / "cad_broken" / "dodgy_Tsh010_reversed_face_normal.stp")
    assert len(scene.parts) == 1
    assert any("oriented" in w for w in scene.warnings)


def test_garbled_step_is_refused_unless_a_partial_read_is_asked_for(data_dir):
    with pytest.raises(CADLoadError, match="referenced but not defined.*--allow-partial"):
        cad.load(data_dir / "cad_broken" / "occt_bug32314_corrupted.stp")
    with pytest.warns(CADWarning) as record:
        scene = cad.load(data_dir / "cad_broken" / "occt_bug32314_corrupted.stp",
                         allow_partial=True)
    assert len(scene.parts) > 0
    assert any("parse or reference errors" in str(w.message) for w in record)
    assert [str(w.message).split(": ", 1)[1] for w in record] == scene.warnings


def test_tessellated_only_step(data_dir):
    with pytest.raises(CADLoadError, match="tessellated-only"):
        cad.load(data_dir / "cad_broken" / "DERIVED_tessellated_only.stp")


def test_step_that_crashes_the_kernel_is_a_load_error(data_dir):
    """screw.step with 200 bytes changed: translating it segfaults OCCT (in a child here)."""
    with pytest.raises(CADLoadError, match="referenced but not defined"):
        cad.load(data_dir / "cad_broken" / "DERIVED_fuzzed_screw.stp")  # the text check
    with pytest.raises(CADLoadError, match="garbled: the kernel crashed"):
        cad.load(data_dir / "cad_broken" / "DERIVED_fuzzed_screw.stp", allow_partial=True)


def test_truncated_brep(tmp_path, data_dir):
    path = tmp_path / "half.brep"
    path.write_bytes((data_dir / "cad" / "bottle.brep").read_bytes()[:200_000])
    with pytest.raises(CADLoadError, match="BREP"):
        cad.load(path)


def test_every_broken_file_is_covered(data_dir):
    covered = {"DERIVED_truncated_ec_soapbox-A.stp", "dodgy_Bo001_empty_outer_shell.stp",
               "dodgy_Tsh010_reversed_face_normal.stp", "occt_bug32314_corrupted.stp",
               "DERIVED_tessellated_only.stp", "DERIVED_fuzzed_screw.stp"}
    assert {p.name for p in (data_dir / "cad_broken").iterdir()} == covered


@pytest.mark.parametrize("name, content, reason", [
    ("part.obj", b"v 0 0 0\n", "unsupported extension"),
    ("part", b"", "unsupported extension"),
    ("empty.step", b"", "empty file"),
    ("text.step", b"hello, not a step file\n", "not a STEP file"),
    ("noise.igs", bytes(range(256)) * 4, "IGES"),
    ("noise.brep", b"\x00garbage\xff" * 10, "BREP"),
])
def test_bad_files_raise_with_reason(tmp_path, name, content, reason):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(CADLoadError, match=reason) as err:
        cad.load(path)
    assert name in str(err.value)


def test_missing_file(tmp_path):
    with pytest.raises(CADLoadError, match="no such file"):
        cad.load(tmp_path / "absent.step")


def test_step_without_geometry(tmp_path, data_dir):
    text = (data_dir / "cad_broken" / "dodgy_Bo001_empty_outer_shell.stp").read_text()
    start, end = text.index("#100="), text.index("#9000=")
    no_solid = text[:start] + text[end:].replace("(#101)", "()")
    path = tmp_path / "nothing.step"
    path.write_text(no_solid)
    with pytest.raises(CADLoadError, match="no (transferable )?geometry"):
        cad.load(path)


# --- scripts -------------------------------------------------------------------------------

SCRIPT = """
import cadquery as cq
result = cq.Workplane("XY").box(10, 20, 30)
"""


def test_script_refused_without_permission(tmp_path):
    path = tmp_path / "box.py"
    path.write_text("raise SystemExit('must not run')\n")
    with pytest.raises(CADLoadError, match="allow_scripts=True.*--allow-scripts"):
        cad.load(path)


def test_script_result_loads_when_allowed(tmp_path):
    path = tmp_path / "box.py"
    path.write_text(SCRIPT)
    scene = cad.load(path, allow_scripts=True)
    assert scene.part_names == ("result",)
    np.testing.assert_allclose(scene.bounds[1] - scene.bounds[0], [10, 20, 30], atol=1e-6)


def test_script_show_object_names_parts(tmp_path):
    path = tmp_path / "two.py"
    path.write_text("import cadquery as cq\n"
                    "show_object(cq.Workplane().box(1, 1, 1), name='cube')\n"
                    "show_object(cq.Workplane().sphere(2).translate((5, 0, 0)), 'ball')\n")
    scene = cad.load(path, allow_scripts=True)
    assert scene.part_names == ("cube", "ball")


def test_script_result_may_be_a_list(tmp_path):
    path = tmp_path / "list.py"
    path.write_text("import cadquery as cq\n"
                    "result = [cq.Workplane().box(1, 1, 1), cq.Solid.makeSphere(1.0)]\n")
    assert cad.load(path, allow_scripts=True).part_names == ("object_0", "object_1")


def test_script_showing_nothing_or_a_non_shape(tmp_path):
    path = tmp_path / "nothing.py"
    path.write_text("x = 1\n")
    with pytest.raises(CADLoadError, match="showed nothing"):
        cad.load(path, allow_scripts=True)
    path.write_text("result = 42\n")
    with pytest.raises(CADLoadError, match="int, expected a cadquery"):
        cad.load(path, allow_scripts=True)


def test_script_error_is_a_load_error(tmp_path):
    path = tmp_path / "bad.py"
    path.write_text("1 / 0\n")
    with pytest.raises(CADLoadError, match="ZeroDivisionError"):
        cad.load(path, allow_scripts=True)


# --- bundled demo ----------------------------------------------------------------------------

def test_demo_script_matches_its_step_export():
    from resources import path as resource

    step = cad.load(resource("demo", "demo_part.step"))
    script = cad.load(resource("demo", "demo_part.py"), allow_scripts=True)
    assert step.part_names == script.part_names == ("body", "grip", "button", "lens_ring", "lens")
    assert step.warnings == [] and script.warnings == []
    for a, b in zip(step.bounds, script.bounds, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-3)
    for p, q in zip(step.parts, script.parts, strict=True):
        np.testing.assert_allclose(p.color, q.color, atol=COLOR_TOL)


def test_brep_with_a_flipped_face_is_reoriented(tmp_path):
    """The BREP reader has no ShapeFix pass: our own edge-use check must catch the flip."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.BRepTools import BRepTools
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopoDS import TopoDS_Shell, TopoDS_Solid

    from cad.repair import subshapes

    faces = subshapes(BRepPrimAPI_MakeBox(1.0, 2.0, 3.0).Shape(), TopAbs_FACE)
    builder, shell, solid = BRep_Builder(), TopoDS_Shell(), TopoDS_Solid()
    builder.MakeShell(shell)
    for k, face in enumerate(faces):
        builder.Add(shell, face.Reversed() if k == 2 else face)
    builder.MakeSolid(solid)
    builder.Add(solid, shell)
    path = tmp_path / "flipped.brep"
    BRepTools.Write_s(solid, str(path))
    with pytest.warns(CADWarning, match="inconsistent face orientation"):
        scene = cad.load(path)
    mesh = cad.tessellate(scene, 0.01)
    outward = mesh.vertices - [0.5, 1.0, 1.5]
    assert np.all(np.sum(mesh.normals * outward, axis=1) > 0)
