"""The sample-prior run of the spectroradiometer: its poses, the reduction to a SamplePrior,
and the end-to-end gain on a virtual sample (camera material + prior run -> FL11 colour)."""

import numpy as np
import pytest

import spectral
from rig.errors import RigError
from rig.ordering import order_plan
from rig.plan import build_plan, make_grid
from rig.reduce import reduce_run
from rig.sim.samples import sample_from_spec
from rig.simulate import run_simulated, run_simulated_spectro
from rig.spectro_prior import PRIOR_POSES_DEG, attach_sample_prior, prior_plan, sample_prior
from rig.spectro_reduce import SpectralSamples
from spectral.core.colorimetry import delta_E00_XYZ, illuminant_white_XYZ, reflectance_to_XYZ

WL = spectral.WAVELENGTHS
#: issue 15.1 targets (FL11, normal-incidence class of geometry): the sample prior's colour
MEAN_DE00, MAX_DE00 = 0.3, 1.0


def test_the_plan_reads_the_two_diffuse_and_two_specular_poses():
    plan = prior_plan(white_every=4)
    got = {tuple(np.round(np.degrees(a[[0, 2, 3]]), 6)) for a in plan.angles}
    assert got == {p[1:] for p in PRIOR_POSES_DEG}
    assert len(plan.steps) >= plan.n_poses


def test_reduction_gives_radiance_factors_and_the_reading_variance():
    wl = np.arange(380.0, 781.0, 4.0)
    brdf = np.stack([np.full(wl.size, 0.1), np.full(wl.size, 0.3)])
    s = SpectralSamples(wl, brdf, np.zeros((2, 4)), np.arange(2.0), np.ones((1, wl.size)),
                        np.zeros(1))
    p = sample_prior(s, relative_noise=0.01)
    np.testing.assert_allclose(p.spectra, np.pi * brdf)
    np.testing.assert_allclose(p.variance, (0.01 * np.pi * 0.2) ** 2)


def test_attach_needs_a_complete_prior_run(tmp_path):
    with pytest.raises(RigError, match="no acquisition journal"):
        attach_sample_prior(tmp_path, tmp_path / "m.h5")


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    root = tmp_path_factory.mktemp("prior")
    assert run_simulated_spectro(prior_plan(white_every=4), root / "p", sample="plastic",
                                 seed=3).state == "done"
    grid = make_grid(45.0, isotropic=True)
    plan = order_plan(build_plan(grid, range(16), white_every=4))
    assert run_simulated(plan, root / "c", sample="plastic", seed=2).state == "done"
    reduce_run(root / "c").save(root / "m.h5")
    attach_sample_prior(root / "p", root / "m.h5")
    return spectral.MeasuredBRDF.load(root / "m.h5"), plan


def _fl11_errors(material, plan, prior):
    """ΔE00 under FL11 of every measured cell: π G c / cos θi against the sample's truth."""
    ti, _, to, dphi = (a.ravel() for a in plan.grid.cell_angles())
    hit = plan.cell_pose.ravel() >= 0
    c = material.signals.reshape(-1, material.n_bands)[hit] / np.cos(ti[hit])[:, None]

    def vec(theta, phi):
        return np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1)

    truth = np.pi * sample_from_spec("plastic").brdf(vec(ti[hit], 0 * ti[hit]),
                                                     vec(to[hit], dphi[hit]), WL)
    noise = float(np.mean(spectral.BandModel.default().noise.variance(0.5)))   # the app's "camera"
    G = spectral.estimation_matrix("wiener", material.H, noise=noise,
                                   prior=material.sample_prior if prior == "sample" else prior)
    S = spectral.illuminant("FL11", WL)
    return delta_E00_XYZ(reflectance_to_XYZ(truth, S), reflectance_to_XYZ(np.pi * c @ G.T, S),
                         illuminant_white_XYZ(S))


def test_the_prior_run_lands_in_the_material_file(measured):
    material, _ = measured
    assert material.sample_prior.spectra.shape[0] == len(PRIOR_POSES_DEG)
    assert material.sample_prior.spectra.max() > 1.0          # a specular pose of the plastic


def test_the_sample_prior_meets_the_FL11_target_and_beats_the_generic_prior(measured):
    material, plan = measured
    generic, sample = _fl11_errors(material, plan, "ohta"), _fl11_errors(material, plan, "sample")
    print(f"\nplastic, FL11, {sample.size} cells: ohta prior ΔE00 mean {generic.mean():.3f} max "
          f"{generic.max():.3f}; sample prior mean {sample.mean():.3f} max {sample.max():.3f}")
    assert sample.mean() <= MEAN_DE00 and sample.max() <= MAX_DE00
    assert sample.mean() < generic.mean()
