"""Priors: every named prior is a valid second-moment matrix; Markov, combinations, CSV."""

from __future__ import annotations

import numpy as np
import pytest

import spectral
from spectral import SpectralError
from spectral.estimation.priors import (
    MARKOV_SCALE,
    SAMPLE_PRIOR,
    markov,
    prior_covariance,
    prior_names,
    reflectance_set,
    second_moment,
)

WL = spectral.WAVELENGTHS
SYM_TOL = 1e-12


@pytest.mark.parametrize("name", [n for n in prior_names() if n != SAMPLE_PRIOR])
def test_named_priors_are_psd(name):
    R = prior_covariance(name)
    assert R.shape == (WL.size, WL.size)
    np.testing.assert_allclose(R, R.T, atol=SYM_TOL)
    assert np.linalg.eigvalsh(R).min() > -1e-10


def test_set_sizes_and_combination():
    assert reflectance_set("ohta").shape == (24, WL.size)
    assert reflectance_set("tcs").shape == (14, WL.size)
    assert reflectance_set("ohta+vs").shape == (24 + 15, WL.size)
    F = reflectance_set("ohta+tcs")
    np.testing.assert_allclose(prior_covariance("ohta+tcs"), F.T @ F / F.shape[0])


def test_second_moment_is_not_mean_removed():
    F = np.full((3, 4), 0.5)
    np.testing.assert_allclose(second_moment(F), 0.25)


def test_markov():
    R = prior_covariance("markov:0.9")
    assert R[0, 0] == pytest.approx(MARKOV_SCALE) and R[0, 2] == pytest.approx(MARKOV_SCALE * 0.81)
    np.testing.assert_allclose(markov(0.0, WL), MARKOV_SCALE * np.eye(WL.size))
    for bad in ("markov:1.5", "markov:x"):
        with pytest.raises(SpectralError):
            prior_covariance(bad)


def test_user_csv(tmp_path):
    F = reflectance_set("vs")
    rows = ["nm," + ",".join(f"s{i}" for i in range(F.shape[0]))]
    rows += [f"{w}," + ",".join(f"{v:.9g}" for v in col) for w, col in zip(WL, F.T, strict=True)]
    path = tmp_path / "train.csv"
    path.write_text("\n".join(rows))
    np.testing.assert_allclose(prior_covariance(str(path)), second_moment(F), rtol=1e-7)


def test_array_prior_and_errors():
    R = np.eye(WL.size)
    assert prior_covariance(R) is not None
    with pytest.raises(SpectralError, match="shape"):
        prior_covariance(np.eye(3))
    with pytest.raises(SpectralError, match="unknown reflectance set"):
        prior_covariance("munsell-not-shipped")


def test_other_grid():
    wl = spectral.make_grid(400, 700, 10)
    assert prior_covariance("ohta", wl).shape == (wl.size, wl.size)
