"""The bench's ground truth (bench/accuracy/ground_truth.py): absolute scale and agreement."""

from __future__ import annotations

import numpy as np
import pytest

from app.core.pipeline import Pipeline

gt = pytest.importorskip("bench.accuracy.ground_truth")

SIZE = (64, 48)
SCALE_TOL = 1e-6  # relative: Y of a white diffuser is 100 cos θi exactly
MATTE_DE = 0.5  # ΔE00 mean: a Lambertian needs no angular interpolation, only bands + Wiener


@pytest.fixture(scope="module")
def pipe(demo_path):
    return Pipeline.from_file(demo_path, size=SIZE, material="matte-paint")


def test_white_diffuser_has_y_100_cos_theta(pipe):
    from rig.sim.samples import LambertSample

    gb = gt.reference_gbuffer(pipe, supersample=1)
    white = {name: LambertSample(1.0) for name in gb.part_names}
    ref = gt.reference(pipe, supersample=1, materials=white, gbuffer=gb)
    lit = gb.hit & (gb.visibility[0] > 0)
    expected = 100.0 * np.cos(gb.theta_i[0]) * gb.light_scale[0]
    np.testing.assert_allclose(ref.XYZ[..., 1][lit], expected[lit], rtol=SCALE_TOL)
    assert np.all(ref.XYZ[~gb.hit] == 0)
    # the chromaticity of a white under D65 is D65's
    wp = gt.white_XYZ(pipe)
    xy = ref.XYZ[lit][:, :2] / ref.XYZ[lit].sum(axis=1, keepdims=True)
    np.testing.assert_allclose(xy, np.broadcast_to(wp[:2] / wp.sum(), xy.shape), atol=1e-4)


def test_product_matches_the_truth_on_a_lambertian(pipe):
    frame = pipe.render()
    ref = gt.reference(pipe, supersample=1)
    stats = gt.delta_E(frame.XYZ, ref, gt.white_XYZ(pipe), hit=frame.hit)
    assert stats["nonfinite"] == 0 and stats["pixels"] > 100
    assert stats["mean"] < MATTE_DE


def test_supersampled_reference_is_box_filtered(pipe):
    ref = gt.reference(pipe, supersample=2)
    assert ref.XYZ.shape == (SIZE[1], SIZE[0], 3)
    assert 0 < ref.coverage.mean() < 1 and set(np.unique(ref.coverage)) <= {0, .25, .5, .75, 1}
