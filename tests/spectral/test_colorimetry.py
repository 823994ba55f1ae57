"""Colorimetry through colour-science: reference values, broadcasting, bad input."""

import colour
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spectral import colorimetry as C
from spectral.core.errors import SpectralError
from spectral.core.wavelengths import WAVELENGTHS, make_grid

XYZ_TOL = 1e-6


def _d65(wl=WAVELENGTHS):
    shape = colour.SpectralShape(wl[0], wl[-1], wl[1] - wl[0])
    return colour.SDS_ILLUMINANTS["D65"].copy().align(shape).values


@pytest.mark.parametrize("step", [1.0, 5.0, 10.0])
def test_reflectance_XYZ_matches_colour_integration(step):
    wl = make_grid(380, 780, step)
    shape = colour.SpectralShape(380, 780, step)
    patch = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["dark skin"].copy().align(shape)
    ours = C.reflectance_to_XYZ(patch.values, _d65(wl), wl)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape)
    ref = colour.sd_to_XYZ(patch, cmfs=cmfs, method="Integration",
                           illuminant=colour.SDS_ILLUMINANTS["D65"].copy().align(shape))
    np.testing.assert_allclose(ours, ref, rtol=1e-6)


def test_perfect_white_has_Y_100_under_any_illuminant():
    for name in ["A", "D65", "FL11", "FL2"]:
        sd = colour.SDS_ILLUMINANTS[name].copy().align(colour.SpectralShape(380, 780, 5))
        assert C.illuminant_white_XYZ(sd.values)[1] == pytest.approx(100.0, abs=XYZ_TOL)


def test_spectra_to_XYZ_broadcasts_over_leading_axes():
    rng = np.random.default_rng(0)
    v = rng.random((4, 5, WAVELENGTHS.size))
    out = C.spectra_to_XYZ(v)
    assert out.shape == (4, 5, 3)
    np.testing.assert_allclose(out[2, 3], C.spectra_to_XYZ(v[2, 3]))


def test_lab_of_white_is_100_0_0_and_delta_e_zero():
    white = C.illuminant_white_XYZ(_d65())
    np.testing.assert_allclose(C.XYZ_to_Lab(white, white), [100, 0, 0], atol=1e-9)
    assert C.delta_E00_XYZ(white, white, white) == pytest.approx(0.0)


def test_delta_E00_reference_pair_sharma_2005():
    # Sharma, Wu, Dalal (2005), Table 1, pair 1: ΔE00 = 2.0425
    d = C.delta_E00(np.array([50.0, 2.6772, -79.7751]), np.array([50.0, 0.0, -82.7485]))
    assert d == pytest.approx(2.0425, abs=1e-4)


def test_white_encodes_to_255_and_black_to_0():
    white = C.illuminant_white_XYZ(_d65())
    np.testing.assert_array_equal(C.XYZ_to_sRGB8(np.stack([white, 0 * white])), [[255] * 3, [0] * 3])


@given(st.lists(st.floats(-50, 150), min_size=3, max_size=3))
@settings(max_examples=200, deadline=None)
def test_gamut_policy_keeps_range_and_luminance_of_in_range_Y(xyz):
    XYZ = np.array(xyz)
    rgb, oog = C.XYZ_to_RGB_display(XYZ)
    assert np.all((rgb >= 0) & (rgb <= 1))
    M = C.XYZ_to_RGB_matrix("sRGB")
    raw = M @ (XYZ / 100)
    in_gamut = np.all((raw >= 0) & (raw <= 1))
    assert oog == (not in_gamut) or np.allclose(raw, np.clip(raw, 0, 1), atol=1e-9)
    if in_gamut:
        np.testing.assert_allclose(rgb, raw, atol=1e-12)


def test_desaturation_preserves_luminance_for_negative_components():
    XYZ = np.array([20.0, 30.0, 2.0])  # saturated yellow-green, outside sRGB
    rgb, oog = C.XYZ_to_RGB_display(XYZ)
    assert oog
    Y = colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ[1] @ rgb
    assert Y == pytest.approx(0.30, rel=1e-4)  # colour's two matrices agree to ~1e-5


def test_unknown_observer_and_space_raise():
    with pytest.raises(SpectralError, match="unknown observer"):
        C.cmfs(WAVELENGTHS, "CIE 1900")
    with pytest.raises(SpectralError, match="unknown RGB space"):
        C.XYZ_to_RGB_display(np.zeros(3), space="Adobe 1234")


def test_observers_differ_and_cover_grid():
    a, b = C.cmfs(WAVELENGTHS, "CIE 1931 2°"), C.cmfs(WAVELENGTHS, "CIE 1964 10°")
    assert a.shape == b.shape == (WAVELENGTHS.size, 3)
    assert not np.allclose(a, b)
