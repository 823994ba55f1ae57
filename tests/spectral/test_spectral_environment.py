"""Spectral lat-long environments: reading (Fichet et al. 2021 EXR), the split into components, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import spectral
from spectral import SampledIlluminant, SpectralError, SpectralWarning
from spectral.core.factorisation import relative_rms_error
from spectral.io.environment_maps import write_exr_rgb
from spectral.io.images import write_spectral_exr
from spectral.io.spectral_environment import (
    MAX_ERROR,
    EnvironmentComponents,
    load_environment,
    pixel_solid_angles,
    read_spectral_environment,
    split_environment,
    trapezoid_widths,
)

WL = spectral.WAVELENGTHS
#: error of a split of an exactly low-rank float32 map (its rounding, 6e-8, and the fit's)
EXACT_TOL = 1e-6
RNG = np.random.default_rng(5)


def _raw_spectral_exr(path, v, wavelengths):
    """A spectral EXR written directly with OpenEXR: our writer refuses non-finite images."""
    import OpenEXR

    from spectral.io.images import exr_channel_name

    arr = np.asarray(v, np.float32)
    channels = {exr_channel_name(w): np.ascontiguousarray(arr[..., i])
                for i, w in enumerate(wavelengths)}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              "spectralLayoutVersion": "1.0", "emissiveUnits": "W.m^-2.sr^-1.nm^-1"}
    with OpenEXR.File(header, channels) as f:
        f.write(str(path))
    return path


def _spectra(wl=WL, k=2) -> np.ndarray:
    """k smooth non-negative spectra, each with a band of its own (the map is separable)."""
    centres = np.linspace(450, 650, k)
    return np.stack([np.exp(-0.5 * ((wl - c) / 35.0) ** 2) + 0.02 * (j + 1) for j, c in enumerate(centres)])


def _maps(h=8, k=2) -> np.ndarray:
    """(h, 2h, k) non-negative maps with pure pixels: component j alone in column j."""
    maps = RNG.random((h, 2 * h, k)) * np.arange(1, k + 1)
    for j in range(k):
        maps[:, j] = 0.0
        maps[:, j, j] = 1.0 + j
    return maps


def _weights(shape, wl) -> tuple[np.ndarray, np.ndarray]:
    h, w = shape
    return np.repeat(pixel_solid_angles(h, w), w), trapezoid_widths(wl)


def _error(L, env) -> float:
    omega, dl = _weights(L.shape[:2], env.wavelengths)
    K = env.maps.shape[2]
    return relative_rms_error(L.reshape(-1, L.shape[2]), env.maps.reshape(-1, K), env.spectra, omega, dl)


def test_two_known_components_are_recovered_with_rank_2(tmp_path):
    S, E = _spectra(), _maps()
    L = (E @ S).astype(np.float32)
    env = load_environment(write_spectral_exr(tmp_path / "two.exr", L, WL))
    assert env.names == ("S0", "S1") and env.maps.shape == (8, 16, 2) and env.error <= EXACT_TOL
    assert env.error == pytest.approx(_error(L, env), rel=1e-6, abs=1e-12)
    # each fitted spectrum is a true one up to scale (band mean 1), and its map carries that scale
    dl = trapezoid_widths(WL)
    true = S / (S @ dl / dl.sum())[:, None]
    pair = [int(np.argmin([np.abs(s - t).max() for t in true])) for s in env.spectra]
    assert sorted(pair) == [0, 1]
    np.testing.assert_allclose(env.spectra, true[pair], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(env.maps, (E * (S @ dl / dl.sum()))[..., pair], rtol=1e-4, atol=1e-6)


def test_summed_map_is_the_band_mean_radiance():
    L = (_maps(4) @ _spectra()).astype(np.float32)
    env = split_environment(L, WL)
    dl = trapezoid_widths(WL)
    np.testing.assert_allclose(env.maps.sum(axis=2), L @ dl / dl.sum(), rtol=1e-5)


@pytest.mark.parametrize("rank", [1, 3])
def test_rank_selection_takes_the_smallest_rank_within_the_bound(rank):
    L = (_maps(8, rank) @ _spectra(k=rank)).astype(np.float32)
    env = split_environment(L, WL)
    assert env.maps.shape[2] == rank and env.error <= MAX_ERROR


def test_a_rank_3_map_is_not_forced_into_2_within_the_bound():
    L = (_maps(8, 3) @ _spectra(k=3)).astype(np.float32)
    assert split_environment(L, WL, max_error=0.5).maps.shape[2] <= 2  # a loose bound: fewer
    with pytest.warns(SpectralWarning, match="2 components leave"):
        env = split_environment(L, WL, max_rank=2)
    assert env.maps.shape[2] == 2 and env.error > MAX_ERROR


def test_large_maps_are_fitted_on_a_subset_and_measured_on_every_pixel():
    L = (_maps(16) @ _spectra()).astype(np.float32)
    full, sub = split_environment(L, WL), split_environment(L, WL, fit_pixels=64)
    assert sub.maps.shape == full.maps.shape and sub.error <= EXACT_TOL
    assert sub.error == pytest.approx(_error(L, sub), rel=1e-6, abs=1e-12)
    np.testing.assert_allclose(sub.maps, full.maps, rtol=1e-4, atol=1e-6)


def test_black_map_is_one_empty_component():
    env = split_environment(np.zeros((2, 4, 5), np.float32), WL[:5])
    assert env.names == ("S0",) and env.error == 0.0 and not env.maps.any()


def test_emission_and_factors():
    flat = split_environment(np.full((4, 8, WL.size), 0.2, np.float32), WL)
    (emission,) = flat.emission
    assert isinstance(emission, SampledIlluminant) and emission.name == "envspec:environment#S0"
    np.testing.assert_allclose(flat.maps, 0.2, rtol=1e-6)  # a flat spectrum: the map is its value
    np.testing.assert_allclose(flat.factors(WL), [1.0], rtol=1e-6)  # Y(1) / Y(1)
    np.testing.assert_allclose(spectral.illuminant(emission), 1.0, rtol=1e-6)


def test_rgb_files_give_their_channels(tmp_path):
    rgb = RNG.random((4, 8, 3)).astype(np.float32)
    env = load_environment(write_exr_rgb(tmp_path / "rgb.exr", rgb))
    assert isinstance(env, EnvironmentComponents) and env.names == ("R", "G", "B") and env.error == 0.0
    assert env.emission == ("mallett2019:R", "mallett2019:G", "mallett2019:B")
    np.testing.assert_array_equal(env.maps, rgb)
    np.testing.assert_allclose(env.factors(WL), spectral.rgb_basis_shares(WL))


def _exr(path, channels: dict, spectral_layout=True):
    import OpenEXR

    header = {"type": OpenEXR.scanlineimage}
    if spectral_layout:
        header["spectralLayoutVersion"] = "1.0"
    with OpenEXR.File(header, {k: np.ascontiguousarray(v, np.float32) for k, v in channels.items()}) as f:
        f.write(str(path))
    return path


@pytest.mark.parametrize("make, match", [
    (lambda p: _exr(p, {"R": np.ones((4, 8)), "G": np.ones((4, 8)), "B": np.ones((4, 8))}),
     "no emissive spectral channels 'S0.<λ>nm'"),
    (lambda p: _exr(p, {"S0.500,000000nm": np.ones((4, 8))}, spectral_layout=False),
     "not a spectral EXR"),
    (lambda p: _exr(p, {"S0.500,000000nm": np.ones((4, 8))}), "at least 2 channels"),
    (lambda p: write_spectral_exr(p, np.ones((4, 4, 2)), [500, 600]), "width = 2 × height, got 4 × 4"),
    (lambda p: _raw_spectral_exr(p, np.full((4, 8, 2), np.nan), [500, 600]), "non-finite"),
    (lambda p: write_spectral_exr(p, -np.ones((4, 8, 2)), [500, 600]), "negative radiance"),
    (lambda p: p.write_bytes(write_spectral_exr(p, np.ones((4, 8, 2)), [500, 600]).read_bytes()[:-40]),
     "cannot read as OpenEXR"),
    (lambda p: p.write_bytes(b"not an exr"), "cannot read as OpenEXR"),
])
def test_bad_files_give_one_line_naming_the_file(tmp_path, make, match):
    path = tmp_path / "bad.exr"
    make(path)
    with pytest.raises(SpectralError, match=match) as info:
        read_spectral_environment(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_load_refuses_a_spectral_map_with_bad_values_too(tmp_path):
    path = _raw_spectral_exr(tmp_path / "nan.exr", np.full((4, 8, 2), np.nan), [500, 600])
    with pytest.raises(SpectralError, match=f"{path}: non-finite"):
        load_environment(path)


_WAVELENGTHS = st.lists(st.integers(380, 780), min_size=2, max_size=12, unique=True).map(sorted)


@settings(max_examples=30, deadline=None)
@given(h=st.sampled_from([1, 2, 4, 8]), wl=_WAVELENGTHS, rank=st.integers(1, 4), data=st.data())
def test_random_maps_round_trip_and_split_within_the_bound(tmp_path_factory, h, wl, rank, data):
    wl = np.asarray(wl, float)
    floats = st.floats(0, 1e3, allow_subnormal=False)
    S = data.draw(hnp.arrays(np.float64, (rank, wl.size), elements=floats))
    E = data.draw(hnp.arrays(np.float64, (h, 2 * h, rank), elements=floats))
    L = (E @ S).astype(np.float32)
    path = write_spectral_exr(tmp_path_factory.mktemp("env") / "m.exr", L, wl)
    got, got_wl = read_spectral_environment(path)
    np.testing.assert_array_equal(got, L)
    np.testing.assert_array_equal(got_wl, wl)
    env = load_environment(path)
    K = env.maps.shape[2]
    assert 1 <= K <= 8 and env.error <= MAX_ERROR and env.maps.min() >= 0 and env.spectra.min() >= 0
    assert env.error == pytest.approx(_error(L, env), rel=1e-5, abs=1e-9)


def test_bundled_spectral_studio_is_current_and_splits_within_the_bound():
    from resources import path
    from resources.environments import make_spectral_studio

    file = path("environments", "studio_spectral.exr")
    radiance, wl = read_spectral_environment(file)
    np.testing.assert_array_equal(radiance, make_spectral_studio.studio())
    np.testing.assert_array_equal(wl, make_spectral_studio.WAVELENGTHS)
    env = load_environment(file)
    assert 2 <= env.maps.shape[2] <= 8 and env.error <= MAX_ERROR
