"""The environment case of the booth comparison: map conventions, orientation, the map itself.

No Mitsuba needed: Mitsuba's envmap convention is restated here from its source
(``src/emitters/envmap.cpp``: ``direction_to_uv`` u = atan2(x, −z) / 2π, v = acos(y) / π in
the emitter's local frame); the renders that confirm it are
``python -m bench.accuracy.booth_environment``.
"""

from __future__ import annotations

import numpy as np
import pytest

from bench.accuracy import booth_environment as be
from bench.accuracy import booth_scene
from cad.environment import latlong_directions, pixel_solid_angles
from spectral.io.environment_maps import read_environment

#: our pixel centres are exact, Mitsuba's nodes too: float rounding only
ANGLE_TOL = 1e-9


def _mitsuba_uv(d_world: np.ndarray) -> np.ndarray:
    """Mitsuba's (u, v) in [0, 1)² of world directions, through ENV_TO_WORLD's inverse."""
    local = d_world @ be.ENV_TO_WORLD[:3, :3]  # R^-1 = R^T: rows times R
    u = np.arctan2(local[:, 0], -local[:, 2]) / (2 * np.pi)
    return np.stack([u - np.floor(u), np.arccos(np.clip(local[:, 1], -1, 1)) / np.pi], axis=1)


def test_env_to_world_is_a_proper_rotation_with_y_up_onto_z_up():
    R = be.ENV_TO_WORLD[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=ANGLE_TOL)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0])


def test_every_direction_falls_in_the_same_column_in_both_conventions():
    """Our column j covers φ ∈ [π − 2π(j + 1)/W, π − 2πj/W]; Mitsuba's u ∈ [j/W, (j + 1)/W)."""
    rng = np.random.default_rng(3)
    d = rng.normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    w = 64
    phi = np.arctan2(d[:, 1], d[:, 0])
    ours = np.floor((np.pi - phi) / (2 * np.pi) * w).astype(int) % w
    theirs = np.floor(_mitsuba_uv(d)[:, 0] * w).astype(int)
    np.testing.assert_array_equal(ours, theirs)
    np.testing.assert_allclose(_mitsuba_uv(d)[:, 1], np.arccos(d[:, 2]) / np.pi, atol=ANGLE_TOL)


def test_mitsuba_nodes_share_our_column_azimuths_and_span_the_poles():
    h, w = 9, 16
    nodes, ours = be.mitsuba_directions(h, w), latlong_directions(8, w)
    np.testing.assert_allclose(np.linalg.norm(nodes, axis=-1), 1.0, atol=ANGLE_TOL)
    np.testing.assert_allclose(nodes[0, :, 2], 1.0, atol=ANGLE_TOL)
    np.testing.assert_allclose(nodes[-1, :, 2], -1.0, atol=ANGLE_TOL)
    az = np.arctan2(nodes[4, :, 1], nodes[4, :, 0])
    np.testing.assert_allclose(np.cos(az - np.arctan2(ours[3, :, 1], ours[3, :, 0])), 1.0, atol=ANGLE_TOL)
    uv = _mitsuba_uv(nodes[1:-1].reshape(-1, 3)).reshape(h - 2, w, 2)  # the nodes' own uv
    u, v = np.meshgrid((np.arange(w) + 0.5) / w, np.arange(1, h - 1) / (h - 1))
    np.testing.assert_allclose(uv[..., 0], u, atol=ANGLE_TOL)
    np.testing.assert_allclose(uv[..., 1], v, atol=ANGLE_TOL)


def test_sky_window_levels_and_soft_edges():
    az, el, _, _, radiance = be.WINDOW
    assert be.sky_window(be.unit(az, el)) == pytest.approx(radiance)
    assert be.sky_window(np.array([0.0, 0.0, 1.0])) == pytest.approx(be.SKY + be.SKY_RISE)
    assert be.sky_window(np.array([0.0, 0.0, -1.0])) == pytest.approx(be.GROUND)
    L = be.sky_window(latlong_directions(be.HEIGHT, 2 * be.HEIGHT))
    step = radiance / be.EDGE_DEG * (180.0 / be.HEIGHT)  # a smoothstep's slope is ≤ 1.5 / edge
    assert np.abs(np.diff(L, axis=0)).max() < 1.5 * step
    assert np.abs(np.diff(L, axis=1)).max() < 1.5 * step


def test_written_maps_are_grey_at_each_renderers_positions(tmp_path):
    light = be.EnvironmentLighting.write(tmp_path, height=16)
    ours = read_environment(light.ours_map)
    assert ours.shape == (16, 32, 3)
    np.testing.assert_array_equal(ours[..., 0], ours[..., 2])
    np.testing.assert_allclose(ours[..., 1], be.sky_window(latlong_directions(16, 32)), rtol=1e-6)
    (spec,) = light.ours(None)["lights"]
    assert spec.kind == "environment" and spec.groups == ("env:R", "env:G", "env:B")
    d = booth_scene.scene_dict("p.ply", (np.zeros(3), 1.0), _camera(),
                               {"environment": be.envmap_dict(light.mitsuba_map, 1.0)}, 4)
    assert d["environment"]["type"] == "envmap" and d["environment"]["to_world"] is be.ENV_TO_WORLD


def _camera():
    from types import SimpleNamespace

    return SimpleNamespace(fov_deg=30.0, eye=(1, 2, 3), target=(0, 0, 0), up=(0, 0, 1), width=8, height=6)


@pytest.mark.parametrize("az", be.CHECK_AZIMUTHS)
def test_bright_pixel_map_gives_unit_irradiance_near_its_direction(az):
    d = be.unit(az, be.CHECK_ELEVATION)
    L = be.bright_pixel_map(d)[..., 1]
    h = L.shape[0]
    (i, j), = np.argwhere(L > 0)
    assert L[i, j] * pixel_solid_angles(h, 2 * h)[i] == pytest.approx(1.0, rel=1e-6)
    centre = latlong_directions(h, 2 * h)[i, j]
    assert centre @ d > np.cos(np.radians(180.0 / h))  # within one pixel's size
