"""Signal-dependent alternatives (adaptive Wiener, kernel, sparse): shapes, a training
sample recovered from its own noise-free signal, and the dispatcher's error."""

import numpy as np
import pytest

import spectral
from spectral import SpectralError
from spectral.estimation import alternatives
from spectral.estimation.priors import reflectance_set
from spectral.estimation.wiener import estimate_error

BANDS = spectral.BandModel.default()
TRAIN = reflectance_set("ohta+tcs")
RN = np.eye(BANDS.H.shape[0]) * 1e-8
#: a training sample from its own noise-free signal: kernel regression and sparse coding
#: interpolate their training data (their ridges blend in neighbours); adaptive Wiener has it
OWN_SAMPLE_DE00 = {"adaptive_wiener": 0.1, "kernel": 0.5, "sparse": 0.5}  # ridges mix neighbours in


@pytest.mark.parametrize("method", sorted(alternatives.SIGNAL_ESTIMATORS))
def test_a_training_sample_is_recovered_from_its_signal(method):
    F = TRAIN[[3, 11, 30]]
    est = alternatives.estimate(method, BANDS.H, F @ BANDS.H.T, TRAIN, RN)
    assert est.shape == F.shape and np.all(np.isfinite(est))
    assert estimate_error(F, est, "D65")["max_dE00"] <= OWN_SAMPLE_DE00[method]


def test_adaptive_matrix_is_a_wiener_matrix_of_the_neighbours():
    c = BANDS.H @ TRAIN[5]
    G = alternatives.adaptive_wiener_matrix(BANDS.H, c, TRAIN, RN, neighbours=1)
    # one neighbour: the prior is rank one, the estimate is along that spectrum
    est = G @ c
    near = TRAIN[np.argmin(np.mean((TRAIN - est) ** 2, axis=1))]
    np.testing.assert_allclose(est / np.linalg.norm(est), near / np.linalg.norm(near), atol=1e-6)


def test_unknown_method_names_the_known_ones():
    with pytest.raises(SpectralError, match="adaptive_wiener, kernel, sparse"):
        alternatives.estimate("nope", BANDS.H, np.zeros((1, 16)), TRAIN, RN)
