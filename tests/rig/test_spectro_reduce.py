"""Reduction of spectroradiometer runs: radiance / white -> spectral BRDF, drift, VMSC, file
round trip, and the colour agreement with the camera path on the same virtual sample."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import spectral
from rig.errors import RigError
from rig.ordering import order_plan
from rig.plan import build_plan, make_grid
from rig.reduce import reduce_run
from rig.simulate import run_simulated
from rig.spectro_acquire import run_simulated_spectro, spectro_plan
from rig.spectro_reduce import (
    SpectralSamples,
    radiance_to_brdf,
    read_spectral_samples,
    reduce_spectro_run,
    white_at,
    write_spectral_samples,
)
from spectral.core.colorimetry import delta_E00_XYZ, reflectance_to_XYZ

EXACT = 1e-12
#: colour agreement of the two instruments on the same virtual sample (sample signals,
#: Wiener estimate under D65): both see the same noise-free BRDF through different noise;
#: 16 bands of 2 LSB-class noise give ΔE00 of a few hundredths (NOTES.md Wiener check)
MEAN_DE00, MAX_DE00 = 0.1, 0.5


def test_lambertian_sample_under_any_lamp_gives_its_reflectance_over_pi():
    rng = np.random.default_rng(0)
    K = 7
    lamp = rng.uniform(0.1, 2.0, K)                  # irradiance E(λ), unknown to the reduction
    rho_w, rho = rng.uniform(0.9, 1.0, K), rng.uniform(0.05, 0.9, K)
    ti_w, ti = np.radians(10.0), np.radians([0.0, 30.0, 60.0])
    white = lamp * rho_w * np.cos(ti_w) / np.pi
    radiance = lamp * (rho / np.pi) * np.cos(ti)[:, None]
    f = radiance_to_brdf(radiance, white, rho_w, ti_w, ti)
    np.testing.assert_allclose(f, np.broadcast_to(rho / np.pi, (3, K)), rtol=EXACT)


def test_radiance_to_brdf_broadcasts_over_leading_axes_and_zero_white_gives_zero():
    L = np.ones((2, 3, 4))
    W = np.array([1.0, 0.0, 2.0, 1.0])
    f = radiance_to_brdf(L, W, np.ones(4), 0.0, np.zeros((2, 3)))
    assert f.shape == (2, 3, 4)
    assert np.all(f[..., 1] == 0) and np.all(np.isfinite(f))
    np.testing.assert_allclose(f[0, 0], [1 / np.pi, 0, 0.5 / np.pi, 1 / np.pi], rtol=EXACT)


def test_white_at_is_linear_in_time_per_wavelength_and_held_outside():
    wt = np.array([10.0, 0.0])                        # unsorted on purpose
    wr = np.array([[3.0, 30.0], [1.0, 10.0]])
    got = white_at(np.array([-5.0, 0.0, 2.5, 10.0, 20.0]), wt, wr)
    np.testing.assert_allclose(got, [[1, 10], [1, 10], [1.5, 15], [3, 30], [3, 30]], rtol=EXACT)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.01, 100.0), st.floats(0.0, 1.3))
def test_brdf_does_not_depend_on_the_lamp_level(scale, theta_i):
    # the lamp scales sample and white alike: f is unchanged (what the drift correction needs)
    L, W = np.array([0.2, 0.5, 0.1]), np.array([0.3, 0.3, 0.4])
    a = radiance_to_brdf(L, W, np.ones(3), 0.2, theta_i)
    b = radiance_to_brdf(scale * L, scale * W, np.ones(3), 0.2, theta_i)
    np.testing.assert_allclose(a, b, rtol=1e-12)


def test_spectral_samples_round_trip_through_the_material_file(tmp_path):
    rng = np.random.default_rng(1)
    s = SpectralSamples(np.arange(380.0, 781.0, 4.0), rng.random((3, 101)), rng.random((3, 4)),
                        np.arange(3.0), rng.random((2, 101)), np.array([0.0, 5.0]),
                        {"instrument": "spectroradiometer"})
    path = tmp_path / "m.h5"
    write_spectral_samples(path, s)
    write_spectral_samples(path, s)                   # replaces the group, no error
    back = read_spectral_samples(path)
    for key in ("wavelengths", "brdf", "angles", "times", "white_radiance", "white_times"):
        np.testing.assert_array_equal(getattr(back, key), getattr(s, key))
    assert back.provenance == s.provenance


def test_reading_spectral_samples_from_a_camera_material_names_the_reason(tmp_path):
    import h5py

    path = tmp_path / "cam.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("signals", data=np.zeros((2, 3)))
    with pytest.raises(RigError, match="no /spectral_samples group"):
        read_spectral_samples(path)


def test_a_camera_run_is_not_reduced_as_spectra(tmp_path):
    plan = order_plan(build_plan(make_grid(45.0, isotropic=True), (3,), white_every=4))
    assert run_simulated(plan, tmp_path, sample="lambert:0.5", seed=0).state == "done"
    with pytest.raises(RigError, match="no spectra in the journal"):
        reduce_spectro_run(tmp_path)


# -- the spectroradiometer and the camera path on the same virtual sample -------------------

def _XYZ_of_cells(material, plan, G, illuminant):
    """XYZ (C, 3) of the measured cells: reflectance factor π G c / cos θi under a light."""
    ti = plan.grid.cell_angles()[0].ravel()
    hit = plan.cell_pose.ravel() >= 0
    c = material.signals.reshape(-1, material.n_bands)[hit] / np.cos(ti[hit])[:, None]
    return reflectance_to_XYZ(np.pi * c @ G.T, illuminant, spectral.WAVELENGTHS)


@pytest.fixture(scope="module")
def both_paths(tmp_path_factory):
    root = tmp_path_factory.mktemp("paths")
    grid = make_grid(45.0, isotropic=True)
    sp = spectro_plan(grid, white_every=4)
    assert run_simulated_spectro(sp, root / "s", sample="plastic", seed=2).state == "done"
    cp = order_plan(build_plan(grid, range(16), white_every=4))
    assert run_simulated(cp, root / "c", sample="plastic", seed=2).state == "done"
    return reduce_spectro_run(root / "s")[0], reduce_run(root / "c"), cp


def test_spectroradiometer_and_camera_paths_agree_in_colour(both_paths):
    spectro, camera, plan = both_paths
    assert spectro.signals.shape == camera.signals.shape
    bands = spectral.BandModel.default()
    G = spectral.wiener_matrix(bands.H, prior="ohta", noise=1e-4)
    d65 = spectral.illuminant("D65", spectral.WAVELENGTHS)
    white = reflectance_to_XYZ(np.ones(spectral.WAVELENGTHS.size), d65, spectral.WAVELENGTHS)
    dE = delta_E00_XYZ(_XYZ_of_cells(spectro, plan, G, d65), _XYZ_of_cells(camera, plan, G, d65),
                       white)
    print(f"\nspectroradiometer vs camera, plastic 45° isotropic, D65: ΔE00 mean "
          f"{dE.mean():.3f}, max {dE.max():.3f} over {dE.size} cells")
    assert dE.mean() <= MEAN_DE00 and dE.max() <= MAX_DE00
