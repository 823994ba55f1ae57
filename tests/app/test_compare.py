"""Compare mode, Qt-free: the ΔE00 map against independent renders, statistics, sides, export."""

import csv
import io
import json

import colour
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import spectral
from app.core import compare, compare_export
from app.core.frame import Frame
from app.core.pipeline import Pipeline
from app.core.settings import RenderSettings, SettingsError
from spectral import colorimetry
from tests.conftest import SMALL

#: the map is computed in float64 from the same float32 XYZ as the independent reference
DE_ATOL = 1e-4


@pytest.fixture(scope="module")
def base(demo_path):
    return RenderSettings(part=demo_path, width=SMALL[0], height=SMALL[1], material="red-satin",
                          illuminant="D65")


@pytest.fixture(scope="module")
def view_pipe(base):
    pipe = Pipeline.from_settings(base)
    pipe.render()
    return pipe


def reference_map(s_a, s_b, white_of):
    """ΔE00 of two independent renders, straight through colour-science."""
    frames = [Pipeline.from_settings(s).render() for s in (s_a, s_b)]
    white = white_of(s_a)
    xy = colour.XYZ_to_xy(white / 100.0)
    labs = [colour.XYZ_to_Lab(f.XYZ.astype(float) / white[1], xy) for f in frames]
    de = colour.delta_E(labs[0], labs[1], method="CIE 2000")
    mask = frames[0].hit & frames[1].hit
    return np.where(mask, de, np.nan), mask


def scene_white(s):
    S = spectral.illuminant(s.illuminant, spectral.WAVELENGTHS)
    return colorimetry.illuminant_white_XYZ(S, spectral.WAVELENGTHS) * s.exposure


@pytest.mark.parametrize("overrides", [{"illuminant": "A"}, {"material": "metal"},
                                       {"material_map": {"grip": "glossy-plastic"}}])
def test_map_equals_delta_E_of_two_independent_renders(view_pipe, base, overrides):
    s_a, s_b = compare.Sides(b=overrides).settings(base)
    cmp = compare.render_sides(view_pipe, s_a, s_b)
    ref, mask = reference_map(s_a, s_b, scene_white)
    assert cmp.basis == "scene"
    np.testing.assert_array_equal(cmp.mask, mask)
    np.testing.assert_allclose(cmp.delta_E[mask], ref[mask], atol=DE_ATOL)
    assert np.isnan(cmp.delta_E[~mask]).all()
    assert cmp.stats["max"] > 1.0  # the override is visible: the test compares real differences


def test_display_override_compares_what_the_monitor_shows(view_pipe, base):
    s_a, s_b = compare.Sides(b={"display": "P3"}).settings(base)
    cmp = compare.render_sides(view_pipe, s_a, s_b)
    assert cmp.basis == "shown"
    frames = [Pipeline.from_settings(s).render() for s in (s_a, s_b)]
    XYZ = [colour.sRGB_to_XYZ(f.srgb / 255.0) * 100.0 for f in frames]
    white = colour.sRGB_to_XYZ(np.ones(3)) * 100.0
    xy = colour.XYZ_to_xy(white / 100.0)
    ref = colour.delta_E(*(colour.XYZ_to_Lab(X / white[1], xy) for X in XYZ), method="CIE 2000")
    np.testing.assert_allclose(cmp.delta_E[cmp.mask], ref[cmp.mask], atol=DE_ATOL)
    assert cmp.stats["mean"] > 0.5


def test_each_white_adapts_side_b_to_its_illuminant(view_pipe, base):
    s_a, s_b = compare.Sides(b={"illuminant": "A"}).settings(base)
    one = compare.render_sides(view_pipe, s_a, s_b, white="A")
    each = compare.render_sides(view_pipe, s_a, s_b, white="each")
    np.testing.assert_allclose(each.white_b, scene_white(s_b))
    assert each.stats["mean"] < one.stats["mean"]  # adapting to A's white removes most of the shift


def test_statistics_are_numpys_over_the_part(view_pipe, base):
    cmp = compare.render_sides(view_pipe, *compare.Sides(b={"illuminant": "FL2"}).settings(base))
    values = cmp.delta_E[cmp.mask].astype(float)
    assert cmp.stats["pixels"] == int(cmp.mask.sum()) == values.size > 0
    assert cmp.stats["mean"] == pytest.approx(np.nanmean(cmp.delta_E), rel=1e-6)
    assert cmp.stats["p95"] == pytest.approx(np.nanpercentile(cmp.delta_E, 95), rel=1e-6)
    assert cmp.stats["max"] == pytest.approx(np.nanmax(cmp.delta_E), rel=1e-6)


def test_statistics_of_no_pixel():
    assert compare.statistics(np.zeros((2, 2)), np.zeros((2, 2), bool)) == {
        "mean": None, "p95": None, "max": None, "pixels": 0}


def test_pixel_delta_E(view_pipe, base):
    cmp = compare.render_sides(view_pipe, *compare.Sides(b={"illuminant": "A"}).settings(base))
    y, x = np.argwhere(cmp.mask)[len(np.argwhere(cmp.mask)) // 2]
    assert compare.pixel_delta_E(cmp, ("A", x, y), ("B", x, y)) == pytest.approx(
        float(cmp.delta_E[y, x]), abs=DE_ATOL)
    y2, x2 = np.argwhere(cmp.mask)[0]
    one = compare.pixel_delta_E(cmp, ("A", x, y), ("A", x2, y2))
    lab = cmp.Lab_a
    assert one == pytest.approx(float(colour.delta_E(lab[y, x], lab[y2, x2], method="CIE 2000")))
    assert one == pytest.approx(compare.pixel_delta_E(cmp, ("A", x2, y2), ("A", x, y)))
    with pytest.raises(ValueError, match="outside"):
        compare.pixel_delta_E(cmp, ("A", SMALL[0], 0), ("B", 0, 0))


# ---------------------------------------------------------------------- sides
def test_side_settings_overrides(base):
    with_map = base.with_(material_map={"grip": "metal"}, group_illuminants={"key": "A"})
    s = compare.side_settings(with_map, {"material": "matte-paint"})
    assert s.material == "matte-paint" and s.material_map == {}
    s = compare.side_settings(with_map, {"material_map": {"spout": "metal"}})
    assert s.material_map == {"grip": "metal", "spout": "metal"}
    s = compare.side_settings(with_map, {"illuminant": "A"})
    assert str(s.illuminant) == "A" and s.group_illuminants == {}
    assert s.camera == base.camera and s.width == base.width and s.quality == base.quality
    assert compare.side_settings(base, {}) == base


def test_side_refuses_what_the_sides_share(base):
    with pytest.raises(SettingsError, match="width cannot differ"):
        compare.side_settings(base, {"width": 10})
    with pytest.raises(SettingsError):
        compare.side_settings(base, {"illuminant": "no-such-light"})


def test_swap_and_b_equals_a():
    sides = compare.Sides(a={"illuminant": "A"}).with_b(material="metal")
    assert sides.swapped() == compare.Sides(a={"material": "metal"}, b={"illuminant": "A"})
    assert sides.b_equals_a().b == {"illuminant": "A"}
    assert sides.with_b(material=None).b == {}
    assert sides.with_b_part_material("grip", "metal").b == {"material": "metal",
                                                              "material_map": {"grip": "metal"}}


# ---------------------------------------------------------------------- invariants
def synthetic_frame(XYZ: np.ndarray, hit: np.ndarray) -> Frame:
    index = np.flatnonzero(hit)
    return Frame(srgb=np.zeros(hit.shape + (3,), np.uint8), XYZ_hits=XYZ.reshape(-1, 3)[index],
                 index=index, bands={}, hit=hit)


images = hnp.arrays(np.float32, (4, 5, 3), elements=st.floats(0.0, 150.0, width=32))
masks = hnp.arrays(bool, (4, 5))


@settings(max_examples=40, deadline=None)
@given(images, images, masks, st.sampled_from(["D65", "A", "FL11"]))
def test_map_of_a_side_against_itself_is_zero_and_swapping_is_symmetric(X1, X2, hit, illuminant):
    s_a, s_b = RenderSettings(), RenderSettings(illuminant=illuminant)
    f1, f2 = synthetic_frame(X1, hit), synthetic_frame(X2, hit)
    same = compare.compare_frames(f1, f1, s_a, s_a)
    assert np.all(same.delta_E[hit] == 0) and (same.stats["max"] or 0.0) == 0
    ab = compare.compare_frames(f1, f2, s_a, s_b, white="each")
    ba = compare.compare_frames(f2, f1, s_b, s_a, white="each")
    np.testing.assert_allclose(ab.delta_E[hit], ba.delta_E[hit], atol=1e-9)
    assert ab.stats == ba.stats
    assert np.isnan(ab.delta_E[~hit]).all()


def test_sides_must_share_the_image_size():
    small, big = (synthetic_frame(np.zeros((h, w, 3)), np.ones((h, w), bool)) for h, w in ((2, 3), (3, 2)))
    with pytest.raises(ValueError, match="must share the view"):
        compare.compare_frames(small, big, RenderSettings(), RenderSettings())


# ---------------------------------------------------------------------- images and export
def test_false_colour_and_scale():
    de = np.array([[0.0, 0.5], [1.0, np.nan]], np.float32)
    rgb = compare_export.false_colour(de, 1.0)
    assert tuple(rgb[1, 1]) == compare_export.BACKGROUND_RGB
    assert rgb[0, 0].sum() < rgb[0, 1].sum() < rgb[1, 0].sum()  # inferno: brighter with ΔE
    assert compare_export.scale_max({"max": 3.2}) == 5.0
    assert compare_export.scale_max({"max": None}) == 1.0
    bar = compare_export.colour_bar(50, 4)
    assert bar.shape == (4, 50, 3) and bar[0, 0].sum() < bar[0, -1].sum()


def test_export_writes_every_file_whole(view_pipe, base, tmp_path):
    from spectral import images

    cmp = compare.render_sides(view_pipe, *compare.Sides(b={"illuminant": "A"}).settings(base))
    y, x = np.argwhere(cmp.mask)[0]
    probe = compare.pixel_probe(cmp, ("A", x, y), ("B", x, y))
    written = compare_export.export_comparison(cmp, tmp_path / "out" / "cmp.json", [probe])
    assert sorted(p.name for p in written) == sorted(
        ["cmp_dE.png", "cmp_dE.exr", "cmp_dE.npy", "cmp_A.png", "cmp_B.png", "cmp_stats.csv", "cmp.json"])
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(p.name for p in written)
    np.testing.assert_array_equal(np.load(tmp_path / "out" / "cmp_dE.npy"), cmp.delta_E)
    np.testing.assert_array_equal(images.read_png(tmp_path / "out" / "cmp_B.png"), cmp.frame_b.srgb)
    legend = images.read_png(tmp_path / "out" / "cmp_dE.png")
    h, w = cmp.delta_E.shape
    np.testing.assert_array_equal(legend[:h, :w], compare_export.false_colour(
        cmp.delta_E, compare_export.scale_max(cmp.stats)))
    rows = list(csv.DictReader(io.StringIO((tmp_path / "out" / "cmp_stats.csv").read_text())))
    assert len(rows) == 1 and rows[0]["illuminant_B"] == "A" and int(rows[0]["pixels"]) == cmp.stats["pixels"]
    for k in ("mean", "p95", "max"):
        assert float(rows[0][f"{k}_dE00"]) == pytest.approx(cmp.stats[k], rel=1e-5)
    doc = json.loads((tmp_path / "out" / "cmp.json").read_text())
    assert doc["statistics"] == cmp.stats
    assert doc["probes"] == [probe]
    assert probe["delta_E"] == pytest.approx(float(cmp.delta_E[y, x]), abs=DE_ATOL)
    assert RenderSettings.from_dict(doc["B"]) == cmp.settings_b
    import OpenEXR

    with OpenEXR.File(str(tmp_path / "out" / "cmp_dE.exr")) as f:
        dE = f.channels()["dE"].pixels
    np.testing.assert_array_equal(dE, cmp.delta_E)


def test_legend_keeps_the_map_pixel_for_pixel_and_draws_a_bar_under_it():
    de = np.linspace(0.0, 4.0, 30 * 40, dtype=np.float32).reshape(30, 40)
    de[0, 0] = np.nan
    img = compare_export.map_with_legend(de, 5.0)
    assert img.shape == (30 + compare_export.LEGEND_HEIGHT, compare_export.LEGEND_MIN_WIDTH, 3)
    np.testing.assert_array_equal(img[:30, :40], compare_export.false_colour(de, 5.0))
    strip = img[30:]
    lut = {tuple(c) for c in compare_export.colour_bar(256, 1)[0]}
    coloured = sum(tuple(px) in lut for px in strip.reshape(-1, 3))
    assert coloured > 0.5 * 0.88 * compare_export.LEGEND_MIN_WIDTH  # a bar row's worth of the map's colours
    assert (strip < 64).all(axis=-1).any()  # dark tick labels on the white strip


def test_stats_csv_of_no_pixel_leaves_the_figures_empty(base):
    f = synthetic_frame(np.zeros((2, 2, 3), np.float32), np.zeros((2, 2), bool))
    cmp = compare.compare_frames(f, f, base, base)
    row = list(csv.DictReader(io.StringIO(compare_export.stats_csv(cmp))))[0]
    assert (row["mean_dE00"], row["pixels"], row["basis"]) == ("", "0", "scene")


# ---------------------------------------------------------------------- the viewport's images
def test_split_image_and_what_each_view_shows(view_pipe, base):
    cmp = compare.render_sides(view_pipe, *compare.Sides(b={"illuminant": "A"}).settings(base))
    a, b = cmp.frame_a.srgb, cmp.frame_b.srgb
    img = compare_export.shown_image(cmp, "split", 0.25)
    col = round(0.25 * a.shape[1])
    np.testing.assert_array_equal(img[:, :col], a[:, :col])
    np.testing.assert_array_equal(img[:, col + 1:], b[:, col + 1:])
    assert (img[:, col] == compare_export.DIVIDER_RGB).all()
    np.testing.assert_array_equal(compare_export.shown_image(cmp, "split", 0.0), b)
    np.testing.assert_array_equal(compare_export.shown_image(cmp, "split", 1.0), a)
    np.testing.assert_array_equal(compare_export.shown_image(cmp, "B"), b)
    np.testing.assert_array_equal(compare_export.shown_image(cmp, "dE"), compare_export.false_colour(
        cmp.delta_E, compare_export.scale_max(cmp.stats)))
    with pytest.raises(ValueError, match="expected split"):
        compare_export.shown_image(cmp, "both")


# ---------------------------------------------------------------------- entering compare mode
def test_copied_side_reproduces_the_view(base):
    views = [base, base.with_(material_map={"grip": "metal"}, display="P3",
                        display_method="matrix-switching"),
             base.with_(group_illuminants={"key": "A"})]
    for s in views:
        copy = compare.copied_side(s)
        assert compare.side_settings(s, copy) == s
        if "illuminant" in copy:  # a later edit of the view leaves the copy as it was
            assert compare.side_settings(s.with_(illuminant="FL2"), copy).illuminant == s.illuminant
    assert "illuminant" not in compare.copied_side(views[2])  # the per-group illuminants stay the view's


def test_pixel_probe_reports_both_pixels_and_no_delta_E_on_background(view_pipe, base):
    cmp = compare.render_sides(view_pipe, *compare.Sides(b={"illuminant": "A"}).settings(base))
    y, x = np.argwhere(cmp.mask)[0]
    by, bx = np.argwhere(~cmp.mask)[0]
    probe = compare.pixel_probe(cmp, ("A", x, y), ("B", x, y))
    assert probe["first"]["hit"] and probe["second"]["Lab"] == pytest.approx(cmp.Lab_b[y, x].tolist())
    assert probe["delta_E"] == pytest.approx(float(cmp.delta_E[y, x]), abs=DE_ATOL)
    miss = compare.pixel_probe(cmp, ("A", x, y), ("B", bx, by))
    assert miss["delta_E"] is None and not miss["second"]["hit"]
    json.dumps(probe)  # JSON-ready: it goes into the export


def test_compare_job_refuses_a_view_with_nothing_rendered(base):
    with pytest.raises(RuntimeError, match="open a part first"):
        compare.compare_job(None, base, compare.Sides())


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 9), st.integers(1, 9), st.integers(0, 2**32 - 1))
def test_a_click_on_the_side_by_side_view_finds_the_pixel_it_shows(h, w, seed):
    rng = np.random.default_rng(seed)
    a, b = (rng.integers(0, 256, (h, w, 3), dtype=np.uint8) for _ in range(2))
    img = compare_export.side_by_side(a, b)
    assert img.shape == a.shape
    found = {"A": 0, "B": 0}
    for vy in range(h):
        for vx in range(w):
            picked = compare_export.picked_pixel("side", 0.5, (h, w), vx, vy)
            if picked is None:
                assert tuple(img[vy, vx]) == compare_export.BACKGROUND_RGB
                continue
            side, x, y = picked
            assert (side == "A") == (vx < w // 2)
            np.testing.assert_array_equal(img[vy, vx], (a if side == "A" else b)[y, x])
            found[side] += 1
    assert found["A"] == found["B"] == (h + 1) // 2 * (w // 2)  # every other pixel of each, at half size


def test_a_click_on_the_split_or_one_side_is_that_pixel():
    assert compare_export.picked_pixel("split", 0.5, (4, 10), 4, 2) == ("A", 4, 2)
    assert compare_export.picked_pixel("split", 0.5, (4, 10), 5, 2) == ("B", 5, 2)
    assert compare_export.picked_pixel("B", 0.5, (4, 10), 1, 3) == ("B", 1, 3)
    assert compare_export.picked_pixel("dE", 0.5, (4, 10), 1, 3) == (None, 1, 3)
