"""The compiled LUT kernel (spectral.render.kernels.lut_rows) against the numpy reference lookup."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from spectral.display.lut import build_table, lookup
from spectral.display.profile import DisplayProfile
from spectral.render import kernels

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba not installed")

#: kernel vs reference drives (drives are O(1)): relative, with an absolute floor
RTOL = 1e-6
ATOL = 1e-9


@pytest.fixture(scope="module", params=[("six-primary", 9), ("sRGB", 5), ("six-primary", 2)])
def setup(request):
    name, size = request.param
    p = DisplayProfile.load(name)
    return build_table(p, size), p.white - p.black_XYZ()


def _compare(table, t, span):
    a = lookup(table, t, span)
    b = lookup(table, t, span, use_kernel=False)
    assert a.dtype == b.dtype == np.float32 and a.shape == b.shape
    np.testing.assert_allclose(a, b, rtol=RTOL, atol=ATOL)
    return a


def test_random_colours_match_reference(setup):
    table, span = setup
    rng = np.random.default_rng(0)
    t = rng.random((5000, 3)) * span * 1.3 - 0.1 * span  # some outside the cube, some < 0
    t[:3] = 0.0  # black: S = 0
    t[3:6] = span  # white: a table node
    t[6] = [0.0, 0.0, 1e-12]
    t[7] = span / 3  # c = 1/3 exactly: the warp's knot
    _compare(table, t, span)


def test_cell_boundaries_and_ties_match_reference(setup):
    """Colours on nodes and faces, where the tetrahedron choice ties."""
    table, span = setup
    g = np.linspace(0.0, 1.0, 7)
    u = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    _compare(table, u * span, span)


def test_denormal_dark_colours_are_black_in_both_paths():
    """S below the smallest normal float32 (1/S would overflow): drives ≈ 0, no bad index."""
    p = DisplayProfile.load("six-primary")
    table, span = build_table(p, 5), p.white - p.black_XYZ()
    t = np.array([[0.0, 2.4e-39, 2.4e-39], [1e-40, 0.0, 0.0], [3e-38, 1e-38, 0.0]])
    a = _compare(table, t, span)
    assert np.all(np.abs(a) < 1e-30)


def test_non_finite_input_gives_nan_rows():
    p = DisplayProfile.load("sRGB")
    table, span = build_table(p, 5), p.white - p.black_XYZ()
    t = np.array([[np.nan, 1.0, 1.0], [1.0, np.inf, 1.0], [10.0, 10.0, 10.0]])
    a = lookup(table, t, span)
    assert np.all(np.isnan(a[:2])) and np.all(np.isfinite(a[2]))
    np.testing.assert_allclose(a[2], lookup(table, t[2:], span, use_kernel=False)[0], rtol=RTOL)


def test_thread_split_matches_one_block(monkeypatch):
    p = DisplayProfile.load("six-primary")
    table, span = build_table(p, 9), p.white - p.black_XYZ()
    t = np.random.default_rng(1).random((4001, 3)) * span
    monkeypatch.setattr(kernels, "MIN_BLOCK", 1000)
    monkeypatch.setattr(kernels.os, "cpu_count", lambda: 4)
    split = lookup(table, t, span)
    monkeypatch.setattr(kernels, "MIN_BLOCK", 1 << 30)
    assert np.array_equal(split, lookup(table, t, span))


_P = DisplayProfile.load("six-primary")
_TABLE, _SPAN = build_table(_P, 9), _P.white - _P.black_XYZ()


@settings(max_examples=50, deadline=None)
@given(t=arrays(np.float64, (6, 3), elements=st.floats(-5.0, 150.0, allow_nan=False)))
def test_any_colour_matches_reference(t):
    _compare(_TABLE, t, _SPAN)
