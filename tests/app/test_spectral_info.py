"""What the spectral panel plots (app/core/spectral_info.py, no Qt) follows the render's wavelength grid."""

import numpy as np
import pytest

from app.core.settings import RenderSettings


@pytest.mark.parametrize("step", [5.0, 10.0, 20.0])
def test_spectral_info_is_on_the_render_grid(step):
    from app.core import stages
    from app.core.spectral_info import spectral_info

    info = spectral_info(RenderSettings(material="red-satin", wavelength_step=step))
    wl = info["wavelengths"]
    m = wl.size
    assert m == int(round(400 / step)) + 1 and np.isclose(wl[1] - wl[0], step)
    assert info["spd"].shape == (m,) and info["G"].shape[0] == m and info["H"].shape[1] == m
    native = stages.material("red-satin").H
    np.testing.assert_allclose(info["H"].sum(axis=1), native.sum(axis=1), rtol=1e-9)
    assert 0 < info["training_error"]["mean_dE00"] < 1.0


def test_training_set_is_the_prior_when_it_is_one_named_set():
    import spectral
    from app.core.spectral_info import DEFAULT_TRAINING_SET, training_set

    named = next(iter(spectral.PRIORS))
    assert training_set(named) == named
    assert training_set(f"{named}:{named}") == DEFAULT_TRAINING_SET
    assert training_set("no-such-prior") == DEFAULT_TRAINING_SET
