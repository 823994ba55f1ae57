"""The spectral method's display of a render's hit pixels, fused into one compiled pass.

What :func:`spectral.display.methods.XYZ_to_linear_drives` followed by the inverse tone
response and the float32 soft proof compute for a renderer's hit pixels
(``app.core.stages.display``), in one pass over blocks of pixels: the projections of the
band images (``pixel_kernels.project_hits``, or given rows), the gamut test, the solve,
the clip, the inverse gamma, the soft proof ``black + a @ primaries_XYZ`` and the sRGB
encode, written straight into the full-frame outputs. No (K, P + 3) or (K, P)
temporaries, no second gamut test, no scatter.

Why it is exact
---------------
For a colour inside the gamut the problem of :mod:`spectral.display.spectral_method` with
every drive free is one linear map of (target term w, XYZ t), per profile
(:func:`_linear_part`, from the reference's own KKT solve): where its drives lie in
[0, 1] no bound is active and they are the optimum (99.4 % of the soap box's pixels).
Inside with a bound active, the pixel gets the primal-dual rounds of
:mod:`spectral.display.spectral_fast` (its per-pixel functions, inlined). Outside the
gamut, the pixels are mapped (``gamut._map_points``, as ``map_lab_neutral``) and shown by
a second pass; not finite or unsettled, the general path on those rows only (every step
of it is per pixel, so the rows get what the whole image would), then the same finishing.
The float32 signals equal the general path's but for 1 ulp (the inverse gamma's
polynomial, the solve's rounding).

Only for tone responses of kind ``"gamma"`` (:func:`supports`); the caller uses the
general path otherwise.
"""

from __future__ import annotations

import functools

import numpy as np

from spectral.core import colorimetry
from spectral.display import spectral_fast
from spectral.display.gamut import _map_points, in_gamut
from spectral.display.methods import _SNAP, XYZ_to_linear_drives
from spectral.display.spectral_method import _FEAS_TOL
from spectral.render import pixel_kernels

try:  # numba is a declared dependency; without it the caller uses the general path
    import numba
except ImportError:  # pragma: no cover
    numba = None

_BLOCK = 2048
#: degree of the polynomial of m ** (1/γ) on the mantissa (:func:`inverse_gamma_tables`)
_POW_DEGREE = 10
_POW_OCTAVES = 32
#: rounds tried from a neighbour's working set before the cold start (all drives free)
_WARM_ROUNDS = 3
#: status of a hit pixel after the fused pass: shown, or left to the general path
DONE, LEFT = 0, 1


def supports(profile) -> bool:
    """True when :func:`show_hits` can display through ``profile`` (gamma tone, numba)."""
    return numba is not None and profile.tone.kind == "gamma"


def _block_projection(bands, Bs, proj, from_rows, lo, n, index, x, pj):
    """The projections pj (P + 3, n) of pixels lo … lo + n − 1: rows proj[lo + r] if
    ``from_rows``, else Σ_g bands[g][index[lo + r]] @ Bs[g] (as
    ``pixel_kernels.project_hits``; bands a tuple of (H·W, N) float32 images, Bs (G, N, P + 3))
    with the pixels innermost (vectorised); x (N, n) scratch."""
    C = pj.shape[0]
    if from_rows:
        for j in range(C):
            for r in range(n):
                pj[j, r] = proj[lo + r, j]
        return
    for j in range(C):
        for r in range(n):
            pj[j, r] = 0.0
    for g in range(len(bands)):
        bg = bands[g]
        for i in range(bg.shape[1]):
            xi = x[i]
            for r in range(n):
                xi[r] = bg[index[lo + r], i]
        for j in range(C):
            pjj = pj[j]
            for i in range(bg.shape[1]):
                b, xi = Bs[g, i, j], x[i]
                for r in range(n):
                    pjj[r] += b * xi[r]


def _block_drives(XYZ, pj, lo, n, lin, zN, zoff, t, a, ok, w, scale, y, fit):
    """The all-free drives a (P, n) of pixels lo … lo + n − 1 and ok (n,): inside the gamut
    and those drives within [0, 1] (then they are the optimum: no bound is active).

    Pixels innermost (vectorised): t (3, n) black-subtracted XYZ; the gamut's slab tests
    as ``Zonotope.contains``; the target scale of :func:`spectral_fast._pixel_targets`; a =
    Aq w + At t (:func:`_linear_part`), w the pixel's target term. Scratch: w (P, n), scale,
    y (n,) float64, fit (n,) bool.
    """
    P = a.shape[0]
    for m in range(3):
        for r in range(n):
            t[m, r] = np.float64(XYZ[lo + r, m]) - lin[P + 3, m]
    for r in range(n):
        ok[r] = True
    for f in range(zN.shape[0]):
        for r in range(n):
            h = zN[f, 0] * t[0, r] + zN[f, 1] * t[1, r] + zN[f, 2] * t[2, r] - zoff[f]
            ok[r] &= abs(h) <= 1.0  # NaN is outside, as Zonotope.contains
    s2, white_Y = lin[P, 0], lin[P, 1]
    for r in range(n):
        den, num = 0.0, 0.0
        for m in range(3):
            x = pj[P + m, r]
            den += x * x
            num += (t[m, r] + lin[P + 3, m]) * x
        fit[r] = den > 0
        scale[r] = num / den if den > 0 else 0.0
        y[r] = t[1, r] / white_Y
    for j in range(P):  # w_j: the fitted target's term, or the default target's
        bq, wq = lin[P + 2, j], lin[P + 1, j]
        for r in range(n):
            w[j, r] = (scale[r] * pj[j, r] - bq) / s2 if fit[r] else y[r] * wq
    for k in range(P):
        for r in range(n):
            a[k, r] = lin[k, P] * t[0, r] + lin[k, P + 1] * t[1, r] + lin[k, P + 2] * t[2, r]
        for j in range(P):
            c = lin[k, j]
            for r in range(n):
                a[k, r] += c * w[j, r]
    for k in range(P):
        for r in range(n):
            ok[r] &= (a[k, r] >= -_FEAS_TOL) & (a[k, r] <= 1.0 + _FEAS_TOL)


def _block_finish(a, n, index, lo, pow_coef, pow_scale, black, prim, M, lut, signals, srgb, ok,
                  v32, sig, g):
    """Pixels r < n with ok[r]: drives a (P, n) -> clip, snap, float32 -> signals[index[lo + r]]
    (inverse gamma) and srgb (soft proof black + a @ prim through the sRGB encode), as
    ``XYZ_to_linear_drives``' clip, ``ToneResponse.to_signals`` and ``stages.display``."""
    P = a.shape[0]
    top = lut.size - 1
    for k in range(P):
        for r in range(n):
            v = min(max(a[k, r], 0.0), 1.0)
            v = 0.0 if v < _SNAP else (1.0 if v > 1.0 - _SNAP else v)
            v32[k, r] = np.float32(v)
    bits = v32.view(np.int32)
    top_octave = pow_scale.shape[1] - 1
    for k in range(P):  # v32 ** (1/γ_k) (inverse_gamma_tables): Horner on the mantissa, vectorised
        c0, c1, c2, c3, c4, c5 = pow_coef[k, 0], pow_coef[k, 1], pow_coef[k, 2], pow_coef[k, 3], \
            pow_coef[k, 4], pow_coef[k, 5]
        c6, c7, c8, c9, c10 = pow_coef[k, 6], pow_coef[k, 7], pow_coef[k, 8], pow_coef[k, 9], \
            pow_coef[k, 10]
        bk = bits[k]
        for r in range(n):
            u = np.float64(bk[r] & 0x7FFFFF) * 2.0**-22 - 1.0  # 2m − 3, m the mantissa in [1, 2)
            g[r] = (((((((((c0 * u + c1) * u + c2) * u + c3) * u + c4) * u + c5) * u + c6) * u + c7)
                     * u + c8) * u + c9) * u + c10
        for r in range(n):  # times 2^(−e/γ) of the binary exponent −e; 0 stays 0
            e = min(max(127 - (bk[r] >> 23), 0), top_octave)
            sig[k, r] = np.float32(g[r] * pow_scale[k, e]) if bk[r] != 0 else np.float32(0.0)
    for r in range(n):
        if not ok[r]:
            continue
        p = index[lo + r]
        sx, sy, sz = np.float32(0.0), np.float32(0.0), np.float32(0.0)
        for k in range(P):
            signals[p, k] = sig[k, r]
            sx += v32[k, r] * prim[k, 0]
            sy += v32[k, r] * prim[k, 1]
            sz += v32[k, r] * prim[k, 2]
        pixel_kernels._srgb8_pixel(black[0] + sx, black[1] + sy, black[2] + sz, M, lut, top, srgb, p)


def _show_kernel(XYZ, bands, Bs, proj, from_rows, index, lin, zN, zoff, consts, A, d, free, nfree, exact, Q,
                 C, pow_coef, pow_scale, black, prim, M, lut, signals, srgb, status):
    """Per hit pixel k: solve and finish (module docstring), or status[k] = LEFT.

    XYZ (K, 3) rows in ``index`` order; the projections from band images and matrices
    (bands, Bs) or given as rows proj (K, P + 3) (:func:`_block_projection`); signals
    (H·W, P) float32 and srgb (H·W, 3) uint8 full frames, written at ``index`` only.
    Blocks of pixels: the all-free drives vectorised (:func:`_block_drives`), the
    primal-dual rounds of ``spectral_fast`` for the pixels inside with a bound active.
    """
    K, P = index.size, lin.shape[0] - 4
    N = Bs.shape[1]
    n_blocks = (K + _BLOCK - 1) // _BLOCK
    for b in numba.prange(n_blocks):
        lo = b * _BLOCK
        n = min(K, lo + _BLOCK) - lo
        t, a, ok = np.empty((3, _BLOCK)), np.empty((P, _BLOCK)), np.empty(_BLOCK, np.bool_)
        v32, sig = np.empty((P, _BLOCK), np.float32), np.empty((P, _BLOCK), np.float32)
        q, tc, a1 = np.empty((1, P)), np.empty((1, 3)), np.empty((1, P))
        st, sol, t1, row = np.zeros(P, np.int64), np.zeros(P + 3), np.empty(3), np.empty((1, P + 3))
        warm = np.zeros(P, np.int64)
        pj = np.empty((P + 3, _BLOCK))
        _block_projection(bands, Bs, proj, from_rows, lo, n, index, np.empty((N, _BLOCK)), pj)
        _block_drives(XYZ, pj, lo, n, lin, zN, zoff, t, a, ok, np.empty((P, _BLOCK)),
                      np.empty(_BLOCK), np.empty(_BLOCK), np.empty(_BLOCK, np.bool_))
        for r in range(n):
            status[lo + r] = DONE if ok[r] else LEFT
            if ok[r] or not spectral_fast._pixel_inside(t[0, r], t[1, r], t[2, r], zN, zoff):
                continue  # done, or outside (or not finite): the gamut mapping
            for m in range(3):
                t1[m] = t[m, r]
            for j in range(P + 3):
                row[0, j] = pj[j, r]
            spectral_fast._pixel_targets(t1, 0, row, True, consts, q, tc, 0)
            # warm start from the last solved pixel's working set (neighbours mostly share it:
            # one verifying round instead of 2-3); the optimum is unique, so a start that
            # settles gives the same drives; one that does not falls back to the cold start
            for k in range(P):
                st[k] = warm[k]
            settled = spectral_fast._solve_rounds(0, q, tc, A, d, free, nfree, exact, Q, C, a1, st,
                                                  sol, _WARM_ROUNDS)
            if not settled:
                settled = spectral_fast._solve_pixel(0, q, tc, A, d, free, nfree, exact, Q, C, a1, st,
                                                     sol)
            if settled:
                for k in range(P):
                    warm[k] = st[k]
                for k in range(P):
                    a[k, r] = a1[0, k]
                ok[r] = True
                status[lo + r] = DONE
        _block_finish(a, n, index, lo, pow_coef, pow_scale, black, prim, M, lut, signals, srgb, ok,
                      v32, sig, np.empty(_BLOCK))


def _finish_kernel(a, index, pow_coef, pow_scale, black, prim, M, lut, signals, srgb):
    """:func:`_block_finish` for rows a (n, P) float64 at flat pixels ``index`` (n,)."""
    n, P = a.shape
    _block_finish(np.ascontiguousarray(a.T), n, index, 0, pow_coef, pow_scale, black, prim, M, lut,
                  signals, srgb, np.ones(n, np.bool_), np.empty((P, n), np.float32),
                  np.empty((P, n), np.float32), np.empty(n))


if numba is not None:
    _block_projection = numba.njit(nogil=True, cache=True)(_block_projection)
    _block_drives = numba.njit(nogil=True, cache=True)(_block_drives)
    _block_finish = numba.njit(nogil=True, cache=True)(_block_finish)
    # one block or less (the pixels left by the first pass): the serial twin, the same code
    # without a thread-pool wake-up (milliseconds on a loaded machine)
    _show_kernel_serial = numba.njit(nogil=True, cache=True)(_show_kernel)
    _show_kernel = numba.njit(parallel=True, nogil=True, cache=True)(_show_kernel)
    _finish_kernel = numba.njit(nogil=True, cache=True)(_finish_kernel)


def _linear_part(profile) -> np.ndarray:
    """The all-free solve as one (P + 4, max(P, 3) + 3) matrix ``lin`` (:func:`_block_drives`).

    Rows 0 … P − 1: drives a = Aq w + At t, Aq (P, P) in columns 0 … P − 1, At (P, 3) in
    columns P … P + 2; with the targets q = w + ε y 1 and tc = t / c_scale of
    :func:`spectral_fast._pixel_targets`, Aq and the KKT inverse's blocks give At =
    A_t / c_scale + ε (Aq 1) ⊗ e_Y / white_Y. Row P: (phi_scale², white_Y); P + 1: white_q;
    P + 2: black_q; P + 3: black XYZ.
    """
    prob = profile.spectral_problem
    P = profile.n_primaries
    A = spectral_fast._tables(prob)[0][0]  # working set 0: every drive free
    consts = spectral_fast._constants(profile, prob)
    white_Y, eps, s2, cs = consts[2, :4]
    lin = np.zeros((P + 4, max(P, 3) + 3))
    lin[:P, :P] = A[:P, :P]
    lin[:P, P:P + 3] = A[:P, P:] / cs
    lin[:P, P + 1] += eps * A[:P, :P].sum(axis=1) / white_Y
    lin[P, :2] = s2, white_Y
    lin[P + 1, :P], lin[P + 2, :P], lin[P + 3, :3] = consts[0, :P], consts[1, :P], consts[3, :3]
    return lin


@functools.lru_cache(maxsize=8)
def inverse_gamma_tables(gamma: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(coefficients (P, D + 1), octave scales (P, 32)): x ** (1/γ_k) of float32 drives x.

    x = m · 2^−e (m in [1, 2)) gives x^g = m^g · 2^(−e·g): a Chebyshev interpolant of m^g
    in u = 2m − 3 (power basis, highest degree first, for Horner) and the table 2^(−e·g),
    g = 1/γ in float32 as ``ToneResponse.to_signals`` takes it. Relative error 1e-10 in
    float64: the float32 result is powf's but for 1 ulp on ~0.06 % of drives (powf itself
    is not correctly rounded there); drives below SNAP = 1e-9 > 2^−30 are 0.
    """
    from numpy.polynomial import chebyshev

    assert _POW_DEGREE == 10  # _block_finish's Horner is written out for degree 10

    g = (1.0 / np.asarray(gamma, np.float32)).astype(float)
    coef = np.array([chebyshev.cheb2poly(chebyshev.chebinterpolate(
        lambda u, e=e: ((u + 3.0) / 2.0) ** e, _POW_DEGREE))[::-1] for e in g])
    return coef, 2.0 ** (-np.arange(_POW_OCTAVES)[None, :] * g[:, None])


def _finishing(profile) -> tuple:
    """(:func:`inverse_gamma_tables`, black XYZ (3,), primaries' XYZ (P, 3), XYZ -> linear
    sRGB / 100, encode LUT): float32 but the tables, as the general path's tone and soft proof."""
    black = profile.black_XYZ().astype(np.float32)
    prim = np.ascontiguousarray(profile.primaries_XYZ(), np.float32)
    M = np.ascontiguousarray(colorimetry.XYZ_to_RGB_matrix("sRGB") / 100.0, dtype=np.float32)
    return (*inverse_gamma_tables(profile.tone.gamma), black, prim, M, colorimetry._encode_lut())


def show_hits(XYZ: np.ndarray, hit: np.ndarray, index: np.ndarray, profile, *,
              projected: np.ndarray | None = None, bands: dict | None = None,
              matrices: dict | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The spectral method's display of the hit pixels (module docstring).

    Parameters
    ----------
    XYZ : (K, 3) the hit pixels' XYZ (0–100 scale), in ``index`` order.
    hit : (H, W) bool; index (K,) the flat indices of its True pixels.
    profile : a ``DisplayProfile`` with :func:`supports`.
    projected : (K, P + 3) the pixels' target spectra projected
        (``spectral_fast.target_projection``), or
    bands, matrices : {group: (H, W, N) band images} and {group: (N, P + 3)}: the same
        projections as ``pixel_kernels.project_hits(bands, matrices, hit, index)``,
        computed in the pass (no (K, P + 3) rows).

    Returns
    -------
    srgb (H, W, 3) uint8 soft proof, signals (H, W, P) float32 drive signals, gamut mask
    (H, W) bool (outside the gamut or not finite); zero/False off the hit pixels.
    """
    P = profile.n_primaries
    rows = np.ascontiguousarray(XYZ, np.float32)
    signals = np.zeros((hit.size, P), np.float32)
    srgb = np.zeros((hit.size, 3), np.uint8)
    mask = np.zeros(hit.size, bool)
    finishing, lin = _finishing(profile), _linear_part(profile)
    consts, zN, zoff, *solver = spectral_fast.kernel_inputs(profile)

    no_images = (np.zeros((1, 1), np.float32),), np.zeros((1, 1, P + 3))  # rows given instead

    def shown(X, idx, images, Bs, proj) -> np.ndarray:
        """One pass over rows X (n, 3): positions (m,) of the rows it left."""
        status = np.empty(len(idx), np.uint8)
        from_rows = images is None
        images, Bs = no_images if from_rows else (images, Bs)
        kernel = _show_kernel if len(idx) > _BLOCK else _show_kernel_serial
        kernel(X, images, Bs, proj, from_rows, idx, lin, zN, zoff, consts, *solver,
                     *finishing, signals, srgb, status)
        return np.flatnonzero(status)

    if bands is not None:
        images = tuple(np.ascontiguousarray(b, np.float32).reshape(hit.size, -1) for b in bands.values())
        Bs = np.stack([np.asarray(matrices[g], np.float64) for g in bands])
        left = shown(rows, index, images, Bs, np.zeros((1, P + 3)))

        def proj_of(sel):
            return pixel_kernels.project_hits(bands, matrices, hit, index[sel])
    else:
        proj = np.ascontiguousarray(projected, np.float64)
        left = shown(rows, index, None, None, proj)

        def proj_of(sel):
            return proj[sel]
    if left.size:  # outside the gamut: mapped as map_lab_neutral does, then the same pass
        X, proj_left = rows[left].astype(float), proj_of(left)
        outside = np.isfinite(X).all(axis=1) & ~in_gamut(X, profile)
        X[outside] = _map_points(X[outside], profile)
        mask[index[left[outside]]] = True
        rest = shown(X, index[left], None, None, proj_left)
        left, proj_left = left[rest], proj_left[rest]
    if left.size:  # not finite, or unsettled: the general path
        a, mask_left = XYZ_to_linear_drives(rows[left], profile, "spectral",
                                            projected_spectra=proj_left)
        mask[index[left]] = mask_left
        _finish_kernel(a, index[left], *finishing, signals, srgb)
    return (srgb.reshape(hit.shape + (3,)), signals.reshape(hit.shape + (P,)),
            mask.reshape(hit.shape))
