"""Matrix switching: the colorimetric conversion, one 3 × 3 matrix per gamut pyramid.

The gamut Z = {Cᵀ a, a ∈ [0, 1]^P} (see :mod:`spectral.display.gamut`) is the union
of pyramids with apex at black, one over each facet of Z that does not contain black.
A facet is a parallelogram v0 + s c_i + u c_j (s, u in [0, 1]) with v0 = Σ_{k∈S} c_k,
S = {k : n·c_k > 0}, n = c_i × c_j (or the opposite side). A colour t in the pyramid
is t = α v0 + β c_i + γ c_j with 0 ≤ β, γ ≤ α ≤ 1, so its drives are
a = α 1_S + β e_i + γ e_j: one 3 × 3 solve with [v0, c_i, c_j] per pyramid.

Degeneracy: generator pairs within ``PARALLEL_SIN`` of parallel (two primaries of
almost the same chromaticity) span no facet and are skipped; a generator k lying
(almost) in a facet's plane is ambiguous, and the facet is emitted with k both in
and out of S, which covers the merged facet. Colours not accepted by any pyramid
(outside the gamut, or in the thin slivers left by the tolerance) take the pyramid
with the least violation of its inequalities; the dispatcher clips to [0, 1].
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from spectral.display.gamut import PARALLEL_SIN, non_parallel_pairs

_ACCEPT_TOL = 1e-9
_MAX_AMBIGUOUS = 4
_CHUNK = 1 << 15


@dataclass(frozen=True, eq=False)
class Pyramids:
    """Facet matrices M (F, 3, 3) (columns v0, c_i, c_j), their solves R (3F, 3) with
    coef_f = R[3f:3f+3] t, and embeddings E (F, P, 3) with a = E_f coef_f."""

    M: np.ndarray
    R: np.ndarray
    E: np.ndarray
    G: np.ndarray  # (3, F) facet normals / facet offset: the gauge t·n/h picks the exit facet


def _facets(C: np.ndarray):
    P = len(C)
    norms = np.linalg.norm(C, axis=1)
    for i, j, n in non_parallel_pairs(C):
        d = (C @ n) / norms
        rest = [k for k in range(P) if k not in (i, j)]
        for sign in (1.0, -1.0):
            pos = [k for k in rest if sign * d[k] > PARALLEL_SIN]
            amb = [k for k in rest if abs(d[k]) <= PARALLEL_SIN][:_MAX_AMBIGUOUS]
            for extra in itertools.chain.from_iterable(
                itertools.combinations(amb, r) for r in range(len(amb) + 1)
            ):
                S = pos + list(extra)
                if S:  # S empty: the facet contains black, no pyramid over it
                    yield i, j, S


def build_pyramids(C: np.ndarray) -> Pyramids:
    """Pyramids of generators C (P, 3); degenerate (singular) ones are dropped."""
    P = len(C)
    Ms, Es = [], []
    for i, j, S in _facets(C):
        e = np.zeros((P, 3))
        e[S, 0], e[i, 1], e[j, 2] = 1.0, 1.0, 1.0
        M = C.T @ e
        if np.linalg.cond(M) < 1e10:
            Ms.append(M)
            Es.append(e)
    M = np.array(Ms)
    # One solve per pyramid against the identity, once per profile, so that every pixel
    # costs one (3F)-column matmul instead of F separate solves.
    R = np.linalg.solve(M, np.broadcast_to(np.eye(3), M.shape)).reshape(-1, 3)
    n = np.cross(M[:, :, 1], M[:, :, 2])  # normal of the facet plane v0 + span(c_i, c_j)
    h = np.einsum("fk,fk->f", n, M[:, :, 0])
    return Pyramids(M, R, np.array(Es), (n / h[:, None]).T)


def profile_pyramids(profile) -> Pyramids:
    """Pyramids of a profile: :attr:`DisplayProfile.pyramids`, computed once per profile."""
    return profile.pyramids


def _violation(coef: np.ndarray) -> np.ndarray:
    a, b, g = coef[..., 0], coef[..., 1], coef[..., 2]
    neg = np.maximum(-a, 0) + np.maximum(-b, 0) + np.maximum(-g, 0)
    return neg + np.maximum(b - a, 0) + np.maximum(g - a, 0)


def linear_drive(t: np.ndarray, profile, spectra=None) -> np.ndarray:
    """Linear drives (N, P) of black-subtracted XYZ t (N, 3); not clipped (``spectra`` unused)."""
    pyr = profile_pyramids(profile)
    out = np.empty((len(t), profile.n_primaries))
    for start in range(0, len(t), _CHUNK):
        out[start : start + _CHUNK] = _solve_chunk(t[start : start + _CHUNK], pyr)
    return out


def _coefficients(t: np.ndarray, pyr: Pyramids, idx: np.ndarray) -> np.ndarray:
    """(α, β, γ) (n, 3) of colours t (n, 3) in pyramids idx (n,)."""
    R = pyr.R.reshape(-1, 3, 3)
    return np.einsum("nij,nj->ni", R[idx], t)


def _slack(c: np.ndarray) -> np.ndarray:
    a, b, g = c[..., 0], c[..., 1], c[..., 2]
    return np.minimum(np.minimum(np.minimum(a, b), g), np.minimum(a - b, a - g))  # ≥ 0 inside


def _solve_chunk(t: np.ndarray, pyr: Pyramids) -> np.ndarray:
    # The ray from black through t leaves the gamut through the facet of largest gauge
    # t·n/h: one small matmul picks the pyramid; the exhaustive test is only a fallback
    # (outside the cone of the primaries, ambiguous facets of near-parallel primaries).
    idx = np.argmax(pyr.G.T @ t.T, axis=0)
    coef = _coefficients(t, pyr, idx)
    bad = _slack(coef) < -_ACCEPT_TOL
    if np.any(bad):
        all_coef = (t[bad] @ pyr.R.T).reshape(-1, len(pyr.M), 3)
        ok = _slack(all_coef) >= -_ACCEPT_TOL
        first = np.argmax(ok, axis=1)
        none = ~ok[np.arange(len(first)), first]
        first[none] = np.argmin(_violation(all_coef[none]), axis=1)
        idx[bad] = first
        coef[bad] = all_coef[np.arange(len(first)), first]
    return np.einsum("npk,nk->np", pyr.E[idx], coef)
