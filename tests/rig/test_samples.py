"""Virtual samples: Lambert, wrapped analytic models, callables, tables, the white reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig.errors import RigError
from rig.sim.samples import (
    SAMPLES,
    CallableSample,
    LambertSample,
    TabulatedSample,
    VirtualSample,
    sample_from_spec,
    spectralon,
)
from rig.white_reference import spectralon_reflectance

WL = np.arange(400.0, 701.0, 50.0)
UP = np.array([0.0, 0.0, 1.0])
REL_TOL = 1e-12
#: linear interpolation of a table that is linear in its axes is exact up to rounding
TABLE_TOL = 1e-9


def direction(theta_deg, phi_deg):
    t, p = np.radians(theta_deg), np.radians(phi_deg)
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)


def test_lambert_is_rho_over_pi_above_the_horizon_only():
    s = LambertSample(0.6)
    wi = direction(np.array([0.0, 45.0, 100.0]), 0.0)
    f = s.brdf(wi, UP, WL)
    assert f.shape == (3, WL.size)
    np.testing.assert_allclose(f[:2], 0.6 / np.pi, rtol=REL_TOL)
    assert np.all(f[2] == 0.0)


def test_lambert_broadcasts_over_leading_axes():
    wi = direction(np.linspace(0, 80, 12).reshape(3, 4), 30.0)
    assert LambertSample(0.2).brdf(wi, UP, WL).shape == (3, 4, WL.size)


def test_lambert_from_measured_curve_interpolates():
    s = LambertSample((np.array([400.0, 700.0]), np.array([0.2, 0.8])))
    np.testing.assert_allclose(s.brdf(UP, UP, np.array([550.0])) * np.pi, [0.5], rtol=REL_TOL)


def test_spectralon_white_reference_is_near_one_in_the_visible():
    wl, r = spectralon_reflectance()
    assert wl[0] <= 380 and wl[-1] >= 780
    vis = spectralon().brdf(UP, UP, np.arange(380.0, 781.0, 5.0)) * np.pi
    assert np.all((vis > 0.95) & (vis <= 1.0))


def test_specs_build_samples():
    for name in SAMPLES:
        assert isinstance(sample_from_spec(name), VirtualSample)
    satin = sample_from_spec("red-satin").brdf(direction(30, 0), direction(30, 180), WL)
    assert satin[-1] > 3 * satin[0]  # red: more at 700 nm than at 400 nm
    np.testing.assert_allclose(sample_from_spec("lambert:0.3").brdf(UP, UP, WL), 0.3 / np.pi)


def test_lambert_spec_from_file(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("# nm, reflectance\n400,0.1\n700,0.4\n")
    f = sample_from_spec(f"lambert:{path}").brdf(UP, UP, np.array([400.0, 700.0]))
    np.testing.assert_allclose(f * np.pi, [0.1, 0.4], rtol=REL_TOL)


@pytest.mark.parametrize("spec", ["velvet", "lambert:1.5", "lambert:-0.1", "lambert:nofile",
                                  "red-satin:3"])
def test_bad_specs_raise(spec):
    with pytest.raises(RigError):
        sample_from_spec(spec)


def test_callable_sample_broadcasts_a_constant():
    s = CallableSample(lambda wi, wo, wl: np.full(wl.shape, 0.1))
    wi = direction(np.zeros((2, 5)), 0.0)
    assert s.brdf(wi, UP, WL).shape == (2, 5, WL.size)


def test_tabulated_isotropic_table_interpolates_linear_data_exactly():
    grid = {"theta_i": np.array([0.0, 30.0, 60.0, 90.0]), "theta_o": np.array([0.0, 45.0, 90.0]),
            "phi_d": np.array([0.0, 90.0, 180.0])}
    ti, to, pd = np.meshgrid(*grid.values(), indexing="ij")
    lin = 0.01 * ti + 0.002 * to + 0.0005 * pd
    wl = np.array([400.0, 700.0])
    table = np.stack([lin, 2 * lin], axis=-1)
    s = TabulatedSample(wl, table, grid)
    wi, wo = direction(20.0, 10.0), direction(40.0, 130.0)
    expected = 0.01 * 20 + 0.002 * 40 + 0.0005 * 120
    np.testing.assert_allclose(s.brdf(wi, wo, np.array([400.0, 550.0, 700.0])),
                               [expected, 1.5 * expected, 2 * expected], atol=TABLE_TOL)
    assert np.all(s.brdf(direction(95.0, 0.0), wo, wl) == 0.0)


def test_tabulated_full_grid_and_shape_checks():
    grid = {k: np.array([0.0, 90.0]) for k in TabulatedSample.FULL}
    grid["phi_i"] = grid["phi_o"] = np.array([0.0, 360.0])
    table = np.full((2, 2, 2, 2, 1), 0.25)
    s = TabulatedSample([550.0], table, grid)
    np.testing.assert_allclose(s.brdf(direction(10, 200), direction(70, 20), WL), 0.25)
    with pytest.raises(RigError, match="shape"):
        TabulatedSample([550.0, 600.0], table, grid)
    with pytest.raises(RigError, match="axes"):
        TabulatedSample([550.0], table, {"a": [0, 1], "b": [0, 1], "c": [0, 1], "d": [0, 1]})


@settings(max_examples=40, deadline=None)
@given(st.floats(0, 85), st.floats(0, 360), st.floats(0, 85), st.floats(0, 360),
       st.sampled_from(sorted(SAMPLES)))
def test_wrapped_samples_are_reciprocal_and_non_negative(ti, pi_, to, po, name):
    s = sample_from_spec(name)
    wi, wo = direction(ti, pi_), direction(to, po)
    a, b = s.brdf(wi, wo, WL), s.brdf(wo, wi, WL)
    assert np.all(a >= 0)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)
