"""Non-negative matrix factorisation X ≈ E S (E ≥ 0, S ≥ 0) with weighted least squares.

Why non-negative and not PCA: the factors of a spectral environment become lights (a
scalar emission map e_k and its spectrum s_k); emission must stay ≥ 0 so that every
component is a physical light and importance sampling by the summed map Σ_k e_k stays a
valid density. PCA's leading basis vectors beyond the first have negative lobes, and
their coefficients change sign across the map.

Algorithm: hierarchical alternating least squares (HALS, Cichocki & Phan 2009), the
coordinate-descent solver that scikit-learn's ``NMF(solver="cd")`` also uses; each
column of E (then each row of S) is solved exactly with the others fixed and clipped
at 0. scikit-learn is not a dependency of this project, and SciPy has no NMF: its
``nnls`` solves one pixel at a time (10⁵–10⁶ Python calls per map), and multiplicative
updates converge far more slowly than HALS. Initialisation: S from the rows the
successive projection algorithm picks (:func:`spa_rows`, Gillis & Vavasis 2014), E by
NNLS; for separable data (each component has a pure pixel, as the sources of a lit
scene do) that is already the answer, and elsewhere it starts HALS much nearer than
random or SVD-based starts. No random numbers: the same input gives the same factors.

Speed: the products with one short side (K ≤ 8) run through ``np.einsum``'s own loop,
not BLAS; OpenBLAS runs them multi-threaded and, on a loaded 2-core machine, 10–100×
slower (:mod:`spectral.render.relight` says the same of the relight).

Weights: ``row_weights`` r and ``col_weights`` c make the objective
Σ_ij r_i c_j (X − E S)²_ij; they are separable, so the weighted problem is the plain one
on diag(√r) X diag(√c) and E, S are rescaled back exactly (non-negativity is kept).

References
----------
Cichocki, A., Phan, A.-H. (2009). Fast local algorithms for large scale nonnegative matrix
and tensor factorizations. IEICE Trans. Fundamentals E92-A(3), 708–721.
doi:10.1587/transfun.E92.A.708
Gillis, N., Glineur, F. (2012). Accelerated multiplicative updates and hierarchical ALS
algorithms for nonnegative matrix factorization. Neural Computation 24(4), 1085–1105.
doi:10.1162/NECO_a_00256
Gillis, N., Vavasis, S. A. (2014). Fast and robust recursive algorithms for separable
nonnegative matrix factorization. IEEE TPAMI 36(4), 698–714. doi:10.1109/TPAMI.2013.226
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spectral.core.errors import SpectralError

#: HALS iterations at most, and the relative decrease of the objective per iteration that stops them
MAX_ITER, TOL = 500, 1e-4
#: the same for :func:`nnls_rows` (convex, and a sweep is cheap: run it to the minimum)
NNLS_TOL = 1e-10
#: inner sweeps per outer iteration at most, and the step ratio that ends them
INNER, INNER_STOP = 4, 0.1
#: relative error below which the fit is exact in float32 (stop early)
EXACT = 1e-7
#: residual (of an l1-normalised row, squared) below which successive projections stop
SPA_SPENT = 1e-12
#: rows of X processed at once where a (P, M) temporary would be needed
CHUNK_ROWS = 1 << 16


@dataclass(frozen=True)
class Factorisation:
    """X ≈ E S: ``E`` (P, K) ≥ 0, ``S`` (K, M) ≥ 0, ``error`` the weighted relative RMS
    error (:func:`relative_rms_error`), ``iterations`` the HALS iterations run."""

    E: np.ndarray
    S: np.ndarray
    error: float
    iterations: int


def nmf(X, rank: int, row_weights=None, col_weights=None, *, target: float = 0.0,
        max_iter: int = MAX_ITER, tol: float = TOL) -> Factorisation:
    """Non-negative factorisation of X (P, M) ≥ 0 into E (P, rank) and S (rank, M).

    Minimises Σ_ij r_i c_j (X − E S)²_ij (weights default 1, must be > 0) from the
    successive projection algorithm's pick of rows (exact for separable data: rows of X
    that are pure components), by HALS iterations until one lowers the objective by less
    than ``tol`` of itself, ``max_iter`` have run, or the relative error is ≤ ``target``
    (or :data:`EXACT`). ``rank`` ≥ the smaller side of X is answered exactly by the
    identity (E = X, S = I, or E = I, S = X).

    >>> X = np.outer([1, 2, 0, 1], [1, 0.5, 0]) + np.outer([0, 1, 3, 1], [0, 1, 2])
    >>> f = nmf(X, 2)
    >>> f.E.shape, f.S.shape, f.error < 1e-12, bool(np.all(f.E >= 0) and np.all(f.S >= 0))
    ((4, 2), (2, 3), True, True)
    """
    X, r, c = _check(X, row_weights, col_weights)
    k = int(rank)
    if k < 1:
        raise SpectralError(f"rank must be >= 1, got {rank!r}")
    p, m = X.shape
    if k >= m or k >= p:
        E, S = (X.astype(float), np.eye(m)) if m <= p else (np.eye(p), X.astype(float))
        return Factorisation(E, S, 0.0, 0)
    sr, sc = np.sqrt(r)[:, None], np.sqrt(c)[None, :]
    Xw = X * sr * sc
    E, S, iterations = _hals(Xw, *_spa(Xw, k), max_iter, tol, max(target, EXACT))
    E /= sr
    S /= sc
    return Factorisation(E, S, relative_rms_error(X, E, S, r, c), iterations)


def nnls_rows(X, S, col_weights=None, *, max_sweeps: int = MAX_ITER, tol: float = NNLS_TOL) -> np.ndarray:
    """E (P, K) ≥ 0 minimising Σ_j c_j (X − E S)²_ij for every row i, S (K, M) fixed.

    A row's weight does not change its minimiser, so none is taken. Starts from the
    unconstrained least squares clipped at 0 and runs HALS sweeps on E only (each
    O(P K²) once X c Sᵀ is formed) until one lowers the objective by less than ``tol``
    of it, then solves each row exactly on the support the sweeps found (rows grouped by
    support; kept where the solution is feasible and satisfies the KKT conditions), so
    the result is the minimum to rounding wherever the support is right.
    """
    X, _, c = _check(X, None, col_weights)
    S = np.asarray(S, dtype=float)
    if S.ndim != 2 or S.shape[1] != X.shape[1]:
        raise SpectralError(f"S must be (K, M={X.shape[1]}), got shape {S.shape}")
    A = _chunked(lambda rows: _dot("ij,kj->ik", rows.astype(float), S * c), X, S.shape[0])
    B = (S * c) @ S.T
    E = np.asfortranarray(np.maximum(np.linalg.lstsq(B, A.T, rcond=None)[0].T, 0.0))
    previous = np.inf
    for _ in range(max_sweeps):
        _sweep(E, A, B)
        f = float(np.sum(E * _dot("ik,kl->il", E, B)) - 2.0 * np.sum(E * A))  # objective minus Σ c X²
        if np.isfinite(previous) and previous - f <= tol * max(abs(f), 1e-300):
            break
        previous = f
    _polish(E, A, B)
    return E


def _polish(E: np.ndarray, A: np.ndarray, B: np.ndarray) -> None:
    """Solve min ½ eᵀ B e − aᵀ e on each row's support of E (in place where KKT holds)."""
    k = E.shape[1]
    codes = (E > 0) @ (1 << np.arange(k))
    for code in np.unique(codes):
        idx = np.flatnonzero((int(code) >> np.arange(k)) & 1)
        rows = np.flatnonzero(codes == code)
        if idx.size == 0:
            continue
        e = np.zeros((rows.size, k))
        try:
            e[:, idx] = np.linalg.solve(B[np.ix_(idx, idx)], A[np.ix_(rows, idx)].T).T
        except np.linalg.LinAlgError:  # dependent components: no unique minimum, keep the sweeps'
            continue
        grad = _dot("ik,kl->il", e, B) - A[rows]
        ok = np.all(e[:, idx] > 0, axis=1) & np.all(np.delete(grad, idx, axis=1) >= -1e-12 * (
            np.abs(A[rows]).max(axis=1, keepdims=True) + 1e-300), axis=1)
        E[rows[ok]] = e[ok]


def spa_rows(X, k: int, col_weights=None) -> np.ndarray:
    """Up to ``k`` rows of X (P, M) ≥ 0 spanning its cone: the successive projection algorithm.

    On the l1-normalised rows (of X diag(√c)), each step takes the row of largest residual
    norm and projects its direction out (Gillis & Vavasis 2014). For separable data (every
    component has a pure row) the first rank picks are pure rows. The residual norms are
    updated in place, ‖r_i‖² −= (x_i · u)², one pass over X per pick and O(P) memory
    (no residual matrix), so it runs on a full map. Fewer rows come back when the residual
    is spent (X has rank < k) or X is zero. Deterministic (ties: the first row).

    References
    ----------
    Gillis, N., Vavasis, S. A. (2014). Fast and robust recursive algorithms for separable
    nonnegative matrix factorization. IEEE TPAMI 36(4), 698–714. doi:10.1109/TPAMI.2013.226
    """
    X, _, c = _check(X, None, col_weights)
    sc = np.sqrt(c)
    l1 = _rowwise(lambda rows: _dot("ij,j->i", rows, sc), X)

    def per_l1(a):  # |a| ≤ ‖x‖₂ ≤ l1 for x ≥ 0: no overflow
        return np.divide(a, l1, out=np.zeros_like(a), where=l1 > 0)

    residual = per_l1(np.sqrt(_rowwise(lambda rows: _dot("ij,ij->i", rows * sc, rows * sc), X))) ** 2
    basis, rows = [], []
    for _ in range(int(k)):
        j = int(np.argmax(residual))
        if not residual[j] > SPA_SPENT:
            break
        r = X[j].astype(float) * sc
        for u in basis:
            r -= (r @ u) * u
        basis.append(r / np.sqrt(np.sum(r * r)))
        rows.append(j)
        residual -= per_l1(_rowwise(lambda block, u=basis[-1]: _dot("ij,j->i", block * sc, u), X)) ** 2
        residual[rows] = -1.0
    return np.array(rows, dtype=int)


def relative_rms_error(X, E, S, row_weights=None, col_weights=None) -> float:
    """sqrt(Σ_ij r_i c_j (X − E S)²_ij / Σ_ij r_i c_j X²_ij); 0 for X = 0 fitted by 0."""
    X, r, c = _check(X, row_weights, col_weights)
    E, S = np.asarray(E, float), np.asarray(S, float)
    num = den = 0.0
    for i in range(0, X.shape[0], CHUNK_ROWS):
        rows, w = X[i:i + CHUNK_ROWS].astype(float), r[i:i + CHUNK_ROWS, None] * c
        num += float(np.sum(w * (rows - _dot("ik,kj->ij", E[i:i + CHUNK_ROWS], S)) ** 2))
        den += float(np.sum(w * rows ** 2))
    if den == 0.0:
        return 0.0 if num == 0.0 else float("inf")
    return float(np.sqrt(num / den))


def _check(X, row_weights, col_weights) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    X = np.asarray(X)
    X = X if np.issubdtype(X.dtype, np.floating) else X.astype(float)  # float32 stays: chunks upcast
    if X.ndim != 2 or 0 in X.shape:
        raise SpectralError(f"X must be a non-empty (P, M) matrix, got shape {X.shape}")
    if not np.all(np.isfinite(X)) or np.any(X < 0):
        raise SpectralError("X must be finite and non-negative")
    weights = []
    for w, n, what in ((row_weights, X.shape[0], "row_weights"), (col_weights, X.shape[1], "col_weights")):
        w = np.ones(n) if w is None else np.asarray(w, dtype=float)
        if w.shape != (n,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise SpectralError(f"{what} must be ({n},) finite and > 0, got shape {w.shape}")
        weights.append(w)
    return X, weights[0], weights[1]


def _dot(subscripts: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A product with one short side (K ≤ 8) through einsum's own loop, not BLAS: OpenBLAS
    runs these skinny products multi-threaded and, on a loaded 2-core machine, 10–100×
    slower (see :mod:`spectral.render.relight`)."""
    return np.einsum(subscripts, a, b, optimize=False)


def _norm(a: np.ndarray) -> float:
    return float(np.sqrt(np.sum(a * a)))


def _rowwise(f, X: np.ndarray) -> np.ndarray:
    """(P,) of f applied to float64 blocks of rows of X."""
    return np.concatenate([f(X[i:i + CHUNK_ROWS].astype(float)) for i in range(0, X.shape[0], CHUNK_ROWS)])


def _chunked(f, X: np.ndarray, k: int) -> np.ndarray:
    out = np.empty((X.shape[0], k))
    for i in range(0, X.shape[0], CHUNK_ROWS):
        out[i:i + CHUNK_ROWS] = f(X[i:i + CHUNK_ROWS])
    return out


def _spa(X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Init: S = the rows :func:`spa_rows` picks (a zero X: S = 1), E by NNLS."""
    rows = spa_rows(X, k)
    if rows.size == 0:
        return np.zeros((X.shape[0], k), order="F"), np.ones((k, X.shape[1]))
    S = X[np.resize(rows, k)].astype(float)  # fewer distinct rows than k: repeated
    return nnls_rows(X, S, max_sweeps=50), S


def _hals(X: np.ndarray, E: np.ndarray, S: np.ndarray, max_iter: int, tol: float,
          target: float) -> tuple[np.ndarray, np.ndarray, int]:
    """HALS from (E, S) until the objective stalls: (E, S, outer iterations run).

    Each outer iteration forms X Sᵀ and Xᵀ E once (O(P M K), the cost) and then sweeps
    E, and S, several times over them (O(P K²) each): the accelerated HALS of Gillis &
    Glineur (2012): at most :data:`INNER` sweeps, fewer once one changes W by less than
    :data:`INNER_STOP` of the first's change.
    """
    xx = float(np.sum(X * X))
    E, S = np.asfortranarray(E, dtype=float), np.array(S, dtype=float)  # E's columns contiguous
    previous = np.inf
    for it in range(1, max_iter + 1):
        _sweeps(E, _dot("ij,kj->ik", X, S), S @ S.T)
        C, D = _dot("ik,ij->jk", E, X), _dot("ik,il->kl", E, E)
        St = np.asfortranarray(S.T)
        _sweeps(St, C, D)
        S[:] = St.T
        f = xx - 2.0 * float(np.sum(C * St)) + float(np.sum(D * (S @ S.T)))
        _balance(E, S)
        if f <= target ** 2 * xx or (it > 1 and previous - f <= tol * previous):
            return E, S, it
        previous = f
    return E, S, max_iter


def _sweeps(W: np.ndarray, A: np.ndarray, B: np.ndarray) -> None:
    first = None
    for _ in range(INNER):
        before = W.copy()
        _sweep(W, A, B)
        step = _norm(W - before)
        first = step if first is None else first
        if step <= INNER_STOP * first:
            return


def _sweep(W: np.ndarray, A: np.ndarray, B: np.ndarray) -> None:
    """One HALS pass over the columns of W (N, K) for min ||·||² with WᵀW-part B, linear A."""
    for k in range(W.shape[1]):
        if B[k, k] > 0:
            W[:, k] = np.maximum(W[:, k] + (A[:, k] - _dot("ij,j->i", W, B[:, k])) / B[k, k], 0.0)


def _balance(E: np.ndarray, S: np.ndarray) -> None:
    """Rescale each pair (E[:, k], S[k]) to equal norms (the product is unchanged)."""
    ne, ns = np.sqrt(_dot("ik,ik->k", E, E)), np.sqrt(_dot("kj,kj->k", S, S))
    ok = (ne > 0) & (ns > 0)
    g = np.ones_like(ne)
    g[ok] = np.sqrt(ns[ok] / ne[ok])
    E *= g
    S /= g[:, None]
