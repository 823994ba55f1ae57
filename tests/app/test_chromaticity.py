"""Chromaticities of the display panel (app/core/chromaticity.py), without Qt."""

from __future__ import annotations

import numpy as np
import pytest

import spectral
from app.core.chromaticity import (
    MONITOR_SPACES,
    PIXEL_SAMPLES,
    XYZ_to_xy,
    gamut_xy,
    pixel_xy,
    primaries_to_gamut_xy,
)

XY_TOL = 1e-12
#: sRGB primaries and D65 white, IEC 61966-2-1
SRGB_XY = np.array([[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]])
D65_XY = (0.3127, 0.3290)


def test_white_of_equal_energy_is_one_third():
    np.testing.assert_allclose(XYZ_to_xy([50.0, 50.0, 50.0]), [1 / 3, 1 / 3], atol=XY_TOL)


def test_xy_broadcasts_over_leading_axes_and_ignores_scale():
    XYZ = np.random.default_rng(1).uniform(0.1, 100, (4, 5, 3))
    xy = XYZ_to_xy(XYZ)
    assert xy.shape == (4, 5, 2)
    np.testing.assert_allclose(XYZ_to_xy(7 * XYZ), xy, atol=XY_TOL)
    np.testing.assert_allclose(xy[2, 3], XYZ_to_xy(XYZ[2, 3]), atol=XY_TOL)


def test_black_and_nan_have_no_chromaticity():
    assert np.isnan(XYZ_to_xy([0.0, 0.0, 0.0])).all()
    assert np.isnan(XYZ_to_xy([np.nan, 1.0, 1.0])).all()


def test_srgb_gamut_is_iec_61966():
    np.testing.assert_allclose(gamut_xy("sRGB"), SRGB_XY, atol=1e-4)
    assert set(MONITOR_SPACES) == {"srgb", "p3"}


def test_gamut_vertices_go_around_the_centroid():
    import colour

    XYZ = colour.xy_to_XYZ(SRGB_XY[[2, 0, 1]])  # any order in
    xy = primaries_to_gamut_xy(XYZ)
    angles = np.unwrap(np.arctan2(*(xy - xy.mean(axis=0)).T[::-1]))
    assert (np.diff(angles) > 0).all()
    np.testing.assert_allclose(sorted(map(tuple, xy)), sorted(map(tuple, SRGB_XY)), atol=1e-9)


@pytest.mark.parametrize("name", spectral.display_profile_names())
def test_every_profile_has_a_polygon_inside_the_diagram(name):
    xy = gamut_xy(name)
    assert xy.ndim == 2 and xy.shape[1] == 2 and len(xy) >= 3
    assert ((xy > -0.1) & (xy < 0.9)).all()


def test_pixel_sample_is_seeded_bounded_and_skips_black():
    rng = np.random.default_rng(0)
    XYZ = rng.uniform(1, 100, (40, 30, 3))
    hit = np.ones((40, 30), bool)
    XYZ[0] = 0.0  # a black row: no chromaticity
    hit[-1] = False
    xy = pixel_xy(XYZ, hit)
    assert xy.shape == (PIXEL_SAMPLES, 2) and np.isfinite(xy).all()
    np.testing.assert_array_equal(xy, pixel_xy(XYZ, hit))
    few = pixel_xy(XYZ, np.eye(40, 30, dtype=bool))
    assert len(few) == 29  # the diagonal, less the black pixel at (0, 0)
    np.testing.assert_allclose(few[0], XYZ_to_xy(XYZ[1, 1]), atol=XY_TOL)
    assert pixel_xy(XYZ, np.zeros_like(hit)).shape == (0, 2)


def test_d65_white_lies_inside_the_srgb_gamut():
    from matplotlib.path import Path

    assert Path(gamut_xy("srgb")).contains_point(D65_XY)
