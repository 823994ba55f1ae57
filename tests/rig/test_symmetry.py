"""Mirror symmetries: orbit keys, symmetric plans, verification poses, the symmetry check."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig.errors import RigError
from rig.kinematics import angles_to_vectors, stage_to_sample_angles
from rig.plan import Plan, build_plan, make_grid
from rig.sim.samples import sample_from_spec
from rig.symmetry import (
    CODES,
    ELEMENTS,
    canonical_keys,
    cell_source,
    compose,
    group,
    pair_keys,
    symmetry_error,
    transform,
)

BANDS3 = (0, 5, 10)
SYMMETRY_RTOL = 1e-12        # the analytic satin: mirror images agree to rounding
ANGLE_ATOL = 1e-9            # kinematics round trips (rig/kinematics.py)
WL = np.linspace(400.0, 700.0, 7)


def _random_pairs(n, seed=0):
    rng = np.random.default_rng(seed)
    th = rng.uniform(0.0, np.radians(85.0), (2, n))
    ph = rng.uniform(0.0, 2 * np.pi, (2, n))
    return angles_to_vectors(th[0], ph[0]), angles_to_vectors(th[1], ph[1])


@pytest.mark.parametrize("element", ["mirror_u", "mirror_v", "rot180"])
def test_virtual_red_satin_is_orthotropic(element):
    wi, wo = _random_pairs(500)
    satin = sample_from_spec("red-satin")
    f = satin.brdf(wi, wo, WL)
    g = satin.brdf(transform(element, wi), transform(element, wo), WL)
    assert f.max() > 1.0                                  # the draw reaches the sheen lobe
    np.testing.assert_allclose(g, f, rtol=SYMMETRY_RTOL, atol=0)


def test_a_twisted_satin_is_not_mirror_symmetric():
    """Negative control of the test above: the threads at 30° to the u axis."""
    wi, wo = _random_pairs(500)
    twisted = _twisted_satin()
    f = twisted.brdf(wi, wo, WL)
    g = twisted.brdf(transform("mirror_u", wi), transform("mirror_u", wo), WL)
    assert np.max(np.abs(g - f) / np.maximum(f, 1e-3)) > 0.5


def _twisted_satin(angle_deg=30.0):
    from rig.sim.samples import CallableSample

    satin = sample_from_spec("red-satin")
    c, s = np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))
    rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    return CallableSample(lambda wi, wo, wl: satin.brdf(wi @ rot.T, wo @ rot.T, wl), "twisted")


def test_elements_compose_as_the_klein_four_group():
    for a, b in itertools.product(ELEMENTS, repeat=2):
        v = np.array([[0.3, -0.5, 0.8]])
        expected = transform(a, transform(b, v))
        got = transform(list(ELEMENTS)[int(compose(CODES[a], CODES[b]))], v)
        np.testing.assert_array_equal(got, expected)


def test_mirror_u_negates_phi_and_mirror_v_reflects_it_about_90_degrees():
    phi = np.radians(35.0)
    v = angles_to_vectors(0.4, phi)
    for name, expected in (("mirror_u", -phi), ("mirror_v", np.pi - phi), ("rot180", np.pi + phi)):
        np.testing.assert_allclose(transform(name, v), angles_to_vectors(0.4, expected),
                                   atol=1e-15)


_angles = st.floats(0.0, 1.5)
_phis = st.floats(0.0, 2 * np.pi)


@settings(max_examples=60, deadline=None)
@given(_angles, _phis, _angles, _phis, st.sampled_from(list(ELEMENTS)), st.booleans())
def test_orbit_key_is_invariant_under_the_group_and_reciprocity(ti, pi_, to, po, element, swap):
    wi, wo = angles_to_vectors(ti, pi_)[None], angles_to_vectors(to, po)[None]
    key, _ = canonical_keys(wi, wo, "orthotropic", reciprocal=True)
    a, b = transform(element, wi), transform(element, wo)
    if swap:
        a, b = b, a
    np.testing.assert_array_equal(canonical_keys(a, b, "orthotropic", reciprocal=True)[0], key)


def test_symmetric_plan_shares_poses_exactly_within_orbits():
    """Reference: the orbits by brute force (every element, both orders) on a 45° grid."""
    grid = make_grid(45.0)
    plan = build_plan(grid, BANDS3, symmetry="orthotropic", n_verify=0)
    ti, pi_, to, po = (a.ravel() for a in grid.cell_angles())
    wi, wo = angles_to_vectors(ti, pi_), angles_to_vectors(to, po)
    own = [tuple(r) for r in pair_keys(wi, wo, reciprocal=True)]
    orbit = {}
    for k in range(len(own)):
        images = {tuple(pair_keys(transform(g, wi[k:k + 1]), transform(g, wo[k:k + 1]), True)[0])
                  for g in ELEMENTS}
        orbit[k] = min(images)
    cp = plan.cell_pose.ravel()
    for a, b in itertools.combinations(np.flatnonzero(cp >= 0), 2):
        assert (cp[a] == cp[b]) == (orbit[a] == orbit[b])


@pytest.mark.parametrize("symmetry", ["mirror_u", "mirror_v", "orthotropic"])
def test_every_cell_is_its_pose_mapped_by_its_element(symmetry):
    grid = make_grid(30.0)
    plan = build_plan(grid, BANDS3, symmetry=symmetry)
    ti, pi_, to, po = grid.cell_angles()
    hit = plan.cell_pose >= 0
    wi, wo = angles_to_vectors(ti[hit], pi_[hit]), angles_to_vectors(to[hit], po[hit])
    pw = np.stack(stage_to_sample_angles(plan.stages[plan.cell_pose[hit]]), -1)
    signs = np.array(list(ELEMENTS.values()), float)[plan.cell_mirror[hit]]
    pwi = angles_to_vectors(pw[:, 0], pw[:, 1]) * signs
    pwo = angles_to_vectors(pw[:, 2], pw[:, 3]) * signs
    same = np.all(np.isclose(pwi, wi, atol=ANGLE_ATOL) & np.isclose(pwo, wo, atol=ANGLE_ATOL), 1)
    swap = np.all(np.isclose(pwi, wo, atol=ANGLE_ATOL) & np.isclose(pwo, wi, atol=ANGLE_ATOL), 1)
    assert np.all(same | swap)
    assert set(np.unique(plan.cell_mirror[hit])) <= {CODES[g] for g in group(symmetry)}


def test_orthotropic_plan_is_about_a_quarter_of_the_reciprocal_one():
    grid = make_grid(20.0)
    full = build_plan(grid, BANDS3)
    plan = build_plan(grid, BANDS3, symmetry="orthotropic", n_verify=0)
    # a 4-element group: at least a quarter; fixed points (φ = 0°, 90°...) keep it above
    assert full.n_poses / 4 <= plan.n_poses < 0.3 * full.n_poses
    # the same cells are reachable: the mirrors keep the light-camera angle
    np.testing.assert_array_equal(plan.cell_pose < 0, full.cell_pose < 0)


@pytest.mark.parametrize("symmetry", ["mirror_u", "mirror_v", "orthotropic"])
def test_verification_poses_are_the_mirror_images_of_their_references(symmetry):
    plan = build_plan(make_grid(20.0), BANDS3, symmetry=symmetry, n_verify=12)
    assert len(plan.checks) == 12
    pose, ref, code = plan.checks.T
    assert set(code) == {CODES[g] for g in group(symmetry)[1:]}       # every element checked
    assert np.all(np.isfinite(plan.stages[pose]))
    a = np.stack(stage_to_sample_angles(plan.stages[pose]), -1)
    b = np.stack(stage_to_sample_angles(plan.stages[ref]), -1)
    signs = np.array(list(ELEMENTS.values()), float)[code]
    for k in (0, 2):
        np.testing.assert_allclose(angles_to_vectors(a[:, k], a[:, k + 1]),
                                   angles_to_vectors(b[:, k], b[:, k + 1]) * signs,
                                   atol=ANGLE_ATOL)
    # a different configuration each time (not a fixed point of the element)
    ka = pair_keys(angles_to_vectors(a[:, 0], a[:, 1]), angles_to_vectors(a[:, 2], a[:, 3]), True)
    kb = pair_keys(angles_to_vectors(b[:, 0], b[:, 1]), angles_to_vectors(b[:, 2], b[:, 3]), True)
    assert np.all(np.any(ka != kb, axis=1))
    # the cells a verification pose measured use it, not a mirrored copy
    for p in pose:
        cells = plan.cell_pose == p
        assert np.all(plan.cell_mirror[cells] == 0)


def test_symmetric_plan_round_trips_and_old_plans_still_load():
    plan = build_plan(make_grid(45.0), BANDS3, symmetry="orthotropic", n_verify=4)
    back = Plan.from_dict(plan.to_dict())
    assert back.symmetry == "orthotropic"
    np.testing.assert_array_equal(back.checks, plan.checks)
    np.testing.assert_array_equal(back.cell_mirror, plan.cell_mirror)
    old = {k: v for k, v in plan.to_dict().items() if k not in ("symmetry", "cell_mirror", "checks")}
    legacy = Plan.from_dict(old)
    assert legacy.symmetry == "none" and legacy.checks.shape == (0, 3)
    assert not legacy.cell_mirror.any()


def test_bad_symmetry_requests_are_refused():
    with pytest.raises(RigError, match="symmetry must be one of"):
        build_plan(make_grid(45.0), BANDS3, symmetry="radial")
    with pytest.raises(RigError, match="full4d"):
        build_plan(make_grid(45.0, isotropic=True), BANDS3, symmetry="orthotropic")


def test_symmetry_error_is_about_one_for_pure_noise_and_flags_an_offset():
    rng = np.random.default_rng(4)
    n_ref, n_bands, sigma = 200, 8, 0.01
    truth = rng.uniform(0.5, 2.0, (n_ref, n_bands))
    values = np.vstack([truth, truth]) + rng.normal(0, sigma, (2 * n_ref, n_bands))
    variances = np.full_like(values, sigma**2)
    checks = np.stack([n_ref + np.arange(n_ref), np.arange(n_ref), np.ones(n_ref, int)], axis=1)
    report = symmetry_error(values, variances, checks)
    assert report["z_rms"] == pytest.approx(1.0, abs=0.1)   # 1600 draws: ±0.02 (1σ)
    assert not report["above_noise"]
    values[n_ref:] += 10 * sigma                            # 10σ/√2 ≈ 7x the pair noise
    shifted = symmetry_error(values, variances, checks)
    assert shifted["above_noise"] and shifted["z_rms"] == pytest.approx(np.sqrt(1 + 50), rel=0.1)
    assert shifted["per_element"] == {"mirror_u": shifted["z_rms"]}
    assert symmetry_error(values, variances, np.zeros((0, 3), int)) == {
        "n_checks": 0, "above_noise": False}


def test_cell_source_names_every_cell():
    cell_pose = np.array([[0, 1], [-1, 2]])
    cell_mirror = np.array([[0, 1], [3, 2]])
    assert cell_source(cell_pose, cell_mirror) == ".unv"


def test_scene_driven_symmetric_plan_measures_only_the_wanted_cells():
    grid = make_grid(30.0)
    mask = np.random.default_rng(1).random(grid.shape) < 0.3
    full = build_plan(grid, BANDS3, cell_mask=mask)
    plan = build_plan(grid, BANDS3, cell_mask=mask, symmetry="orthotropic", n_verify=4)
    assert np.all(plan.cell_pose[~mask] == -1)
    np.testing.assert_array_equal(plan.cell_pose[mask] >= 0, full.cell_pose[mask] >= 0)
    assert plan.n_poses - len(plan.checks) < full.n_poses
