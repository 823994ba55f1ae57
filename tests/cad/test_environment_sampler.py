"""cad.EnvironmentLight: the lat-long importance sampler, its conventions and its checks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

import cad
from cad import environment
from cad.environment import EnvironmentLight, latlong_directions, pixel_solid_angles

#: QMC integral of a smooth-ish map after this many samples, and its relative tolerance
N_SAMPLES, INTEGRAL_RTOL = 4096, 0.01
#: χ² samples and the p-value below which the sampler's pixel frequencies are refused
CHI2_SAMPLES, CHI2_P_MIN = 20000, 0.01


def _hemisphere(h=32, k=3) -> np.ndarray:
    e = np.zeros((h, 2 * h, k), np.float32)
    e[: h // 2] = 1.0  # θ < 90°: the upper hemisphere
    return e


def _irradiance(env, normal, n=N_SAMPLES) -> np.ndarray:
    """(K,) mean over samples of intensity · max(0, n · ω): the irradiance on a surface."""
    omega, E = env.directions(n)
    return (E * np.maximum(omega @ np.asarray(normal, float), 0.0)[:, None]).mean(axis=0)


def test_pixel_solid_angles_cover_the_sphere():
    om = pixel_solid_angles(16, 32)
    assert om.sum() * 32 == pytest.approx(4 * np.pi)
    assert np.all(om > 0) and om[0] < om[7]  # the pole rows are small


def test_upper_hemisphere_of_radiance_one_gives_pi_on_an_upward_surface():
    env = EnvironmentLight(_hemisphere())
    np.testing.assert_allclose(env.integrals(), 2 * np.pi, rtol=1e-12)
    np.testing.assert_allclose(_irradiance(env, (0, 0, 1)), np.pi, rtol=INTEGRAL_RTOL)
    np.testing.assert_allclose(_irradiance(env, (0, 0, -1)), 0.0, atol=1e-12)
    # a vertical surface sees half the hemisphere's projected solid angle: π / 2
    np.testing.assert_allclose(_irradiance(env, (1, 0, 0)), np.pi / 2, rtol=INTEGRAL_RTOL)
    omega, _ = env.directions(N_SAMPLES)
    assert omega[:, 2].min() > 0  # no sample where the map is black


def test_components_get_their_share_of_one_direction():
    e = _hemisphere()
    e[..., 1] *= 0.5
    e[..., 2] = 0.0
    env = EnvironmentLight(e, scale=2.0)
    np.testing.assert_allclose(_irradiance(env, (0, 0, 1)), [2 * np.pi, np.pi, 0.0],
                               rtol=INTEGRAL_RTOL, atol=1e-12)
    lights = env.samples(2, start=5)
    assert [li.group for li in lights] == ["env:R", "env:G", "env:B"] * 2
    assert lights[0].direction == lights[1].direction == lights[2].direction
    assert all(isinstance(li, cad.DirectionalLight) for li in lights)


def test_sampler_frequencies_follow_radiance_times_solid_angle():
    """χ² of the sampled pixels against p_ij = e_ij Ω_ij / Σ e Ω."""
    rng = np.random.default_rng(7)
    h = 8
    e = rng.uniform(0.0, 1.0, (h, 2 * h)).astype(np.float32) ** 3
    e[2, 3] = 0.0
    env = EnvironmentLight(e)
    omega, _ = env.directions(CHI2_SAMPLES)
    theta = np.arccos(np.clip(omega[:, 2], -1, 1))
    u = ((np.pi - np.arctan2(omega[:, 1], omega[:, 0])) / (2 * np.pi)) % 1.0
    rows = np.minimum((theta / np.pi * h).astype(int), h - 1)
    cols = np.minimum((u * 2 * h).astype(int), 2 * h - 1)
    counts = np.bincount(rows * 2 * h + cols, minlength=2 * h * h)
    p = (e * pixel_solid_angles(h, 2 * h)[:, None]).ravel()
    p /= p.sum()
    assert counts[2 * 2 * h + 3] == 0
    keep = p > 0
    _, pvalue = stats.chisquare(counts[keep], p[keep] * counts.sum())
    assert pvalue > CHI2_P_MIN


def test_centre_column_looks_along_x_and_rotation_turns_it():
    h = 16
    e = np.zeros((h, 2 * h), np.float32)
    e[h // 2 - 1, h] = 1.0  # just above the horizon, the column right of the centre line
    expected = latlong_directions(h, 2 * h)[h // 2 - 1, h]
    omega, _ = EnvironmentLight(e).directions(64)
    assert expected[0] > 0.95 and expected[1] < 0  # centre looks along +x, right is −y
    assert np.degrees(np.arccos(np.clip(omega @ expected, -1, 1))).max() < 12.0
    turned, _ = EnvironmentLight(e, rotation_deg=90.0).directions(64)
    rot = latlong_directions(h, 2 * h, rotation_deg=90.0)[h // 2 - 1, h]
    assert rot[1] > 0.95  # +x turns to +y
    assert np.degrees(np.arccos(np.clip(turned @ rot, -1, 1))).max() < 12.0


def test_samples_are_deterministic_and_lights_hash_by_content():
    e = _hemisphere()
    a, b = EnvironmentLight(e), EnvironmentLight(e.copy())
    assert a == b and hash(a) == hash(b) and a.digest == b.digest
    assert a.samples(3, start=7) == b.samples(3, start=7)
    # sample i is the same whatever the split (intensity is per count: e / pdf / count)
    assert [li.direction for li in a.samples(5)[6:9]] == [li.direction for li in a.samples(1, start=2)]
    assert a.samples(5)[6].intensity * 5 == pytest.approx(a.samples(1, start=2)[0].intensity)
    e2 = e.copy()
    e2[0, 0, 0] = 2.0
    assert EnvironmentLight(e2) != a and EnvironmentLight(e, rotation_deg=1.0) != a
    assert not a.radiance.flags.writeable


def test_a_black_map_gives_lights_of_intensity_zero():
    lights = EnvironmentLight(np.zeros((4, 8, 3), np.float32)).samples(2)
    assert len(lights) == 6 and all(li.intensity == 0 for li in lights)


def test_one_component_map_and_its_names():
    env = EnvironmentLight(np.ones((4, 8), np.float32), prefix="sky", components=("Y",))
    assert env.groups == ("sky:Y",)
    assert EnvironmentLight(np.ones((4, 8, 2), np.float32)).groups == ("env:0", "env:1")


@pytest.mark.parametrize("bad, match", [
    (np.ones((4, 4, 3)), "width = 2"),
    (np.ones((4, 8, 3)) * np.nan, "non-finite"),
    (-np.ones((4, 8, 3)), "negative"),
    (np.ones((2, 4, 8, 3)), "shape"),
])
def test_bad_maps_are_refused(bad, match):
    with pytest.raises(ValueError, match=match):
        EnvironmentLight(bad)


def test_too_large_maps_are_refused(monkeypatch):
    monkeypatch.setattr(environment, "MAX_PIXELS", 31)
    with pytest.raises(ValueError, match="more than 31"):
        EnvironmentLight(np.ones((4, 8, 3)))


def test_bad_parameters_are_refused():
    e = np.ones((4, 8, 3))
    with pytest.raises(ValueError, match="rotation_deg"):
        EnvironmentLight(e, rotation_deg=float("inf"))
    with pytest.raises(ValueError, match="intensity"):
        EnvironmentLight(e, scale=-1.0)
    with pytest.raises(ValueError, match="components"):
        EnvironmentLight(e, components=("R", "R", "B"))
