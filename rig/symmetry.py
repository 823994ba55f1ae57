"""Mirror symmetries of a sample's BRDF: which grid cells are the same measurement.

Woven, satin and brushed samples are *orthotropic*: their BRDF does not change when both
directions are mirrored about the tangent ``u`` axis (sample x: ``y -> -y``, φ -> −φ) or
about the bitangent ``v`` axis (``x -> -x``, φ -> π − φ); the two together are the half
turn about the normal (φ -> φ + π). Each element below is a diagonal map of sample-frame
vectors, so they commute, are their own inverses and compose by multiplying signs.

A plan that assumes a symmetry measures one configuration per orbit (the *fundamental
domain*) and a few *verification* poses from the mirrored domain, which the reduction
compares with their mirrored counterparts (:func:`symmetry_error`): the reduction is
checked, not assumed.

Keys: a configuration (wi, wo) is the row of its rounded vectors (6 numbers); with
reciprocity the pair is put in a fixed order first; with a symmetry the key is the
lexicographically smallest key over the orbit. Equal keys = the same measurement.
"""

from __future__ import annotations

import warnings

import numpy as np

from rig.errors import RigError, RigWarning
from rig.kinematics import (
    DEFAULT_GEOMETRY,
    angles_to_vectors,
    sample_to_stage_angles,
    vectors_to_angles,
)

#: element name -> sign of (x, y, z) in the sample frame
ELEMENTS = {"identity": (1, 1, 1), "mirror_u": (1, -1, 1), "mirror_v": (-1, 1, 1),
            "rot180": (-1, -1, 1)}
#: element name -> code stored in :attr:`rig.plan.Plan.cell_mirror` and the checks
CODES = {name: k for k, name in enumerate(ELEMENTS)}
#: symmetry name -> the non-identity elements it implies
SYMMETRIES = {"none": (), "mirror_u": ("mirror_u",), "mirror_v": ("mirror_v",),
              "orthotropic": ("mirror_u", "mirror_v", "rot180")}
#: one character per cell source in the material's provenance (``cell_source``)
SOURCE_CHARS = {-1: "n", 0: ".", 1: "u", 2: "v", 3: "r"}
#: a verification is "above the noise" when the rms of (difference / its noise) exceeds this
Z_RMS_LIMIT = 3.0
KEY_DECIMALS = 6


def group(symmetry: str) -> tuple[str, ...]:
    """Element names of a symmetry, identity first (:data:`SYMMETRIES`)."""
    if symmetry not in SYMMETRIES:
        raise RigError(f"symmetry must be one of {sorted(SYMMETRIES)}, got {symmetry!r}")
    return ("identity", *SYMMETRIES[symmetry])


def transform(element: str, v: np.ndarray) -> np.ndarray:
    """Vectors (..., 3) mapped by a symmetry element."""
    return np.asarray(v, float) * np.asarray(ELEMENTS[element], float)


def compose(code_a, code_b) -> np.ndarray:
    """Code of the element ``a ∘ b`` (diagonal maps: the product of the signs)."""
    signs = np.array(list(ELEMENTS.values()))
    prod = signs[np.asarray(code_a)] * signs[np.asarray(code_b)]
    return np.argmax(np.all(prod[..., None, :] == signs, axis=-1), axis=-1)


def lex_less(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise lexicographic ``u <= v`` of rounded rows (n, k): a stable order of pairs."""
    u, v = _rounded(u), _rounded(v)
    out = np.ones(len(u), bool)
    decided = np.zeros(len(u), bool)
    for k in range(u.shape[1]):
        lt, gt = (u[:, k] < v[:, k]) & ~decided, (u[:, k] > v[:, k]) & ~decided
        out[gt] = False
        decided |= lt | gt
    return out


def _rounded(a: np.ndarray) -> np.ndarray:
    return np.round(a, KEY_DECIMALS) + 0.0          # + 0.0 folds -0.0 into 0.0


def pair_keys(wi: np.ndarray, wo: np.ndarray, reciprocal: bool) -> np.ndarray:
    """Keys (n, 6) of configurations (wi, wo) (n, 3); reciprocal pairs share a key."""
    a, b = wi, wo
    if reciprocal:
        first = lex_less(wi, wo)
        a, b = np.where(first[:, None], wi, wo), np.where(first[:, None], wo, wi)
    return _rounded(np.hstack([a, b]))


def canonical_keys(wi, wo, symmetry: str, reciprocal: bool) -> tuple[np.ndarray, np.ndarray]:
    """Orbit keys (n, 6) of configurations under a symmetry, and the code (n,) of the element
    taking each configuration to its key (the smallest key of the orbit)."""
    names = group(symmetry)
    keys = np.stack([pair_keys(transform(g, wi), transform(g, wo), reciprocal) for g in names])
    best = np.zeros(len(wi), int)
    for k in range(1, len(names)):
        better = ~lex_less(keys[best, np.arange(len(wi))], keys[k])
        best[better] = k
    codes = np.array([CODES[g] for g in names])[best]
    return keys[best, np.arange(len(wi))], codes


def half_angle(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """Angle (radians) of the half vector from the normal: 0 at the specular peak."""
    h = wi + wo
    return np.arctan2(np.hypot(h[..., 0], h[..., 1]), h[..., 2])


def pick_checks(wi, wo, codes_allowed, n_verify: int, reachable) -> tuple[np.ndarray, ...]:
    """Verification candidates: ``n_verify`` (pose, element) pairs, shared among elements.

    Parameters
    ----------
    wi, wo : (P, 3) directions of the measured poses
    codes_allowed : element codes to verify (non-identity)
    reachable : callable (wi, wo) -> bool (n,), whether the mirrored pose can be measured

    Returns
    -------
    pose, code : int arrays (V,), the pose and the element mapping it to its check pose.
    Candidates are poses whose image is another configuration (not a fixed point), spread
    over the half angle with a bias towards the specular peak, where anisotropy shows.
    """
    poses, codes = [], []
    shares = np.diff(np.linspace(0, n_verify, len(codes_allowed) + 1).round().astype(int))
    own = pair_keys(wi, wo, True)
    for code, share in zip(codes_allowed, shares, strict=True):
        g = list(ELEMENTS)[code]
        mwi, mwo = transform(g, wi), transform(g, wo)
        moved = np.any(pair_keys(mwi, mwo, True) != own, axis=1)
        ok = np.flatnonzero(moved & reachable(mwi, mwo))
        if ok.size == 0 or share == 0:
            continue
        ranked = ok[np.argsort(half_angle(wi[ok], wo[ok]), kind="stable")]
        picks = np.unique((np.linspace(0.0, 1.0, min(share, ok.size)) ** 2
                           * (ok.size - 1)).round().astype(int))
        poses.append(ranked[picks])
        codes.append(np.full(picks.size, code))
    if not poses:
        return np.zeros(0, int), np.zeros(0, int)
    return np.concatenate(poses), np.concatenate(codes)


def mirror_codes(wi, wo, reciprocal: bool, codes, cell_pose, pose_rep) -> np.ndarray:
    """Code (n,) of the element mapping each cell's pose onto the cell: 0 when the pose is
    the cell or its reciprocal (tested directly: a pose may be a fixed point of an element).

    wi, wo : (n, 3) cell directions; codes : (n,) from :func:`canonical_keys`;
    cell_pose : (n,) pose per cell (-1: none); pose_rep : (P,) representative cell per pose
    """
    out = np.zeros(len(cell_pose), int)
    hit = np.flatnonzero(np.asarray(cell_pose) >= 0)
    rep = np.asarray(pose_rep)[np.asarray(cell_pose)[hit]]
    own = pair_keys(wi, wo, reciprocal)
    direct = np.all(own[hit] == own[rep], axis=1)
    out[hit] = np.where(direct, 0, compose(codes[hit], codes[rep]))
    return out


def add_checks(angles, stages, symmetry: str, n_verify: int, geometry=DEFAULT_GEOMETRY):
    """Poses plus verification poses (mirror images of chosen poses, :func:`pick_checks`).

    angles : (P, 4) radians; stages : (P, 4) degrees. Returns the extended angles and
    stages and the checks (V, 3): (verification pose, its reference pose, element code).
    """
    wi = angles_to_vectors(angles[:, 0], angles[:, 1])
    wo = angles_to_vectors(angles[:, 2], angles[:, 3])

    def reachable(a, b):
        return sample_to_stage_angles(*vectors_to_angles(a), *vectors_to_angles(b), geometry)[1]

    allowed = [CODES[g] for g in group(symmetry)[1:]]
    ref, code = pick_checks(wi, wo, allowed, n_verify, reachable) if n_verify > 0 else ([], [])
    if len(ref) == 0:
        return angles, stages, np.zeros((0, 3), int)
    signs = np.array(list(ELEMENTS.values()), float)[code]
    mwi, mwo = wi[ref] * signs, wo[ref] * signs
    new_angles = np.stack([*vectors_to_angles(mwi), *vectors_to_angles(mwo)], axis=1)
    new_stages, _ = sample_to_stage_angles(*new_angles.T, geometry)
    pose = len(angles) + np.arange(len(ref))
    return (np.vstack([angles, new_angles]), np.vstack([stages, new_stages]),
            np.stack([pose, ref, code], axis=1))


def assign_checked_cells(wi, wo, reciprocal, cell_pose, cell_mirror, angles, checks) -> None:
    """Cells that a verification pose measured take that measurement (arrays changed in
    place): a measured sample is never replaced by a mirrored copy."""
    own = pair_keys(wi, wo, reciprocal)
    v = checks[:, 0]
    vkeys = pair_keys(angles_to_vectors(angles[v, 0], angles[v, 1]),
                      angles_to_vectors(angles[v, 2], angles[v, 3]), reciprocal)
    for pose, key in zip(v, vkeys, strict=True):
        same = (cell_pose >= 0) & np.all(own == key, axis=1)
        cell_pose[same], cell_mirror[same] = pose, 0


def symmetry_error(values: np.ndarray, variances: np.ndarray, checks: np.ndarray,
                   z_limit: float = Z_RMS_LIMIT) -> dict:
    """Compare verification poses with their mirrored counterparts.

    Parameters
    ----------
    values, variances : (P, N) calibrated signals per pose and band and their variances
    checks : (V, 3) int rows (check pose, reference pose, element code)
    z_limit : rms of z = difference / noise above which the symmetry is flagged

    Returns
    -------
    dict: ``n_checks``, ``relative`` (median, p95, max of ``|a - b| / mean(|a|, |b|)``),
    ``z_rms`` and ``z_max_abs`` over all comparisons, ``per_element`` z rms, ``above_noise``.
    """
    checks = np.asarray(checks, int).reshape(-1, 3)
    if checks.size == 0:
        return {"n_checks": 0, "above_noise": False}
    a, b = values[checks[:, 0]], values[checks[:, 1]]
    noise = np.sqrt(variances[checks[:, 0]] + variances[checks[:, 1]])
    z = (a - b) / np.where(noise > 0, noise, np.inf)
    scale = 0.5 * (np.abs(a) + np.abs(b))
    rel = np.abs(a - b) / np.where(scale > 0, scale, np.inf)
    names = list(ELEMENTS)
    per = {names[c]: float(np.sqrt(np.mean(z[checks[:, 2] == c] ** 2)))
           for c in np.unique(checks[:, 2])}
    z_rms = float(np.sqrt(np.mean(z**2)))
    return {"n_checks": len(checks), "n_comparisons": int(z.size),
            "relative": {"median": float(np.median(rel)), "p95": float(np.percentile(rel, 95)),
                         "max": float(rel.max())},
            "z_rms": z_rms, "z_max_abs": float(np.abs(z).max()), "per_element": per,
            "z_limit": z_limit, "above_noise": bool(z_rms > z_limit)}


def cell_source(cell_pose: np.ndarray, cell_mirror: np.ndarray) -> str:
    """One character per cell (flattened grid order, :data:`SOURCE_CHARS`): ``.`` measured
    (itself or its reciprocal), ``u``/``v``/``r`` copied through mirror u / mirror v /
    half turn, ``n`` filled from the nearest measured cell."""
    code = np.where(np.asarray(cell_pose).ravel() < 0, -1, np.asarray(cell_mirror).ravel())
    return "".join(SOURCE_CHARS[int(c)] for c in code)


def check_symmetry(plan, values: np.ndarray, variances: np.ndarray) -> dict:
    """:func:`symmetry_error` of a plan's checks, with a :class:`rig.errors.RigWarning`
    (naming the worst element) when the mirrored poses differ by more than the noise."""
    report = symmetry_error(values, variances, plan.checks)
    report["symmetry"] = plan.symmetry
    if report["above_noise"]:
        worst = max(report["per_element"], key=report["per_element"].get)
        warnings.warn(RigWarning(
            f"symmetry {plan.symmetry!r} not confirmed: verification poses differ from their "
            f"mirrored counterparts by {report['z_rms']:.1f}x the noise (rms; limit "
            f"{report['z_limit']}; worst {worst}: {report['per_element'][worst]:.1f}x; median "
            f"relative difference {report['relative']['median']:.2%}). The mirrored cells "
            "are copies: measure without --symmetry"), stacklevel=2)
    return report


def symmetry_provenance(plan) -> dict:
    """Provenance entries of a plan's symmetry: which cells are mirror copies."""
    source = cell_source(plan.cell_pose, plan.cell_mirror)
    return {"symmetry": plan.symmetry, "cell_source": source,
            "cells_mirrored": {name: source.count(SOURCE_CHARS[code])
                               for name, code in CODES.items() if code > 0}}
