"""The spectral method's default solver: one compiled pass per pixel, verified by KKT.

Solves the same problem as :mod:`spectral.display.spectral_method` (which stays the
reference; tests compare the two) for the same targets:

    min ½‖Φ a − r‖² + ½ε‖a − y·1‖²   subject to   C a = t,  0 ≤ a ≤ 1.

Why it is fast
--------------
* **Targets by projection.** A target spectrum v enters only through v·Φ_k (P inner
  products with the primaries) and its XYZ: the (M, P + 3) matrix
  :func:`target_projection` holds both, so a renderer whose spectra are linear in its
  band signals (v = W G c) folds it into one (N, P + 3) matrix per light group and
  never forms the (K, M) spectra (``projected`` argument).
* **Every working set's solve precomputed.** The reduced KKT solve of each of the 3^P
  working sets (drive free, at 0 or at 1) is an affine map of (q, t), built once per
  profile from the reference's own :func:`spectral_method._operator` (729 small
  matrices for P = 6): one (P + 3)-square matvec per round, no gathers.
* **A primal-dual active-set round per pixel** (Hintermüller, Ito & Kunisch, "The
  primal-dual active set strategy as a semismooth Newton method", SIAM J. Optim. 13(3),
  2002, doi:10.1137/S1052623401383558): start with every drive free (the closed-form
  optimum, one 9 × 9 matvec), then fix every free drive outside [0, 1] at the bound it
  crosses and free every fixed drive whose multiplier has the wrong sign, until the KKT
  conditions hold (2–3 rounds for nearly every pixel).
* **Exact by verification.** A pixel is accepted only when its solution satisfies the
  KKT conditions of the strictly convex problem (C a = t, bounds, multiplier signs, with
  the reference's tolerances), so it is the unique optimum the reference converges to.
  Pixels that do not settle in ``_ROUNDS`` rounds, or whose colour is a hair outside the
  gamut, go to the reference solver; colours outside get matrix switching's drives as
  in the reference.

Without numba the reference solver runs on every pixel.
"""

from __future__ import annotations

import numpy as np

from spectral.display import spectral_method as ref
from spectral.display.gamut import INSIDE_TOL, profile_zonotope
from spectral.display.matrix_switching import linear_drive as pyramid_drive

try:  # numba is a declared dependency; without it the reference solves every pixel
    import numba
except ImportError:  # pragma: no cover
    numba = None

#: primal-dual rounds per pixel before it is handed to the reference solver
_ROUNDS = 12
#: equality residual C a − t accepted (scaled units, as the reference's enumeration)
_EQ_TOL = 1e-7
_BLOCK = 2048


def target_projection(profile) -> np.ndarray:
    """(M, P + 3) matrix Π: ``spectra @ Π`` = (v·Φ_k for every primary, XYZ of v).

    Everything the spectral method uses from a target spectrum v (M,) on
    ``profile.wavelengths``; :func:`linear_drive` takes these rows as ``projected``.
    """
    M = profile.wavelengths.size
    return np.hstack([profile.primaries.T, profile.spectra_to_XYZ(np.eye(M))])


def _tables(prob) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per working set (code Σ_k state_k 3^k), cached on the problem: the affine map
    sol = A [q; tc] + d of the reference's ``_solve_pattern`` (free drives, then the
    multipliers) as A (3^P, P+3, P+3) and d (3^P, P+3); free drives (3^P, P), their count
    (3^P,), and ``exact`` (3^P,): solved, not least squares (C a = t then holds)."""
    if "tables" not in prob.operators:
        P = prob.Phi.shape[1]
        n = 3**P
        A, d, free = np.zeros((n, P + 3, P + 3)), np.zeros((n, P + 3)), np.zeros((n, P), np.int64)
        nfree, exact = np.zeros(n, np.int64), np.zeros(n, np.bool_)
        for code in range(n):
            state = tuple(int(code // 3**k % 3) for k in range(P))
            F, U, X = ref._operator(prob, state)
            nf = len(F)
            A[code, : nf + 3, F] = X[:, :nf].T
            A[code, : nf + 3, P:] = X[:, nf:]
            d[code, : nf + 3] = -X @ np.concatenate([prob.Q[np.ix_(F, U)].sum(axis=1),
                                                     prob.C[:, U].sum(axis=1)])
            free[code, :nf], nfree[code] = F, nf
            K = np.block([[prob.Q[np.ix_(F, F)], prob.C[:, F].T], [prob.C[:, F], np.zeros((3, 3))]])
            exact[code] = nf >= 3 and np.linalg.cond(K) < 1e10  # the reference's rule
        prob.operators["tables"] = (A, d, free, nfree, exact)
    return prob.operators["tables"]


def _solve_pixel(i, q, tc, A, d, free, nfree, exact, Q, C, a, st, sol) -> bool:
    """Primal-dual active-set rounds for pixel i (module docstring); True once KKT holds."""
    for k in range(q.shape[1]):
        st[k] = 0
    return _solve_rounds(i, q, tc, A, d, free, nfree, exact, Q, C, a, st, sol, _ROUNDS)


def _solve_rounds(i, q, tc, A, d, free, nfree, exact, Q, C, a, st, sol, rounds) -> bool:
    """At most ``rounds`` primal-dual rounds for pixel i from the working set st (P,) (0 free,
    1 at 0, 2 at 1; updated in place); True once KKT holds. The optimum is unique (strictly
    convex problem), so any start that settles gives the same drives: a neighbour's final
    set is a warm start (:mod:`spectral.display.fused`)."""
    P = q.shape[1]
    for _ in range(rounds):
        code, w = 0, 1
        for k in range(P):
            code += st[k] * w
            w *= 3
        nf = nfree[code]
        rows = nf if nf == P else nf + 3  # all free: no multiplier is looked at
        for r in range(rows):
            s = d[code, r]
            for j in range(P):
                s += A[code, r, j] * q[i, j]
            for m in range(3):
                s += A[code, r, P + m] * tc[i, m]
            sol[r] = s
        for k in range(P):
            a[i, k] = 1.0 if st[k] == 2 else 0.0
        for j in range(nf):
            a[i, free[code, j]] = sol[j]
        feasible = True
        if not exact[code]:  # a least-squares operator: check C a = t
            for m in range(3):
                s = -tc[i, m]
                for k in range(P):
                    s += C[m, k] * a[i, k]
                if abs(s) > _EQ_TOL:
                    feasible = False
        changed = False
        for k in range(P):
            if st[k] == 0:
                if a[i, k] < -ref._FEAS_TOL:
                    st[k], changed = 1, True
                elif a[i, k] > 1.0 + ref._FEAS_TOL:
                    st[k], changed = 2, True
                continue
            g = -q[i, k]  # = λ_lower − λ_upper, as the reference's release test
            for j in range(P):
                g += Q[k, j] * a[i, j]
            for m in range(3):
                g += C[m, k] * sol[nf + m]
            if (st[k] == 1 and -g > ref._TIE_TOL) or (st[k] == 2 and g > ref._TIE_TOL):
                st[k], changed = 0, True
        if not changed:
            return feasible
    return False


def _pixel_targets(t, i, proj, has_proj, consts, q, tc, j):
    """Targets q[j] (as :func:`spectral_method._targets`) and scaled XYZ tc[j] of the
    black-subtracted XYZ t (3,) with projections proj[i] (module docstring)."""
    P = q.shape[1]
    white_Y, eps, s2, cs = consts[2, 0], consts[2, 1], consts[2, 2], consts[2, 3]
    y = t[1] / white_Y
    den, num = 0.0, 0.0
    if has_proj:
        for m in range(3):
            x = proj[i, P + m]
            den += x * x
            num += (t[m] + consts[3, m]) * x
    if den > 0:
        scale = num / den
        for k in range(P):
            q[j, k] = (scale * proj[i, k] - consts[1, k]) / s2 + eps * y
    else:
        for k in range(P):
            q[j, k] = y * (consts[0, k] + eps)
    for m in range(3):
        tc[j, m] = t[m] / cs


def _pixel_inside(x, y, z, zN, zoff) -> bool:
    """Black-subtracted XYZ (x, y, z) inside the gamut (as ``Zonotope.contains``, scaled slabs)."""
    inside = True
    for f in range(zN.shape[0]):
        h = zN[f, 0] * x + zN[f, 1] * y + zN[f, 2] * z - zoff[f]
        if not abs(h) <= 1.0:  # NaN is outside, as Zonotope.contains
            inside = False
    return inside


def _drive_kernel(t, proj, has_proj, consts, zN, zoff, A, d, free, nfree, exact, Q, C, q, tc, a, ok,
                  inside):
    """Per pixel: targets q (as :func:`_targets`), scaled XYZ tc, the gamut test (as
    ``Zonotope.contains``) and, inside, the solve. Outputs q, tc, a (K, P), ok, inside (K,).

    consts rows: white_q (P), black_q (P), then (white_Y, ε, phi_scale², c_scale) and
    black XYZ (3) in the first columns of rows 2 and 3.
    """
    K, P = q.shape
    n_blocks = (K + _BLOCK - 1) // _BLOCK
    for b in numba.prange(n_blocks):
        st = np.zeros(P, np.int64)  # one scratch set per block, not per pixel
        sol = np.zeros(P + 3)
        for i in range(b * _BLOCK, min(K, (b + 1) * _BLOCK)):
            _pixel_targets(t[i], i, proj, has_proj, consts, q, tc, i)
            inside[i] = _pixel_inside(t[i, 0], t[i, 1], t[i, 2], zN, zoff)
            ok[i] = inside[i] and _solve_pixel(i, q, tc, A, d, free, nfree, exact, Q, C, a, st, sol)


if numba is not None:
    _solve_rounds = numba.njit(nogil=True, cache=True, inline="always")(_solve_rounds)
    _solve_pixel = numba.njit(nogil=True, cache=True, inline="always")(_solve_pixel)
    _pixel_targets = numba.njit(nogil=True, cache=True, inline="always")(_pixel_targets)
    _pixel_inside = numba.njit(nogil=True, cache=True, inline="always")(_pixel_inside)
    # one block or less: the serial twin (the same code) spares a thread-pool wake-up, which
    # costs milliseconds on a loaded machine
    _drive_kernel_serial = numba.njit(nogil=True, cache=True)(_drive_kernel)
    _drive_kernel = numba.njit(parallel=True, nogil=True, cache=True)(_drive_kernel)


def linear_drive(t: np.ndarray, profile, spectra=None, projected=None) -> np.ndarray:
    """Linear drives (N, P) of black-subtracted XYZ t (N, 3), not clipped: the reference's
    (:func:`spectral_method.linear_drive`) optimum, solved fast (module docstring).

    ``spectra`` : (N, M) target spectra on ``profile.wavelengths``, or ``projected`` :
    (N, P + 3) their rows ``spectra @ target_projection(profile)``; or neither (default
    target).
    """
    t = np.asarray(t, float).reshape(-1, 3)
    if numba is None:
        return ref.linear_drive(t, profile, spectra)
    prob = profile.spectral_problem
    if spectra is not None:
        ref._check_grid(spectra, prob)
        projected = np.asarray(spectra, float).reshape(len(t), -1) @ target_projection(profile)
    P = profile.n_primaries
    proj = np.zeros((1, P + 3)) if projected is None else np.ascontiguousarray(projected, float)
    q, tc, a = np.empty((len(t), P)), np.empty((len(t), 3)), np.empty((len(t), P))
    ok, inside = np.empty(len(t), np.bool_), np.empty(len(t), np.bool_)
    consts, zN, zoff, *solver = kernel_inputs(profile)
    kernel = _drive_kernel if len(t) > _BLOCK else _drive_kernel_serial
    kernel(np.ascontiguousarray(t), proj, projected is not None, consts, zN, zoff, *solver,
                  q, tc, a, ok, inside)
    rest = inside & ~ok
    if np.any(rest):  # unsettled, or a hair outside: the reference's solve from its start
        start = np.clip(pyramid_drive(t[rest], profile), 0.0, 1.0)
        a[rest] = ref._active_set(prob, q[rest], start @ prob.C.T, start)
    if not np.all(inside):
        a[~inside] = pyramid_drive(t[~inside], profile)
    return a


def kernel_inputs(profile) -> tuple:
    """(consts, zN, zoff, A, d, free, nfree, exact, Q, C): the profile's constants of
    :func:`_drive_kernel` after t, proj and has_proj (also :mod:`spectral.display.fused`)."""
    prob = profile.spectral_problem
    z = profile_zonotope(profile)
    half = 0.5 * (z.h_max - z.h_min) + INSIDE_TOL
    zN, zoff = z.normals / half[:, None], 0.5 * (z.h_max + z.h_min) / half
    return (_constants(profile, prob), zN, zoff, *_tables(prob), prob.Q, prob.C)


def _constants(profile, prob) -> np.ndarray:
    """The kernel's constants (:func:`_drive_kernel`), (4, max(P, 4))."""
    P = prob.Phi.shape[1]
    out = np.zeros((4, max(P, 4)))
    out[0, :P] = prob.Phi.sum(axis=1) @ prob.Phi
    out[1, :P] = profile.black @ profile.primaries.T
    out[2, :4] = prob.white_Y, ref._EPS, prob.phi_scale**2, prob.c_scale
    out[3, :3] = profile.black_XYZ()
    return out
