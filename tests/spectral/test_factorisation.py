"""Non-negative factorisation (HALS from successive projections): exactness, weights, NNLS, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.optimize import nnls

from spectral import SpectralError
from spectral.core.factorisation import nmf, nnls_rows, relative_rms_error

#: error of an exact (separable) low-rank matrix: float64 rounding
EXACT_TOL = 1e-12
#: agreement of our NNLS with scipy's active-set nnls
NNLS_TOL = 1e-8
RNG = np.random.default_rng(11)


def _separable(p=60, m=12, k=3):
    """X = E S with a pure pixel for each component (the case SPA recovers exactly)."""
    E = RNG.random((p, k))
    E[:k] = np.eye(k) * 3.0
    S = RNG.random((k, m))
    return E @ S, E, S


def test_separable_matrix_is_recovered_exactly_up_to_scale_and_order():
    X, _, S = _separable()
    f = nmf(X, 3)
    assert f.error < EXACT_TOL and f.E.min() >= 0 and f.S.min() >= 0
    unit = lambda A: A / np.linalg.norm(A, axis=1, keepdims=True)  # noqa: E731
    cos = unit(f.S) @ unit(S).T  # each fitted spectrum is one of the true ones
    np.testing.assert_allclose(np.sort(cos.max(axis=1)), 1.0, atol=1e-9)


def test_weighted_fit_is_the_plain_fit_of_the_rescaled_matrix():
    X, _, _ = _separable()
    X = X + 0.05 * RNG.random(X.shape)  # not exactly rank 3
    r, c = RNG.random(X.shape[0]) + 0.5, RNG.random(X.shape[1]) + 0.5
    f = nmf(X, 2, r, c)
    plain = nmf(X * np.sqrt(r)[:, None] * np.sqrt(c), 2)
    np.testing.assert_allclose(f.E * np.sqrt(r)[:, None] @ (f.S * np.sqrt(c)), plain.E @ plain.S, rtol=1e-9)
    assert f.error == pytest.approx(plain.error, rel=1e-9)
    assert f.error == pytest.approx(relative_rms_error(X, f.E, f.S, r, c), rel=1e-12)


def test_rank_at_least_a_side_is_the_identity():
    X = RNG.random((5, 3))
    f = nmf(X, 3)
    assert f.error == 0.0 and np.array_equal(f.S, np.eye(3)) and np.array_equal(f.E, X)
    assert nmf(X[:2], 2).error == 0.0


def test_more_rank_never_fits_worse_on_noisy_data():
    X, _, _ = _separable(p=200, m=20, k=4)
    X = X + 0.1 * RNG.random(X.shape)
    errors = [nmf(X, k).error for k in (1, 2, 3, 4)]
    assert all(b <= a + 1e-9 for a, b in zip(errors, errors[1:], strict=False)) and errors[-1] < 0.05


def test_nnls_rows_matches_scipy_nnls():
    S = RNG.random((3, 10))
    X = RNG.random((8, 10))  # not in the cone: some coefficients are clipped at 0
    c = RNG.random(10) + 0.1
    E = nnls_rows(X, S, c)
    ref = np.stack([nnls((S * np.sqrt(c)).T, x * np.sqrt(c))[0] for x in X])
    np.testing.assert_allclose(E, ref, atol=NNLS_TOL)
    assert np.any(ref == 0)  # the test exercises the constraint


def test_black_matrix_has_no_error():
    X = np.zeros((6, 4))
    assert relative_rms_error(X, np.zeros((6, 1)), np.ones((1, 4))) == 0.0
    assert nmf(X, 1).error == 0.0


@pytest.mark.parametrize("X, kwargs, match", [
    (-np.ones((4, 3)), {}, "non-negative"),
    (np.full((4, 3), np.nan), {}, "finite"),
    (np.ones(3), {}, r"\(P, M\)"),
    (np.ones((4, 3)), {"rank": 0}, "rank"),
    (np.ones((4, 3)), {"row_weights": np.zeros(4)}, "row_weights"),
    (np.ones((4, 3)), {"col_weights": np.ones(2)}, "col_weights"),
])
def test_bad_input_is_refused(X, kwargs, match):
    kwargs = {"rank": 1, **kwargs}
    with pytest.raises(SpectralError, match=match):
        nmf(X, **kwargs)


@settings(max_examples=40, deadline=None)
@given(hnp.arrays(np.float64, st.tuples(st.integers(2, 30), st.integers(2, 12)),
                  elements=st.floats(0, 1e3, allow_subnormal=False)),
       st.integers(1, 4))
def test_factors_are_non_negative_and_never_worse_than_zero(X, k):
    f = nmf(X, k)
    assert f.E.min() >= 0 and f.S.min() >= 0 and f.E.shape == (X.shape[0], f.S.shape[0])
    assert f.error <= 1.0 + 1e-9
    assert f.error == pytest.approx(relative_rms_error(X, f.E, f.S), rel=1e-9, abs=1e-12)
