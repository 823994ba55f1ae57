"""Interpolation of measured BRDF tables: node reproduction, φ wrap, pole, grazing policy."""

from __future__ import annotations

import functools
import itertools

import numpy as np
import pytest
from brdf_testing import lobe_model, sampled
from hypothesis import given, settings
from hypothesis import strategies as st

from spectral import INTERPOLATORS, SpectralError
from spectral.brdf.grid import AngleGrid

NODE_RTOL = 1e-5          # float32 tables
GRID_METHODS = ("nearest", "multilinear")
#: largest change of the signal allowed for a 1e-4 rad step (relative to the peak)
CONTINUITY_TOL = 2e-3

GRIDS = {
    "iso20": AngleGrid.isotropic3d(20.0),
    "full20": AngleGrid.full4d(20.0),
}


@pytest.fixture(scope="module", params=sorted(GRIDS))
def brdf(request):
    return sampled(GRIDS[request.param], width=(0.35, 0.35), peak=0.5)


def test_registry_names():
    assert {"nearest", "multilinear", "rusinkiewicz"} <= set(INTERPOLATORS)


def test_unknown_method_is_an_error(brdf):
    with pytest.raises(SpectralError, match="unknown interpolation method"):
        brdf.evaluate(0.1, 0.0, 0.2, 1.0, method="cubic")


@pytest.mark.parametrize("method", (*GRID_METHODS, "rusinkiewicz"))
def test_every_method_reproduces_the_nodes(brdf, method):
    nodes = brdf.grid.nodes()
    got = brdf.evaluate(*nodes, method=method)
    np.testing.assert_allclose(got, brdf.signals, rtol=NODE_RTOL, atol=1e-6)


def test_rusinkiewicz_is_closer_to_the_model_between_nodes():
    """Random queries on a glossy anisotropic lobe sampled at 20°: lower RMS error."""
    width = (0.06, 0.2)
    b = sampled(GRIDS["full20"], width=width, peak=5.0)
    rng = np.random.default_rng(1)
    q = [rng.uniform(0, 1.3, 4000), rng.uniform(0, 6.3, 4000),
         rng.uniform(0, 1.3, 4000), rng.uniform(0, 6.3, 4000)]
    truth = lobe_model(*q, width=width, peak=5.0)
    rms = {m: np.sqrt(np.mean((b.evaluate(*q, method=m) - truth) ** 2))
           for m in ("multilinear", "rusinkiewicz")}
    assert rms["rusinkiewicz"] < 0.9 * rms["multilinear"]


@pytest.mark.parametrize("method", (*GRID_METHODS, "rusinkiewicz"))
def test_broadcasting_shapes(brdf, method):
    ti = np.full((3, 1), 0.3)
    po = np.linspace(0, 6, 4)
    out = brdf.evaluate(ti, 0.2, 0.5, po, method=method)
    assert out.shape == (3, 4, brdf.n_bands)
    assert brdf.evaluate(0.3, 0.2, 0.5, 1.0, method=method).shape == (brdf.n_bands,)


def test_multilinear_between_nodes_is_the_linear_blend():
    b = sampled(GRIDS["iso20"])
    t = np.radians([20.0, 40.0])
    a, c = b.evaluate(t[0], 0.0, 0.5, 1.0), b.evaluate(t[1], 0.0, 0.5, 1.0)
    np.testing.assert_allclose(b.evaluate(t.mean(), 0.0, 0.5, 1.0), 0.5 * (a + c), rtol=1e-5)


_SMOOTH = {}
CONTINUOUS_METHODS = ("multilinear", "rusinkiewicz")


def _smooth(name):
    """One broad-lobe table per grid, shared by the hypothesis tests (interpolators cached)."""
    if name not in _SMOOTH:
        _SMOOTH[name] = sampled(GRIDS[name], width=(0.35, 0.35), peak=0.5)
    return _SMOOTH[name]


def _close(b, a, c):
    return np.max(np.abs(a - c)) < CONTINUITY_TOL * b.signals.max()


@settings(max_examples=40, deadline=None)
@given(ti=st.floats(0.0, 1.3), to=st.floats(0.0, 1.3), phi=st.floats(0.0, 6.28),
       eps=st.floats(1e-6, 1e-4))
def test_continuous_across_phi_zero(ti, to, phi, eps):
    """φ just below 2π and just above 0 give the same signal (wrap-around)."""
    for name, method in itertools.product(sorted(GRIDS), CONTINUOUS_METHODS):
        b = _smooth(name)
        ev = functools.partial(b.evaluate, method=method)
        assert _close(b, ev(ti, phi, to, 2 * np.pi - eps), ev(ti, phi, to, eps))
        assert _close(b, ev(ti, 2 * np.pi - eps, to, phi), ev(ti, eps, to, phi))


@settings(max_examples=40, deadline=None)
@given(to=st.floats(0.0, 1.3), po=st.floats(0.0, 6.28), p1=st.floats(0.0, 6.28),
       p2=st.floats(0.0, 6.28), eps=st.floats(0.0, 1e-4))
def test_continuous_at_the_pole(to, po, p1, p2, eps):
    """At θ → 0 the value no longer depends on φ: all φ nodes at the pole are one point."""
    for name, method in itertools.product(sorted(GRIDS), CONTINUOUS_METHODS):
        b = _smooth(name)
        ev = functools.partial(b.evaluate, method=method)
        assert _close(b, ev(eps, p1, to, po), ev(eps, p2, to, po))
        assert _close(b, ev(to, po, eps, p1), ev(to, po, eps, p2))


@pytest.mark.parametrize("method", (*GRID_METHODS, "rusinkiewicz"))
def test_grazing_policy_is_finite_and_fades(brdf, method):
    """Beyond the last θ node (spectral.brdf.grazing): continuous there, c falls
    monotonically along θi, f stays bounded along θo; 0 at and below the horizon."""
    t_max = brdf.grid["theta_i"][-1]
    thetas = np.linspace(t_max, np.pi / 2 - 1e-9, 12)
    out = brdf.evaluate(thetas, 0.0, 0.4, np.pi, method=method)
    assert np.all(np.isfinite(out)) and np.all(out >= 0)
    np.testing.assert_allclose(out[0], brdf.evaluate(t_max, 0.0, 0.4, np.pi, method=method))
    assert np.all(np.diff(out, axis=0) <= 1e-7)
    assert np.abs(out[-1]).max() < 1e-6
    held = brdf.evaluate(0.4, 0.0, np.linspace(t_max, 1.5, 5), np.pi, method=method)
    assert np.all(held >= 0.5 * held[0] - 1e-7) and np.all(held <= 2.0 * held[0] + 1e-7)
    below = brdf.evaluate([0.3, 1.7, np.nan], 0.0, [1.6, 0.3, 0.3], [0.0, 1.0, np.inf],
                          method=method)
    np.testing.assert_array_equal(below, 0.0)


@pytest.mark.parametrize("grid, width", [("iso20", (0.08, 0.08)), ("full20", (0.06, 0.2))])
def test_rusinkiewicz_keeps_a_peak_between_nodes(grid, width):
    """A narrow specular peak at θi = θo = 30°, 50° (between 20° nodes) survives in half/diff,
    also for an anisotropic lobe and an azimuth between the φ nodes."""
    b = sampled(GRIDS[grid], width=width, peak=5.0)
    theta = np.radians(np.array([30.0, 50.0]))
    phi = np.radians(10.0) if grid == "full20" else 0.0
    truth = lobe_model(theta, phi, theta, np.pi + phi, width=width, peak=5.0)
    ml = b.evaluate(theta, phi, theta, np.pi + phi, method="multilinear")
    hd = b.evaluate(theta, phi, theta, np.pi + phi, method="rusinkiewicz")
    err_ml, err_hd = np.abs(ml - truth).max(), np.abs(hd - truth).max()
    assert err_hd < 0.5 * err_ml
    assert np.all(hd[:, 0] > 0.7 * truth[:, 0])


@pytest.mark.parametrize("method", sorted(INTERPOLATORS))
def test_degenerate_grid_with_single_nodes(method):
    """One θi node and one dphi node: every method still answers, finite, at the nodes."""
    grid = AngleGrid("isotropic3d", {"theta_i": [0.3], "theta_o": [0.0, 0.5, 1.0],
                                     "dphi": [0.0]})
    b = sampled(grid, width=(0.35, 0.35), peak=0.5)
    out = b.evaluate(0.3, 0.0, grid["theta_o"], 0.0, method=method)
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(out, b.signals[0, :, 0], rtol=NODE_RTOL, atol=1e-6)
