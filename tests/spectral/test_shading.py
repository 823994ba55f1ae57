"""Shading of band images from G-buffer arrays, and relighting without re-shading."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from spectral.brdf.analytic import Lambertian
from spectral.brdf.materials import AnalyticMaterial, GreyMaterial, PhongMaterial
from spectral.core.errors import SpectralError
from spectral.core.wavelengths import WAVELENGTHS
from spectral.render import kernels
from spectral.render.relight import relight, relight_matrix
from spectral.render.shading import shade

RTOL = 1e-5
M = WAVELENGTHS.size
IDENTITY_BANDS = SimpleNamespace(H=np.eye(M), wavelengths=WAVELENGTHS)


class Counting:
    """Wraps a material and counts evaluate() calls and samples."""

    def __init__(self, inner):
        self.inner, self.calls, self.samples = inner, 0, 0

    @property
    def n_bands(self):
        return self.inner.n_bands

    def evaluate(self, *angles):
        self.calls += 1
        self.samples += np.size(angles[0])
        return self.inner.evaluate(*angles)


def gbuffer(theta_deg, H=4, W=5, L=1, hit=None, part=0):
    """A flat plane seen head-on, lit by L directional lights at theta_deg (list, one per light)."""
    theta = np.deg2rad(np.asarray(theta_deg, float)).reshape(L, 1, 1)
    hit = np.ones((H, W), bool) if hit is None else hit
    return dict(
        theta_i=np.broadcast_to(theta, (L, H, W)).astype(np.float32),
        phi_i=np.full((L, H, W), 0.3, np.float32),
        theta_o=np.zeros((H, W), np.float32),
        phi_o=np.zeros((H, W), np.float32),
        visibility=np.ones((L, H, W), np.float32),
        light_scale=np.ones((L, H, W), np.float32),
        part_id=np.where(hit, part, -1).astype(np.int32),
        hit=hit,
    )


@pytest.mark.parametrize("theta", [0.0, 30.0, 60.0, 85.0])
def test_lambertian_white_plane_gives_Y_100_cos_theta(theta):
    mat = AnalyticMaterial(Lambertian(1.0), IDENTITY_BANDS)
    bands = shade(**gbuffer([theta]), materials=[mat], light_groups=("D65",))
    S = 0.5 + WAVELENGTHS / 780.0
    XYZ = relight(bands, {"D65": relight_matrix(np.eye(M), S, WAVELENGTHS)})
    np.testing.assert_allclose(XYZ[..., 1], 100.0 * np.cos(np.deg2rad(theta)), rtol=RTOL, atol=1e-4)


def test_background_stays_zero_and_only_hit_lit_pixels_are_evaluated():
    hit = np.zeros((6, 7), bool)
    hit[1:4, 2:6] = True
    g = gbuffer([20.0], H=6, W=7, hit=hit)
    g["visibility"][0, 1, 2] = 0.0  # one shadowed pixel
    mat = Counting(GreyMaterial(np.ones(3)))
    out = shade(**g, materials=[mat], light_groups=("a",))["a"]
    assert out.shape == (6, 7, 3) and out.dtype == np.float32
    assert np.all(out[~hit] == 0) and np.all(out[1, 2] == 0)
    assert mat.calls == 1 and mat.samples == hit.sum() - 1
    assert np.all(out[hit & (g["visibility"][0] > 0)] > 0)


def test_groups_separate_and_sum_within_a_group():
    g = gbuffer([0.0, 60.0, 0.0], L=3)
    g["light_scale"][2] = 2.0
    mat = GreyMaterial(np.ones(2), albedo=1.0)
    out = shade(**g, materials=[mat], light_groups=("A", "D65", "A"))
    assert set(out) == {"A", "D65"}
    np.testing.assert_allclose(out["A"], 3.0, rtol=RTOL)  # 1·cos0 + 2·cos0
    np.testing.assert_allclose(out["D65"], 0.5, rtol=RTOL)  # cos 60°


def test_fractional_visibility_weights_the_light():
    g = gbuffer([0.0])
    g["visibility"][:] = 0.25
    out = shade(**g, materials=[GreyMaterial(np.ones(2), 1.0)], light_groups=("a",))["a"]
    np.testing.assert_allclose(out, 0.25, rtol=RTOL)


def test_each_part_gets_its_material_and_missing_parts_default_grey():
    g = gbuffer([0.0], H=2, W=4)
    g["part_id"][:, 2:] = 1
    g["part_id"][1, 3] = 7  # no material for part 7 -> default grey
    H = np.eye(M)[:4]
    red = AnalyticMaterial(Lambertian(0.8), SimpleNamespace(H=H, wavelengths=WAVELENGTHS))
    white = PhongMaterial(np.full(4, 1.0), np.zeros(4))
    out = shade(**g, materials={0: red, 1: white}, light_groups=("a",))["a"]
    np.testing.assert_allclose(out[0, 0], 0.8 / np.pi, rtol=RTOL)
    np.testing.assert_allclose(out[0, 2], 1.0, rtol=RTOL)
    np.testing.assert_allclose(out[1, 3], 0.5 / np.pi, rtol=RTOL)  # 50 % grey through H


def test_relighting_does_not_evaluate_materials():
    mat = Counting(AnalyticMaterial(Lambertian(0.5), IDENTITY_BANDS))
    bands = shade(**gbuffer([10.0]), materials=[mat], light_groups=("l",))
    calls = mat.calls
    frames = [
        relight(bands, {"l": relight_matrix(np.eye(M), S)})
        for S in (np.ones(M), WAVELENGTHS / 500.0, np.exp(-WAVELENGTHS / 300.0))
    ]
    assert mat.calls == calls == 1
    assert not np.allclose(frames[1], frames[2])


def test_on_evaluate_callback_and_counters():
    seen = []
    mat = PhongMaterial(np.ones(2), np.ones(2), 5)
    shade(
        **gbuffer([0.0, 30.0], L=2),
        materials=[mat],
        light_groups=("a", "b"),
        on_evaluate=lambda part, m, n: seen.append((part, n)),
    )
    assert seen == [(0, 40)] and mat.n_evaluations == 1 and mat.n_samples == 40


def test_nothing_hit_gives_zero_images():
    g = gbuffer([0.0], hit=np.zeros((4, 5), bool))
    out = shade(**g, materials=[GreyMaterial(np.ones(3))], light_groups=("a",))
    assert out["a"].shape == (4, 5, 3) and not out["a"].any()


@pytest.mark.parametrize("bad", ["theta_i", "theta_o", "part_id"])
def test_bad_shapes(bad):
    g = gbuffer([0.0])
    g[bad] = g[bad][..., :-1]
    with pytest.raises(SpectralError):
        shade(**g, materials=[GreyMaterial(np.ones(3))], light_groups=("a",))


def test_default_grey_needs_a_band_model():
    with pytest.raises(SpectralError, match="default"):
        shade(
            **gbuffer([0.0]),
            materials=[None, PhongMaterial(np.ones(2), np.ones(2))],
            light_groups=("a",),
        )


#: Y error of a white through the default 16-band camera and a Wiener G (estimation error)
WIENER_WHITE_RTOL = 0.01


@pytest.mark.parametrize("theta", [0.0, 45.0, 75.0])
def test_white_plane_through_the_default_camera(theta):
    import spectral

    bands = spectral.BandModel.default()
    G = spectral.wiener_matrix(bands.H, prior="ohta", noise=1e-4)
    mat = AnalyticMaterial(Lambertian(1.0), bands)
    out = shade(**gbuffer([theta]), materials=[mat], light_groups=("A",))
    M = relight_matrix(G, spectral.illuminant("A", bands.wavelengths), bands.wavelengths)
    Y = relight(out, {"A": M})[..., 1]
    np.testing.assert_allclose(Y, 100 * np.cos(np.deg2rad(theta)), rtol=WIENER_WHITE_RTOL)


@pytest.mark.skipif(not kernels.AVAILABLE, reason="numba not installed")
def test_compiled_scatter_matches_the_numpy_path_bit_for_bit(monkeypatch):
    # three lights in two groups, two parts (one float64 material), random shadows and scales
    rng = np.random.default_rng(7)
    g = gbuffer([10.0, 40.0, 70.0], H=9, W=11, L=3)
    g["part_id"][:, 5:] = 1
    g["visibility"][:] = rng.random(g["visibility"].shape) > 0.3
    g["light_scale"][:] = rng.uniform(0.1, 3.0, g["light_scale"].shape)
    mats = {0: PhongMaterial(np.linspace(0.2, 1.0, 5), np.full(5, 0.3), 8),
            1: AnalyticMaterial(Lambertian(0.7), SimpleNamespace(H=np.eye(M)[:5],
                                                                 wavelengths=WAVELENGTHS))}
    monkeypatch.setattr(kernels, "MIN_BLOCK", 8)  # scatter split over threads
    monkeypatch.setattr(kernels.os, "cpu_count", lambda: 4)
    fast = shade(**g, materials=mats, light_groups=("A", "B", "A"))
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    ref = shade(**g, materials=mats, light_groups=("A", "B", "A"))
    for group in ("A", "B"):
        assert fast[group].dtype == ref[group].dtype == np.float32
        np.testing.assert_array_equal(fast[group], ref[group])


@pytest.mark.parametrize("compiled", [True, False])
def test_shading_in_pixel_blocks_matches_one_block_bit_for_bit(monkeypatch, compiled):
    # a measured table (grazing rows in some blocks only), three lights in two groups,
    # random shadows: every block size gives the images of one whole-part evaluation
    import spectral

    if compiled and not kernels.AVAILABLE:
        pytest.skip("numba not installed")
    monkeypatch.setattr(kernels, "AVAILABLE", compiled and kernels.AVAILABLE)
    rng = np.random.default_rng(11)
    g = gbuffer([10.0, 40.0, 70.0], H=9, W=11, L=3)
    g["part_id"][:, 6:] = 1
    g["theta_i"][:] = rng.uniform(0.0, np.deg2rad(89.0), g["theta_i"].shape)
    g["phi_i"][:] = rng.uniform(-np.pi, np.pi, g["phi_i"].shape)
    g["theta_o"][:] = rng.uniform(0.0, np.deg2rad(80.0), g["theta_o"].shape)
    g["visibility"][:] = rng.random(g["visibility"].shape) > 0.3
    g["light_scale"][:] = rng.uniform(0.1, 3.0, g["light_scale"].shape)
    satin = spectral.load_material("red-satin")
    mats = {0: satin, 1: GreyMaterial.from_H(satin.H)}
    whole = shade(**g, materials=mats, light_groups=("A", "B", "A"), chunk=1 << 30)
    for chunk in (1, 3, 7, 64):
        seen: list[int] = []
        out = shade(**g, materials=mats, light_groups=("A", "B", "A"), chunk=chunk,
                    on_evaluate=lambda part, m, n, seen=seen: seen.append(n))
        assert max(seen) <= max(chunk, 3) and sum(seen) == int((g["visibility"] > 0).sum())
        for group in ("A", "B"):
            assert out[group].tobytes() == whole[group].tobytes()
