"""The pipeline's six-primary display stage (compiled solver, projected targets) equals the
reference stage (reference solver on full spectra, float64 soft proof) on a real frame."""

import numpy as np

from app.core import stages

#: on linear light: signals are float32 in both stages (2^-23 near full drive), and the inverse
#: gamma would amplify the solvers' 1e-10 agreement near zero drive
LINEAR_TOL = 2e-7


def test_display_stage_equals_reference_stage(pipeline):
    pipeline.set_display("six-primary", "spectral")
    pipeline.set_illuminant("A")  # under A many drives sit at a bound: the active set runs
    frame = pipeline.render()
    bands, hit = pipeline.shaded()
    old = stages.display_reference(frame.XYZ_hits, hit, pipeline.display_profile(), "spectral",
                                   spectra=lambda: pipeline.spectral_samples(hit, bands))
    tone = pipeline.display_profile().tone
    np.testing.assert_allclose(tone.to_linear(frame.signals), tone.to_linear(old.signals),
                               atol=LINEAR_TOL, rtol=0)
    np.testing.assert_array_equal(frame.gamut_mask, old.gamut_mask)
    assert np.abs(frame.srgb.astype(int) - old.srgb).max() <= 1  # float32 kernel, encode table
