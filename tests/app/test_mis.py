"""Multiple importance sampling: the BRDF sampler's density, weights that sum to one, no bias."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cad
import spectral
from app.core import mis
from app.core.booths import rect_irradiance_factor
from app.core.pipeline import Pipeline
from app.core.settings import CameraSpec, LightSpec
from app.core.stages import floor_material
from spectral.io.environment_maps import write_exr_rgb
from spectral.render.brdf_sampling import BRDFSampler

#: uniforms per statistical check, and the relative tolerance they allow (seeded: no flakes)
N_SAMPLES, STAT_RTOL = 200_000, 0.02
#: passes of the pipeline checks and their tolerance against the exact irradiance
PASSES, IRRADIANCE_RTOL = 256, 0.01


@pytest.fixture(scope="module")
def satin():
    return BRDFSampler.of(spectral.load_material("red-satin"))


def _uniform_hemisphere(n, seed):
    u = np.random.default_rng(seed).random((n, 2))
    return np.arccos(u[:, 0]), 2 * np.pi * u[:, 1]


@pytest.mark.parametrize("theta_o_deg", [0.0, 30.0, 60.0, 85.0])
def test_sampler_density_integrates_to_one(satin, theta_o_deg):
    ti, pi = _uniform_hemisphere(N_SAMPLES, 1)
    to = np.full(N_SAMPLES, np.radians(theta_o_deg))
    integral = np.mean(satin.pdf(to, np.zeros_like(to), ti, pi)) * 2 * np.pi
    assert integral == pytest.approx(1.0, rel=STAT_RTOL)


def test_sampler_draws_its_own_density(satin):
    """E[g / pdf] over drawn directions equals ∫ g dω for a test function g (here 1 and cos θ)."""
    u = np.random.default_rng(2).random((N_SAMPLES, 2))
    to, po = np.full(N_SAMPLES, 0.7), np.full(N_SAMPLES, 1.3)
    ti, pi, pdf = satin.sample(to, po, u)
    assert np.all(pdf > 0) and np.all(ti < np.pi / 2)
    assert np.mean(1 / pdf) == pytest.approx(2 * np.pi, rel=STAT_RTOL)
    assert np.mean(np.cos(ti) / pdf) == pytest.approx(np.pi, rel=STAT_RTOL)
    np.testing.assert_array_equal(pdf, satin.pdf(to, po, ti, pi))


def test_compiled_sampler_matches_the_numpy_reference(satin):
    rng = np.random.default_rng(9)
    to, po, u = rng.random(5000) * 1.5, rng.random(5000) * 6.2, rng.random((5000, 2))
    for got, ref in zip(satin.sample(to, po, u), satin.sample_numpy(to, po, u), strict=True):
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9)


def test_environment_lookup_is_radiance_and_density_in_one():
    env = cad.EnvironmentLight(np.random.default_rng(8).random((8, 16, 3)).astype(np.float32), scale=2.0)
    omega, _ = env.directions(40)
    e, pdf = env.lookup(omega)
    np.testing.assert_array_equal(e, env.radiance_at(omega))
    np.testing.assert_array_equal(pdf, env.pdf(omega))


def test_sampler_follows_the_highlight():
    """A glossy material's samples gather about the mirror direction (Δφ = π, θi = θo)."""
    s = BRDFSampler.of(spectral.load_material("glossy-plastic"))
    u = np.random.default_rng(3).random((20_000, 2))
    to = np.full(len(u), np.radians(40.0))
    ti, pi, _ = s.sample(to, np.zeros_like(to), u)
    near = (np.abs(np.degrees(ti) - 40) < 15) & (np.abs(np.degrees(pi) - 180) < 30)
    solid_angle_share = (np.cos(np.radians(25)) - np.cos(np.radians(55))) * 60 / 360
    assert near.mean() > 3 * solid_angle_share


def test_black_material_falls_back_to_cosine_sampling():
    s = BRDFSampler.of(spectral.GreyMaterial(np.ones(3), 0.0))
    ti, pi = _uniform_hemisphere(1000, 4)
    np.testing.assert_allclose(s.pdf(np.zeros(1000), np.zeros(1000), ti, pi) * np.pi,
                               np.cos(ti), atol=0.05)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 1.55), st.floats(0.0, 6.28), st.floats(0.0, 0.999), st.floats(0.0, 0.999))
def test_sample_returns_a_direction_above_the_horizon_with_its_density(to, po, u0, u1):
    s = BRDFSampler.of(spectral.GreyMaterial(np.ones(3), 0.5), n_theta_o=4, n_theta=6, n_phi=8)
    ti, pi, pdf = s.sample(np.array([to]), np.array([po]), np.array([[u0, u1]]))
    assert 0 <= ti[0] < np.pi / 2 and 0 <= pi[0] < 2 * np.pi
    assert pdf[0] == s.pdf(to, po, ti, pi)[0] > 0


# ---------------------------------------------------------------------- the weights
@pytest.fixture(scope="module")
def plate(tmp_path_factory):
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.BRepTools import BRepTools

    path = tmp_path_factory.mktemp("mis") / "plate.brep"
    BRepTools.Write_s(BRepPrimAPI_MakeBox(100.0, 100.0, 2.0).Shape(), str(path))
    base = Pipeline.from_file(path, size=(9, 9))
    spectral.register_material("test-mis-white", floor_material(base.band_model(), 1.0))
    return path


def test_weights_of_a_light_sample_and_a_brdf_sample_in_one_direction_sum_to_one(plate):
    """Each technique's weight is computed by its own code path; at the same direction they add to 1.

    BRDF directions are drawn at the plate's pixels; a patch of a rect light is put exactly
    where each one meets the light, ray cast as a light sample, and weighted as one.
    """
    rect = cad.RectLight(center=(50.0, 50.0, 80.0), u=(0.0, 400.0, 0.0), v=(400.0, 0.0, 0.0))
    p = Pipeline.from_file(plate, size=(9, 9), material="test-mis-white")
    p.update(camera=CameraSpec(view="top"))
    gb = p.gbuffer()
    sampler = BRDFSampler.of(spectral.load_material("glossy-plastic"))
    samplers = [sampler] * len(gb.part_names)
    u = mis.pass_uniforms(gb.shape, 3)
    idx, _, _, p_b, omega = mis.brdf_directions(gb, samplers, u)
    origins = gb.position.reshape(-1, 3)[idx].astype(float)
    w_brdf = mis.brdf_weights([rect], origins, omega, np.full(len(idx), np.inf), p_b)["key"] * p_b
    checked = 0
    for k in np.flatnonzero(w_brdf > 0)[:10]:
        t, _ = rect.intersect(origins[k:k + 1], omega[k:k + 1])
        patch = cad.PointLight(position=tuple(origins[k] + t[0] * omega[k]), normal=rect.normal,
                               intensity=rect.radiance * rect.area_m2, group="key")
        gb_l = cad.raycast(p._tracer, p.camera(), [patch])
        gb_w = mis.reweighted(gb_l, [rect], [patch], samplers)
        pixel = np.unravel_index(idx[k], gb.shape)
        w_light = gb_w.light_scale[0][pixel] / gb_l.light_scale[0][pixel]
        assert w_light + w_brdf[k] == pytest.approx(1.0, rel=1e-5)
        checked += 1
    assert checked == 10


def test_environment_weights_sum_to_one():
    env = cad.EnvironmentLight(np.random.default_rng(5).random((8, 16, 3)).astype(np.float32) ** 3)
    omega, _ = env.directions(50)
    p_b = np.random.default_rng(6).random(50) * 2
    w_b = mis.brdf_weights([env], np.zeros((50, 3)), omega, np.full(50, np.inf), p_b)
    e = env.radiance_at(omega)
    for k, group in enumerate(env.groups):  # the weights are e_k / (p_b + p_l): divide out e_k
        lit = e[:, k] > 0
        w_brdf = w_b[group][lit] * p_b[lit] / e[lit, k]
        w_light = mis.balance(env.pdf(omega[lit]), p_b[lit])
        np.testing.assert_allclose(w_brdf + w_light, 1.0, rtol=1e-12)


# ---------------------------------------------------------------------- no bias, less noise
def _plate_Y(plate, light, sampling, passes=PASSES) -> float:
    p = Pipeline.from_file(plate, size=(9, 9), material="test-mis-white", spp=passes, sampling=sampling)
    p.update(lights=(light,), camera=CameraSpec(view="top"))
    p.render()  # the mean over the central pixels: each pixel's BRDF samples are its own
    return float(np.mean([p.probe(x, y)["XYZ"][1] for x in range(2, 7) for y in range(2, 7)]))


@pytest.mark.parametrize("side, height", [(400.0, 300.0), (1e6, 50.0)])
def test_mis_converges_to_the_exact_irradiance_of_a_rectangle(plate, side, height):
    """Including a light that fills the hemisphere, where light samples alone fail."""
    light = LightSpec("rect", (50.0, 50.0, 2.0 + height), 1.0, "key", u=(0.0, side, 0.0), v=(side, 0.0, 0.0))
    exact = 100 * rect_irradiance_factor(side, side, height)
    assert _plate_Y(plate, light, "mis") == pytest.approx(exact, rel=IRRADIANCE_RTOL)


def test_mis_converges_to_the_exact_irradiance_of_an_environment(plate, tmp_path):
    """A grey sky cap with a bright window: E = Σ L_ij ∫_pixel cos θ dω over the upper half."""
    sky = np.zeros((16, 32, 3), np.float32)
    sky[:4] = 0.3
    sky[3:5, 10:13] = 40.0
    path = write_exr_rgb(tmp_path / "sky.exr", sky)
    edges = np.minimum(np.linspace(0, np.pi, 17), np.pi / 2)
    cos_weight = (np.sin(edges[1:]) ** 2 - np.sin(edges[:-1]) ** 2) / 2 * (2 * np.pi / 32)
    exact = 100 * float((sky[..., 0] * cos_weight[:, None]).sum())
    got = _plate_Y(plate, LightSpec(kind="environment", file=str(path)), "mis")
    assert got == pytest.approx(exact, rel=IRRADIANCE_RTOL)


def test_sampling_is_a_shade_setting_not_a_ray_cast(plate):
    light = LightSpec("rect", (50.0, 50.0, 200.0), 1.0, "key", u=(0.0, 300.0, 0.0), v=(300.0, 0.0, 0.0))
    p = Pipeline.from_file(plate, size=(9, 9), material="test-mis-white", spp=1, sampling="mis")
    p.update(lights=(light,), camera=CameraSpec(view="top"))
    a = p.render().XYZ.copy()
    before = p.counters["raycast"]
    p.update(sampling="light")
    b = p.render().XYZ
    assert p.counters["raycast"] == before
    assert not np.array_equal(a, b)


def test_auto_uses_mis_for_a_wide_light_only(plate, tmp_path):
    p = Pipeline.from_file(plate, size=(9, 9), material="test-mis-white")
    wide = LightSpec("rect", (50.0, 50.0, 30.0), 1.0, "key", u=(0.0, 400.0, 0.0), v=(400.0, 0.0, 0.0))
    booth_like = LightSpec("rect", (50.0, 50.0, 250.0), 1.0, "key", u=(0.0, 300.0, 0.0), v=(300.0, 0.0, 0.0))
    env = LightSpec(kind="environment",
                    file=str(write_exr_rgb(tmp_path / "e.exr", np.ones((4, 8, 3), np.float32))))
    expected = {(wide,): True, (booth_like,): False, (env,): False, (LightSpec(),): False}
    for lights, want in expected.items():
        p.update(lights=lights)
        assert p.uses_mis() is want
        assert p.render().stats["sampling"] == ("mis" if want else "light")
    p.update(lights=(booth_like,), sampling="mis")
    assert p.uses_mis()
    p.update(lights=(wide,), sampling="light")
    assert not p.uses_mis()
