"""Shading: G-buffer angles + materials -> one N-band image per light group.

c_pix = Σ_l s_l V_l c_part(θi_l, φi_l, θo, φo), summed over the lights l of each group
(lights sharing one SPD). The signal stays in camera space; relighting
(:mod:`spectral.relight`) turns it into colour later without coming back here.

Each material is evaluated only on the pixels of its own part that at least one light
reaches (gather, evaluate, scatter), one block of the part's pixels at a time so that
the samples and their (S, N) float64 results stay bounded (the floor covers most of the
image); background pixels stay 0. Every pixel's arithmetic is that of one whole-part
call: its lights are evaluated sample by sample and added in light order.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from spectral.brdf.materials import GreyMaterial, band_matrix
from spectral.core.errors import SpectralError

#: Albedo of the grey used for parts without a material.
DEFAULT_GREY_ALBEDO = 0.5
#: (light, pixel) samples per material evaluation at most: a part's pixels are shaded in
#: blocks of ``CHUNK_SAMPLES // L`` (2^18 samples: 32 MB of float64 results at N = 16).
CHUNK_SAMPLES = 1 << 18


def _material_for(materials, part: int, default):
    if isinstance(materials, Mapping):
        m = materials.get(part)
    else:
        m = materials[part] if 0 <= part < len(materials) else None
    return default if m is None else m


def _default_grey(materials):
    values = materials.values() if isinstance(materials, Mapping) else materials
    for m in values:
        H = None if m is None else band_matrix(m)
        if H is not None:
            return GreyMaterial.from_H(H, DEFAULT_GREY_ALBEDO)
    raise SpectralError(
        "a part has no material and none of the materials exposes a band model (.H) "
        "to build the default grey: pass default=GreyMaterial(...)"
    )


def _check_inputs(
    theta_i, phi_i, theta_o, phi_o, visibility, light_scale, part_id, hit, light_groups
):
    L = len(light_groups)
    shape = np.shape(part_id)
    if len(shape) != 2:
        raise SpectralError(f"part_id must be (H, W), got shape {shape}")
    for name, a in (("theta_o", theta_o), ("phi_o", phi_o), ("hit", hit)):
        if np.shape(a) != shape:
            raise SpectralError(f"{name} must be {shape}, got {np.shape(a)}")
    for name, a in (
        ("theta_i", theta_i),
        ("phi_i", phi_i),
        ("visibility", visibility),
        ("light_scale", light_scale),
    ):
        if np.shape(a) != (L, *shape):
            raise SpectralError(f"{name} must be (L={L}, H, W) = {(L, *shape)}, got {np.shape(a)}")
    return L, shape


def shade(
    theta_i,
    phi_i,
    theta_o,
    phi_o,
    visibility,
    light_scale,
    part_id,
    hit,
    materials: Sequence | Mapping,
    light_groups: Sequence[str],
    *,
    default=None,
    on_evaluate: Callable | None = None,
    chunk: int = CHUNK_SAMPLES,
) -> dict[str, np.ndarray]:
    """Band images per light group from G-buffer arrays.

    Parameters
    ----------
    theta_i, phi_i : (L, H, W) radians, direction to each light in the local frame.
    theta_o, phi_o : (H, W) radians, direction to the eye.
    visibility : (L, H, W), 0 shadowed .. 1 lit.
    light_scale : (L, H, W), scalar intensity s_l of each light at the pixel.
    part_id : (H, W) int, index into ``materials`` (-1 on misses).
    hit : (H, W) bool.
    materials : sequence or dict part id -> :class:`spectral.brdf.materials.Material`;
        None or a missing id means ``default``.
    light_groups : (L,) group name of each light.
    default : material for parts without one; None builds a 50 % grey from the
        band model of the first material that exposes one.
    on_evaluate : optional callback ``(part, material, n_samples)`` after each evaluation.
    chunk : samples per evaluation at most (pixel blocks of ``max(1, chunk // L)``); the
        images do not depend on it.

    Returns
    -------
    {group: (H, W, N) float32}, zero where nothing is hit or lit.
    """
    L, shape = _check_inputs(
        theta_i, phi_i, theta_o, phi_o, visibility, light_scale, part_id, hit, light_groups
    )
    pid = np.asarray(part_id).reshape(-1)
    hit_flat = np.asarray(hit, bool).reshape(-1)
    flat = {
        k: np.asarray(a).reshape(L, -1)
        for k, a in (("ti", theta_i), ("pi", phi_i), ("vis", visibility), ("s", light_scale))
    }
    to, po = np.asarray(theta_o).reshape(-1), np.asarray(phi_o).reshape(-1)
    groups = list(dict.fromkeys(light_groups))
    out: dict[str, np.ndarray] = {}
    n_bands = None
    parts = _part_ids(pid[hit_flat]) if L else []
    block = max(1, int(chunk) // max(L, 1))
    for part in parts:
        pix, material = _part_pixels(int(part), pid, hit_flat), None
        for start in range(0, pix.size, block):
            lit_l, p, ti, pi, to_p, po_p, w = _lit_samples(pix[start:start + block], flat, to, po)
            if lit_l.size == 0:
                continue
            if material is None:
                material = _material_for(materials, int(part), default)
            if material is None:
                default = material = _default_grey(materials)
            c = np.asarray(material.evaluate(ti, pi, to_p, po_p))
            if on_evaluate is not None:
                on_evaluate(int(part), material, p.size)
            n_bands = _check_bands(c, p.size, n_bands, part)
            if not out:
                out = {g: np.zeros((pid.size, n_bands), np.float32) for g in groups}
            _scatter(out, c, w, p, lit_l, light_groups)
            del c, lit_l, p, ti, pi, to_p, po_p, w  # before the next block's gather
    if not out:
        n = _guess_bands(materials, default)
        out = {g: np.zeros((pid.size, n), np.float32) for g in groups}
    return {g: a.reshape(shape + (a.shape[1],)) for g, a in out.items()}


def _part_pixels(part: int, pid, hit) -> np.ndarray:
    """Flat indices (int64, ascending) of the hit pixels of ``part``."""
    from spectral.render import kernels

    if not kernels.AVAILABLE:
        return np.flatnonzero(hit & (pid == part))
    pix = np.empty(pid.size, np.int64)
    return pix[:kernels.part_pixels(pid, hit, part, pix)].copy()  # not the whole image's buffer


def _lit_samples(pix, flat: dict, to, po) -> tuple:
    """The (light, pixel) samples of pixels ``pix`` that the light reaches (visibility > 0),
    light-major then pixel order, and their angles and weights s·V (float32).

    Returns lit_l, p (int64), θi, φi, θo, φo (the G-buffer's dtypes) and w, each (S,).
    The compiled path makes the same arrays in two passes instead of ~10 gathers.
    """
    from spectral.render import kernels

    if not kernels.AVAILABLE:
        lit_l, lit_k = np.nonzero(flat["vis"][:, pix] > 0)
        p = pix[lit_k]
        w = (flat["s"][lit_l, p] * flat["vis"][lit_l, p]).astype(np.float32)
        return lit_l, p, flat["ti"][lit_l, p], flat["pi"][lit_l, p], to[p], po[p], w
    n = kernels.count_lit(pix, flat["vis"])
    lit_l, p = np.empty(n, np.int64), np.empty(n, np.int64)
    angles = tuple(np.empty(n, a.dtype) for a in (flat["ti"], flat["pi"], to, po))
    w = np.empty(n, np.float32)
    kernels.gather_lit(pix, flat["vis"], flat["s"], flat["ti"], flat["pi"], to, po, lit_l, p,
                       *angles, w)
    return (lit_l, p, *angles, w)


def _part_ids(ids: np.ndarray) -> np.ndarray:
    """Distinct part ids present (bincount: a linear pass, no sort, for ids ≥ 0)."""
    if ids.size == 0:
        return ids
    return np.flatnonzero(np.bincount(ids)) if ids.min() >= 0 else np.unique(ids)


def _check_bands(c: np.ndarray, n: int, n_bands, part) -> int:
    if c.ndim != 2 or c.shape[0] != n:
        raise SpectralError(f"part {part}: material returned shape {c.shape}, expected ({n}, N)")
    if n_bands is not None and c.shape[1] != n_bands:
        raise SpectralError(f"part {part}: material has {c.shape[1]} bands, others have {n_bands}")
    return c.shape[1]


def _scatter(out, c, w, p, lit_l, light_groups) -> None:
    """Put w·c into each light's group image (float32).

    Within one light every pixel occurs once, and parts own disjoint pixels, so the
    first light of a group for this part assigns and later ones add (no np.add.at).
    """
    from spectral.render import kernels

    lights = np.flatnonzero(np.bincount(lit_l))
    written = set()
    for l in lights:
        sel = slice(None) if lights.size == 1 else np.flatnonzero(lit_l == l)
        group = light_groups[l]
        add = group in written
        written.add(group)
        if kernels.AVAILABLE:
            w_l = np.ascontiguousarray(w[sel], dtype=np.float32)
            kernels.run_blocks(kernels.scatter_rows, w_l.size, np.ascontiguousarray(c[sel]), w_l,
                               np.ascontiguousarray(p[sel]), out[group], add)
            continue
        contrib = np.multiply(c[sel], w[sel, None], dtype=np.float32)
        if add:
            out[group][p[sel]] += contrib
        else:
            out[group][p[sel]] = contrib


def _guess_bands(materials, default) -> int:
    values = list(materials.values() if isinstance(materials, Mapping) else materials) + [default]
    for m in values:
        if m is not None:
            return int(m.n_bands)
    raise SpectralError("cannot tell the number of bands: no material given")
