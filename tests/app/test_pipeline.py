"""The Qt-free pipeline: what re-runs when, per-part materials, probe, settings round trip."""

import numpy as np
import pytest

from app.core.pipeline import Pipeline
from app.core.settings import RenderSettings
from spectral import colorimetry

PROBE_RTOL = 1e-4  # probe recomputes in float64, the frame is float32


def test_render_shows_the_part(pipeline):
    frame = pipeline.render()
    h, w = frame.hit.shape
    assert frame.srgb.shape == (h, w, 3) and frame.srgb.dtype == np.uint8
    assert 0.1 < frame.hit.mean() < 0.9
    assert frame.srgb[frame.hit].std() > 5  # shading, not one flat colour
    assert np.all(frame.srgb[~frame.hit] == 0)
    assert {"raycast", "shade", "relight", "display"} <= set(frame.timings)


def test_illuminant_change_relights_without_ray_casting_or_lookup(pipeline):
    f1 = pipeline.render()
    before = dict(pipeline.counters)
    pipeline.set_illuminant("A")
    f2 = pipeline.render()
    assert pipeline.counters["raycast"] == before["raycast"]
    assert pipeline.counters["shade"] == before["shade"]
    assert pipeline.counters["relight"] == before["relight"] + 1
    assert "raycast" not in f2.timings and "shade" not in f2.timings
    # A is warmer than D65: x chromaticity of the lit part rises
    xy = lambda X: X[..., 0].sum() / X.sum()  # noqa: E731
    assert xy(f2.XYZ[f2.hit]) > xy(f1.XYZ[f1.hit]) + 0.02


def test_prior_change_relights_only(pipeline):
    pipeline.render()
    before = dict(pipeline.counters)
    pipeline.set_prior("markov:0.98")
    pipeline.render()
    assert pipeline.counters["raycast"] == before["raycast"]
    assert pipeline.counters["shade"] == before["shade"]


def test_material_of_one_part_changes_only_that_part(pipeline):
    f1 = pipeline.render()
    pipeline.set_material("metal", part="button")
    f2 = pipeline.render()
    gb = pipeline.gbuffer()
    button = gb.part_names.index("button")
    on = gb.part_id == button
    changed = np.any(f1.srgb != f2.srgb, axis=-1)
    assert on.any() and changed[on].mean() > 0.5
    assert not changed[~on].any()


def test_unknown_part_or_material_is_a_clear_error(pipeline):
    with pytest.raises(ValueError, match="no part named"):
        pipeline.set_material("metal", part="nope")
    with pytest.raises(ValueError):
        pipeline.set_material("no-such-material")


def test_probe_matches_frame(pipeline):
    frame = pipeline.render()
    ys, xs = np.nonzero(frame.hit)
    y, x = ys[len(ys) // 2], xs[len(xs) // 2]
    probe = pipeline.probe(int(x), int(y))
    assert probe["hit"] and probe["part"] in pipeline.scene.part_names
    np.testing.assert_allclose(probe["XYZ"], frame.XYZ[y, x], rtol=PROBE_RTOL, atol=1e-4)
    XYZ_from_spectrum = colorimetry.spectra_to_XYZ(probe["spectrum"], probe["wavelengths"])
    np.testing.assert_allclose(XYZ_from_spectrum, probe["XYZ"], rtol=1e-6)


def test_settings_round_trip_reproduces_the_image(pipeline, tmp_path):
    pipeline.set_illuminant("FL11")
    pipeline.set_material("matte-paint", part="grip")
    f1 = pipeline.render()
    path = tmp_path / "view.json"
    pipeline.save_settings(path)
    again = Pipeline.from_settings(RenderSettings.from_json(path))
    np.testing.assert_array_equal(again.render().srgb, f1.srgb)


def test_hidden_part_disappears(pipeline):
    f1 = pipeline.render()
    pipeline.set_part_visible("body", False)
    f2 = pipeline.render()
    assert f2.hit.sum() < f1.hit.sum()
    assert "body" not in {pipeline.gbuffer().part_names[i] for i in np.unique(
        pipeline.gbuffer().part_id[f2.hit])}


def test_orbit_at_fixed_distance_does_not_retessellate(pipeline):
    import cad

    pipeline.render()
    n = pipeline.counters["tessellate"]
    cam = pipeline.camera()
    eye = np.asarray(cam.eye) - np.asarray(cam.target)
    c, s = np.cos(0.3), np.sin(0.3)
    rotated = np.array([c * eye[0] - s * eye[1], s * eye[0] + c * eye[1], eye[2]]) + cam.target
    pipeline.set_camera(cad.Camera(eye=tuple(rotated), target=cam.target, up=cam.up,
                                   fov_deg=cam.fov_deg, width=cam.width, height=cam.height))
    pipeline.render()
    assert pipeline.counters["tessellate"] == n
    assert pipeline.counters["raycast"] == 2
