"""Analytic spectral BRDF models: reciprocity, energy bound, reference values."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spectral.brdf.analytic import (
    AnisotropicSatin,
    GlossyPlastic,
    Lambertian,
    Metal,
    angles_to_dirs,
    dirs_to_angles,
    red_fabric_reflectance,
)
from spectral.core.errors import SpectralError

WL = np.array([420.0, 550.0, 650.0, 720.0])
ALBEDO_TOL = 2e-3  # quadrature error of the albedo integral
ONE = lambda wl: np.ones_like(wl)  # noqa: E731

MODELS = {
    "lambertian": Lambertian(0.7),
    "satin": AnisotropicSatin(),
    "white-satin": AnisotropicSatin(ONE, ONE),
    "bright-satin": AnisotropicSatin(ONE, lambda wl: np.full_like(wl, 0.3)),
    "plastic": GlossyPlastic(),
    "white-plastic": GlossyPlastic(ONE, roughness=0.05),
    "metal": Metal(),
    "white-metal": Metal(ONE, 0.05, 0.4),
}


def albedo(model, theta_i, phi_i=0.3, n_mu=192, n_phi=384):
    """∫ f cos θo dωo by Gauss–Legendre in cos θo and the midpoint rule in φo, (M,)."""
    mu, wmu = np.polynomial.legendre.leggauss(n_mu)
    mu, wmu = 0.5 * (mu + 1), 0.5 * wmu
    phi = (np.arange(n_phi) + 0.5) * 2 * np.pi / n_phi
    MU, PHI = np.meshgrid(mu, phi, indexing="ij")
    wo = angles_to_dirs(np.arccos(MU), PHI)
    wi = np.broadcast_to(angles_to_dirs(theta_i, phi_i), wo.shape)
    f = model(wi, wo, WL)
    return np.einsum("ijm,i->m", f * MU[..., None], wmu) * 2 * np.pi / n_phi


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("theta_deg", [0.0, 60.0, 85.0])
def test_albedo_at_most_one(name, theta_deg):
    a = albedo(MODELS[name], np.deg2rad(theta_deg))
    assert np.all(a <= 1.0 + ALBEDO_TOL) and np.all(a >= 0)


def test_lambertian_albedo_is_its_reflectance():
    np.testing.assert_allclose(albedo(Lambertian(0.7), 0.5), 0.7, rtol=ALBEDO_TOL)


def test_lambertian_callable_and_array_reflectance():
    wi = wo = np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(Lambertian(lambda wl: wl / 1000)(wi, wo, WL), WL / 1000 / np.pi)
    np.testing.assert_allclose(Lambertian(np.full(4, 0.2))(wi, wo, WL), 0.2 / np.pi)


hemi = st.tuples(st.floats(0.0, 1.5), st.floats(0.0, 2 * np.pi))


@settings(max_examples=60, deadline=None)
@given(a=hemi, b=hemi)
def test_models_are_reciprocal(a, b):
    wi, wo = angles_to_dirs(*a), angles_to_dirs(*b)
    for name, model in MODELS.items():
        np.testing.assert_allclose(model(wi, wo, WL), model(wo, wi, WL), rtol=1e-9, atol=1e-12,
                                   err_msg=name)


@pytest.mark.parametrize("name", MODELS)
def test_zero_below_horizon_and_broadcasts(name):
    wi = angles_to_dirs(np.array([[0.3], [2.0]]), np.array([0.0, 1.0, 2.0]))  # (2, 3, 3)
    wo = angles_to_dirs(0.4, 1.0)
    f = MODELS[name](wi, np.broadcast_to(wo, wi.shape), WL)
    assert f.shape == (2, 3, 4)
    assert np.all(f[1] == 0) and np.all(f[0] > 0)


def test_satin_is_anisotropic_and_red():
    satin = AnisotropicSatin()
    wi = angles_to_dirs(0.6, 0.0)
    along = satin(wi, angles_to_dirs(0.6, np.pi + 0.25), WL)  # rotated about the mirror...
    across = satin(angles_to_dirs(0.6, np.pi / 2), angles_to_dirs(0.6, 1.5 * np.pi + 0.25), WL)
    assert not np.allclose(along, across, rtol=0.05)  # ... in the tangent vs bitangent plane
    rho = red_fabric_reflectance(np.arange(400.0, 701.0, 10.0))
    assert np.all(np.diff(rho) > 0) and rho[-1] > 0.5 and rho[:15].max() < 0.1


def test_specular_peak_in_the_mirror_direction():
    wi = angles_to_dirs(0.5, 0.0)
    theta = np.linspace(0.05, 1.4, 200)
    for model in (GlossyPlastic(), Metal(), AnisotropicSatin()):
        f = model(np.broadcast_to(wi, (200, 3)), angles_to_dirs(theta, np.pi), WL)[:, 1]
        # microfacet G and 1/cos terms move the maximum slightly off the mirror angle
        assert theta[np.argmax(f)] == pytest.approx(0.5, abs=0.05)


def test_metal_colour_follows_f0():
    f = Metal()(angles_to_dirs(0.3, 0.0), angles_to_dirs(0.3, np.pi), WL)
    assert f[0] < f[1] < f[2]  # gold: weak in the blue


@settings(max_examples=50, deadline=None)
@given(theta=st.floats(0.0, np.pi / 2), phi=st.floats(0.0, 2 * np.pi - 1e-9))
def test_angles_round_trip(theta, phi):
    t, p = dirs_to_angles(angles_to_dirs(theta, phi))
    assert t == pytest.approx(theta, abs=1e-9)
    if theta > 1e-6:
        assert np.cos(p - phi) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize(
    "call",
    [
        lambda: Lambertian(np.ones(3))(np.array([0, 0, 1.0]), np.array([0, 0, 1.0]), WL),
        lambda: Lambertian(1.5)(np.array([0, 0, 1.0]), np.array([0, 0, 1.0]), WL),
        lambda: Lambertian()(np.zeros(2), np.zeros(2), WL),
        lambda: AnisotropicSatin(nu=-1),
        lambda: GlossyPlastic(roughness=0),
        lambda: Metal(roughness=2),
    ],
)
def test_bad_input(call):
    with pytest.raises(SpectralError):
        call()
