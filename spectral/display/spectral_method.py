"""The spectral method (Natural Vision): match XYZ exactly, then the spectrum as well as possible.

For black-subtracted XYZ t (3,) and a target spectrum r (M,) (emitted minus black), the
linear drives a (P,) solve

    min ½‖Φ a − r‖² + ½ε‖a − y·1‖²   subject to   C a = t,  0 ≤ a ≤ 1,

Φ (M, P) the primaries' SPDs, C (3, P) their XYZ, y = t_Y / Σ_k C_Yk the colour's
luminance relative to white; the tiny ε = 1e-9 keeps the problem strictly convex.
Without bounds the minimiser is closed form (Lagrange multipliers: one (P+3)-square
KKT system for every pixel). Where a drive would leave [0, 1] an active-set
iteration (primal, from the feasible matrix-switching drives; Nocedal & Wright,
Numerical Optimization, 2006, §16.5) fixes drives at their bounds and re-solves the
reduced KKT system, vectorised by grouping pixels with the same working set; the rare
pixel that does not settle in ``_MAX_ITER`` rounds gets the exact optimum by
enumerating the 3^P active sets.

Target spectra are used only for their shape: each is scaled so its XYZ best fits the
colour's XYZ. With no target spectrum the target is the display's own white spectrum
scaled to the colour's luminance (r = y Σ_k Φ_k): the metamer of the colour closest
to the display's neutral, so the display white gives all-ones drive exactly. Colours
outside the gamut (``out_of_gamut="clip"``) get matrix switching's drives (the
radially scaled exit pyramid, bounded even for near-parallel primaries; on the gamut
surface both methods agree), which the dispatcher clips.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from spectral.core.errors import SpectralError
from spectral.display.gamut import profile_zonotope
from spectral.display.matrix_switching import linear_drive as pyramid_drive

_EPS = 1e-9
_MAX_ITER = 30
_FEAS_TOL = 1e-9
_TIE_TOL = 1e-10


@dataclass(frozen=True, eq=False)
class _Problem:
    Phi: np.ndarray  # (M, P) scaled primaries
    phi_scale: float
    Q: np.ndarray  # (P, P)
    C: np.ndarray  # (3, P) scaled XYZ of the primaries
    c_scale: float
    white_Y: float  # Σ_k C_Yk, unscaled
    operators: dict = field(default_factory=dict)  # working set -> (F, U, KKT solve)


def _problem(profile) -> _Problem:
    """The scaled problem of a profile (kept on it: :attr:`DisplayProfile.spectral_problem`)."""
    Phi = profile.primaries.T
    s = float(np.sqrt(np.trace(Phi.T @ Phi) / Phi.shape[1]))
    Phi = Phi / s
    P = Phi.shape[1]
    C = profile.primaries_XYZ().T
    cs = float(np.linalg.norm(C) / np.sqrt(P))
    Q = Phi.T @ Phi + _EPS * np.eye(P)
    return _Problem(Phi, s, Q, C / cs, cs, float(C[1].sum()))


def _targets(t: np.ndarray, profile, prob: _Problem, spectra) -> np.ndarray:
    """q = Φᵀr + εy1 (N, P) in scaled units, r the (scaled) target spectra or the default."""
    y = t[:, 1] / prob.white_Y
    white_q = prob.Phi.sum(axis=1) @ prob.Phi  # Φᵀ(Φ1): the default target, before y
    q_default = y[:, None] * (white_q + _EPS)[None, :]
    if spectra is None:
        return q_default
    v = np.asarray(spectra, float).reshape(-1, prob.Phi.shape[0])
    xyz_v = profile.spectra_to_XYZ(v)
    den = np.einsum("nk,nk->n", xyz_v, xyz_v)
    usable = den > 0
    scale = np.einsum("nk,nk->n", t + profile.black_XYZ(), xyz_v) / np.where(usable, den, 1.0)
    r = (scale[:, None] * v - profile.black[None, :]) / prob.phi_scale
    q = r @ prob.Phi + _EPS * y[:, None]
    return np.where(usable[:, None], q, q_default)


def _operator(prob: _Problem, state: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(free F, upper U, X) for a working set: X solves its reduced KKT system, K X = I.

    One factorisation per working set, cached and applied to all its pixels as a matmul
    (a batched solve with a million right-hand sides is far slower). Singular systems
    (fewer than 3 free drives) get the least-squares (pseudo-)solution.
    """
    if state not in prob.operators:
        st = np.array(state)
        F, U = np.flatnonzero(st == 0), np.flatnonzero(st == 2)
        nf = len(F)
        K = np.zeros((nf + 3, nf + 3))
        K[:nf, :nf] = prob.Q[np.ix_(F, F)]
        K[:nf, nf:] = prob.C[:, F].T
        K[nf:, :nf] = prob.C[:, F]
        eye = np.eye(nf + 3)
        if nf >= 3 and np.linalg.cond(K) < 1e10:
            X = np.linalg.solve(K, eye)
        else:
            X = np.linalg.lstsq(K, eye, rcond=None)[0]
        prob.operators[state] = (F, U, X)
    return prob.operators[state]


def _solve_pattern(prob: _Problem, state: np.ndarray, q: np.ndarray, tc: np.ndarray):
    """Solve with drives fixed where state is 1 (at 0) or 2 (at 1). Returns a (n, P), mu (n, 3)."""
    F, U, X = _operator(prob, tuple(int(x) for x in state))
    nf = len(F)
    rhs = np.empty((len(q), nf + 3))
    rhs[:, :nf] = q[:, F] - prob.Q[np.ix_(F, U)].sum(axis=1)
    rhs[:, nf:] = tc - prob.C[:, U].sum(axis=1)
    sol = rhs @ X.T
    a = np.zeros((len(q), len(state)))
    a[:, U] = 1.0
    a[:, F] = sol[:, :nf]
    return a, sol[:, nf:]


def _solve_grouped(prob, states, q, tc):
    P = states.shape[1]
    codes = states @ (3 ** np.arange(P))
    a, mu = np.empty((len(q), P)), np.empty((len(q), 3))
    uniq, inv = np.unique(codes, return_inverse=True)
    for u in range(len(uniq)):
        sel = inv == u
        a[sel], mu[sel] = _solve_pattern(prob, states[np.argmax(sel)], q[sel], tc[sel])
    return a, mu


def _step(a, d, state):
    """Longest feasible step (≤ 1) along d for the free drives, and the blocking drive/bound."""
    free = state == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.where(free & (d < -_TIE_TOL), a / -d, np.inf)
        hi = np.where(free & (d > _TIE_TOL), (1.0 - a) / d, np.inf)
    ratio = np.minimum(lo, hi)
    k = np.argmin(ratio, axis=1)
    rows = np.arange(len(a))
    return np.minimum(1.0, ratio[rows, k]), k, np.where(lo[rows, k] <= hi[rows, k], 1, 2)


def _active_set(prob: _Problem, q: np.ndarray, tc: np.ndarray, a0: np.ndarray) -> np.ndarray:
    """Primal active-set QP (Nocedal & Wright 2006, alg. 16.3) from a feasible start a0 (n, P).

    Vectorised: pixels sharing a working set (drive fixed at 0, at 1, or free) are solved
    together; each round moves every unsettled pixel to its working-set optimum or to the
    first bound in the way, or frees the bound with the most wrong-signed multiplier.
    """
    a = np.clip(a0, 0.0, 1.0)
    state = np.where(a <= _TIE_TOL, 1, np.where(a >= 1 - _TIE_TOL, 2, 0))
    a = np.where(state == 1, 0.0, np.where(state == 2, 1.0, a))
    todo = np.arange(len(a))
    for _ in range(_MAX_ITER):
        st = state[todo]
        star, mu = _solve_grouped(prob, st, q[todo], tc[todo])
        d = star - a[todo]
        moving = np.abs(d).max(axis=1) > 1e-12
        step, k, bound = _step(a[todo], d, st)
        a[todo[moving]] += step[moving, None] * d[moving]
        blocked = moving & (step < 1.0)
        state[todo[blocked], k[blocked]] = bound[blocked]
        a[todo[blocked], k[blocked]] = np.where(bound[blocked] == 1, 0.0, 1.0)
        g = star @ prob.Q - q[todo] + mu @ prob.C  # = λ_lower − λ_upper on fixed drives
        wrong = np.where(st == 1, -g, np.where(st == 2, g, -np.inf))
        worst = np.argmax(wrong, axis=1)
        wv = wrong[np.arange(len(todo)), worst]
        release = ~moving & (wv > _TIE_TOL)
        state[todo[release], worst[release]] = 0
        todo = todo[moving | release]
        if len(todo) == 0:
            return a
    a[todo] = _enumerate(prob, q[todo], tc[todo])
    return a


def _enumerate(prob: _Problem, q: np.ndarray, tc: np.ndarray) -> np.ndarray:
    """Exact optimum by trying every active set (fallback for pixels the iteration leaves)."""
    P = q.shape[1]
    best = np.full(len(q), np.inf)
    a_best = np.clip(_solve_pattern(prob, np.zeros(P, int), q, tc)[0], 0, 1)
    for state in itertools.product((0, 1, 2), repeat=P):
        a, _ = _solve_pattern(prob, np.array(state), q, tc)
        ok = (np.abs(a @ prob.C.T - tc).max(axis=1) < 1e-7) & np.all(
            (a > -_FEAS_TOL) & (a < 1 + _FEAS_TOL), axis=1
        )
        obj = 0.5 * np.einsum("np,pk,nk->n", a, prob.Q, a) - np.einsum("np,np->n", q, a)
        better = ok & (obj < best)
        best[better], a_best[better] = obj[better], a[better]
    return a_best


def _check_grid(spectra, prob: _Problem) -> None:
    if np.shape(spectra)[-1] != prob.Phi.shape[0]:
        raise SpectralError(
            f"target spectra have {np.shape(spectra)[-1]} samples, the profile's "
            f"grid has {prob.Phi.shape[0]}"
        )


def linear_drive(t: np.ndarray, profile, spectra=None) -> np.ndarray:
    """Linear drives (N, P) of black-subtracted XYZ t (N, 3) (module docstring); not clipped.

    The reference solver: the registry's ``"spectral"`` method is the compiled
    :func:`spectral.display.spectral_fast.linear_drive`, which tests compare with this.

    ``spectra`` : (N, M) target spectra on ``profile.wavelengths`` or None.
    """
    t = np.asarray(t, float).reshape(-1, 3)
    prob = profile.spectral_problem
    if spectra is not None:
        _check_grid(spectra, prob)
    q = _targets(t, profile, prob, spectra)
    tc = t / prob.c_scale
    a, _ = _solve_pattern(prob, np.zeros(profile.n_primaries, int), q, tc)
    inside = profile_zonotope(profile).contains(t)
    bad = inside & np.any((a < -_FEAS_TOL) | (a > 1 + _FEAS_TOL), axis=1)
    if np.any(bad):
        start = np.clip(pyramid_drive(t[bad], profile), 0.0, 1.0)
        # Colours within the in-gamut tolerance but a hair outside are matched at the
        # start's XYZ (≤ INSIDE_TOL away), so every active-set problem is feasible.
        a[bad] = _active_set(prob, q[bad], start @ prob.C.T, start)
    if not np.all(inside):
        a[~inside] = pyramid_drive(t[~inside], profile)
    return a
