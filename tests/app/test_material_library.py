"""The material library's core: lobe width and grid warnings on real measured files,
swatches through our own stages, and the CAD colour / material name first assignment."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cad
import spectral
from app.core import cad_materials
from app.core.material_library import COARSE, MaterialLibrary, describe, load_file
from app.core.material_lobe import half_width, specular_lobe
from app.core.swatches import SwatchSpec, render_swatch
from spectral.brdf.analytic import Lambertian

DATA = Path(__file__).resolve().parents[1] / "data"
#: a white diffuser facing the light: Y = 100 (the swatch docstring's claim), to float32 rounding
WHITE_Y_TOL = 0.1
#: HWHM of a well-sampled Gaussian from linear interpolation between nodes (degrees)
GAUSS_HWHM_TOL = 0.05
#: CIEDE2000 between a candidate and itself
SAME_DE = 1e-6


@pytest.fixture(scope="module")
def library():
    return MaterialLibrary()


def resampled(brdf, grid):
    """``brdf`` measured again on a coarser ``grid`` (its own interpolation at the new nodes)."""
    signals = np.asarray(brdf.evaluate(*grid.nodes()), np.float32)
    return dataclasses.replace(brdf, signals=signals, grid=grid)


# ------------------------------------------------------------------ half width
def test_half_width_of_a_well_sampled_gaussian():
    s = np.arange(-60.0, 60.01, 0.5)
    sigma = 6.0
    hwhm, step = half_width(s, np.exp(-0.5 * ((s - 10.0) / sigma) ** 2) + 0.2)
    assert hwhm == pytest.approx(sigma * np.sqrt(2 * np.log(2)), abs=GAUSS_HWHM_TOL)
    assert step == 0.5


def test_half_width_none_without_a_peak_or_without_data():
    s = np.array([-30.0, 0.0, 30.0])
    assert half_width(s, np.zeros(3)) is None
    assert half_width(s, np.array([np.nan, 1.0, 2.0])) is None
    assert half_width(s, np.array([1.0, 2.0, 3.0])) is None  # rises to the table's edge


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 10.0), min_size=3, max_size=30), st.floats(0.01, 100.0),
       st.floats(0.0, 50.0), st.floats(-90.0, 90.0))
def test_half_width_ignores_scale_floor_and_shift(values, scale, floor, shift):
    y = np.asarray(values)
    s = np.arange(y.size, dtype=float) * 5.0
    base = half_width(s, y)
    moved = half_width(s + shift, scale * y + floor)
    if base is None:
        return
    # a constant floor can turn a peak of low contrast into none; otherwise the width is the same
    if moved is not None:
        assert moved == pytest.approx(base, rel=1e-6, abs=1e-6)
    assert 0 < base[0] and base[1] == 5.0


# ------------------------------------------------------------------ real measured files
def test_carpaint_clear_coat_is_too_sharp_for_its_2_degree_grid():
    path = DATA / "brdf" / "carpaint_red.mbsdf"
    entry = describe(str(path), load_file(path), "MDL file", str(path))
    assert entry.grid_step_deg == pytest.approx(2.0)
    assert entry.lobe_hwhm_deg <= entry.grid_step_deg
    assert any(w.startswith(COARSE) for w in entry.warnings)
    assert entry.display_name == "carpaint_red" and str(path) in entry.tooltip()
    assert entry.source == "MDL file" and entry.n_bands == 16


def test_cardboard_is_resolved_by_its_5_degree_grid():
    path = DATA / "brdf" / "cardboard_rgb.bsdf"
    entry = describe(str(path), load_file(path), "RGL file", str(path))
    assert entry.grid_step_deg == pytest.approx(5.0)
    assert entry.warnings == ()
    assert entry.lobe_hwhm_deg is None or entry.lobe_hwhm_deg > entry.grid_step_deg


def test_metal_on_a_30_degree_grid_is_flagged_and_on_its_own_5_degree_grid_is_not():
    metal = spectral.load_material("metal")
    fine = specular_lobe(metal)
    assert fine is not None and not fine.too_coarse
    assert 2 * fine.step_deg < fine.hwhm_deg < 30.0  # a GGX α = 0.2 lobe, well inside a 30° step
    coarse = resampled(metal, spectral.AngleGrid.isotropic3d(30.0, 60.0))
    lobe = specular_lobe(coarse)
    assert lobe is not None and lobe.too_coarse and lobe.step_deg == pytest.approx(30.0)
    entry = describe("metal@30", coarse, "built-in")
    assert len(entry.warnings) == 1 and entry.warnings[0].startswith(COARSE)
    assert "θ step 30°" in entry.warnings[0] and "30°" in entry.info()


def test_narrow_satin_flagged_on_the_seed_20_degree_grid_not_on_5_degrees(library):
    assert library.entry("red-satin").warnings and not library.entry("red-satin-5deg").warnings


def test_a_diffuse_material_has_no_lobe(library):
    entry = library.entry("matte-paint")
    assert entry.lobe_hwhm_deg is None and entry.warnings == ()


def test_library_lists_built_ins_then_files_by_stem(tmp_path):
    lib = MaterialLibrary()
    seen = []
    lib.changed.connect(lambda: seen.append(1))
    path = str(DATA / "brdf" / "cardboard_rgb.bsdf")
    assert lib.add_file(path) == path and lib.names()[-1] == path and seen == [1]
    assert set(spectral.material_names()) <= set(lib.names())
    assert lib.display_name(path) == "cardboard_rgb"
    assert lib.entry(path).source == "RGL file"
    assert spectral.load_material(path) is not None  # the pipeline resolves the imported file by name
    bad = tmp_path / "notes.txt"
    bad.write_text("x")
    with pytest.raises(spectral.SpectralError, match="notes.txt: not a material file"):
        lib.add_file(bad)


# ------------------------------------------------------------------ swatches
def test_white_diffuser_patch_is_Y_100_and_illuminant_changes_the_swatch():
    white = spectral.AnalyticMaterial(Lambertian(1.0), spectral.BandModel.default())
    d65 = render_swatch(white, SwatchSpec(size=16))
    assert d65.patch_XYZ[1] == pytest.approx(100.0, abs=WHITE_Y_TOL)
    assert d65.image.shape == (16, 16, 3) and d65.image.dtype == np.uint8
    assert d65.image[0, 0].tolist() == [0, 0, 0] and d65.image[8, 8].max() > 100  # background, sphere
    a = render_swatch(white, SwatchSpec(illuminant="A", size=16))
    assert a.patch_XYZ[2] < 0.5 * d65.patch_XYZ[2]  # tungsten: far less blue


def test_swatches_are_cached_per_spec(library):
    spec = SwatchSpec(size=8)
    first = library.swatch("matte-paint", spec)
    assert library.swatch("matte-paint", spec) is first
    assert library.swatch("matte-paint", dataclasses.replace(spec, illuminant="A")) is not first


# ------------------------------------------------------------------ CAD colours and names
def test_linear_rgb_to_Lab_references():
    np.testing.assert_allclose(cad_materials.linear_rgb_to_Lab((1.0, 1.0, 1.0)), [100.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(cad_materials.linear_rgb_to_Lab((0.0, 0.0, 0.0)), [0.0, 0.0, 0.0], atol=1e-6)
    # sRGB red (255, 0, 0): CIELAB (D65) L 53.24, a 80.09, b 67.20
    red = cad_materials.linear_rgb_to_Lab((1.0, 0.0, 0.0))
    np.testing.assert_allclose(red, [53.24, 80.09, 67.20], atol=0.05)
    assert cad_materials.linear_rgb_to_Lab(np.ones((2, 4, 3))).shape == (2, 4, 3)
    assert cad_materials.hex_of_linear((0.2159, 0.2159, 0.2159)) == "#808080"


def test_nearest_picks_the_closest_and_names_its_delta_e():
    lab = {n: cad_materials.linear_rgb_to_Lab(c) for n, c in
           {"red": (0.8, 0.05, 0.05), "blue": (0.05, 0.05, 0.8), "grey": (0.2, 0.2, 0.2)}.items()}
    name, dE = cad_materials.nearest(lab["blue"], lab)
    assert name == "blue" and dE < SAME_DE
    assert cad_materials.nearest(cad_materials.linear_rgb_to_Lab((0.9, 0.1, 0.0)), lab)[0] == "red"
    with pytest.raises(ValueError, match="no library material"):
        cad_materials.nearest(lab["red"], {})


def test_assembly_parts_get_the_nearest_library_colour(library):
    scene = cad.load(DATA / "cad" / "as1-oc-214-mat.stp")
    choices = {c.part: c for c in cad_materials.first_choices(scene.parts, library)}
    assert set(choices) == {p.name for p in scene.parts}  # every part has a colour
    nut, bolt = choices["nut_1"], choices["l-bracket-assembly_1/nut-bolt-assembly_1/bolt_1"]
    assert nut.rule == "colour" and nut.cad_hex == "#ff0000" and nut.material.startswith("red-satin")
    assert bolt.cad_hex == "#0000ff" and bolt.material == "glossy-plastic" and bolt.cad_name == "STEEL"
    assert nut.line() == f"part nut_1: CAD colour #ff0000 → '{nut.material}' (ΔE {nut.delta_e:.1f})"
    # the chosen one is the nearest of all the library's patches
    lab = cad_materials.patch_Lab({n: library.swatch(n, cad_materials.MATCH_SPEC).patch_XYZ
                                   for n in library.names()})
    target = cad_materials.linear_rgb_to_Lab(scene.parts[0].color)
    best = min(float(spectral.colorimetry.delta_E00(target, v)) for v in lab.values())
    assert choices[scene.parts[0].name].delta_e == pytest.approx(best)


def test_cad_material_name_wins_over_colour(library):
    scene = cad.load(DATA / "cad" / "red_cube_blue_cylinder.step")
    parts = [dataclasses.replace(scene.parts[0], material="Matte_Paint"), scene.parts[1]]
    named, coloured = cad_materials.first_choices(parts, library)
    assert named.rule == "name" and named.material == "matte-paint"
    assert named.line() == f"part {parts[0].name}: CAD material 'Matte_Paint' → 'matte-paint'"
    assert coloured.rule == "colour" and coloured.delta_e is not None
    blue = next(c for c in cad_materials.first_choices(scene.parts, library) if c.part == "blue_cylinder")
    assert blue.material == "glossy-plastic" and blue.delta_e < 10.0  # a blue plastic for a blue part
    assert cad_materials.material_map([named, coloured]) == {named.part: named.material,
                                                             coloured.part: coloured.material}


def test_parts_without_colour_or_name_keep_the_render_material(library):
    scene = cad.load(DATA / "cad" / "red_cube_blue_cylinder.step")
    bare = [dataclasses.replace(p, color=None, material=None) for p in scene.parts]
    assert cad_materials.first_choices(bare, library) == []
