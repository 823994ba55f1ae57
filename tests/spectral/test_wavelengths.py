"""The wavelength grid and boundary resampling."""

import numpy as np
import pytest

from spectral.core.errors import SpectralError, SpectralWarning
from spectral.core.wavelengths import (
    WAVELENGTHS,
    check_grid,
    grid_step,
    make_grid,
    resample,
    validate_spectrum,
)


def test_default_grid_is_380_780_5nm_and_read_only():
    assert WAVELENGTHS[0] == 380 and WAVELENGTHS[-1] == 780 and grid_step(WAVELENGTHS) == 5
    with pytest.raises(ValueError):
        WAVELENGTHS[0] = 1


@pytest.mark.parametrize("step", [1, 2, 5, 10])
def test_make_grid_includes_both_ends(step):
    g = make_grid(380, 780, step)
    assert g[0] == 380 and g[-1] == 780 and grid_step(g) == step


@pytest.mark.parametrize("step", [0.5, 25])
def test_make_grid_rejects_steps_out_of_range(step):
    with pytest.raises(SpectralError, match="step"):
        make_grid(380, 780, step)


def test_resample_linear_function_exactly():
    src = np.arange(300, 901, 3.0)
    out = resample(src, 2 * src + 1)
    np.testing.assert_allclose(out, 2 * WAVELENGTHS + 1)


def test_resample_broadcasts_leading_axes():
    src = np.arange(300, 901, 10.0)
    vals = np.stack([src, 2 * src])[None]
    assert resample(src, vals).shape == (1, 2, WAVELENGTHS.size)


def test_resample_warns_on_extrapolation_and_holds_ends():
    src = np.arange(400, 701, 10.0)
    with pytest.warns(SpectralWarning, match="extrapolated"):
        out = resample(src, np.linspace(1, 2, src.size))
    assert out[0] == 1 and out[-1] == 2


def test_resample_rejects_little_overlap():
    with pytest.raises(SpectralError, match="overlap"):
        resample([700, 750, 800], [1, 1, 1])


def test_check_grid_message_says_expected_and_actual():
    with pytest.raises(SpectralError, match=r"expected 81 samples 380–780 nm, got 41 samples"):
        check_grid(WAVELENGTHS, make_grid(380, 780, 10), "illuminant")


@pytest.mark.parametrize(
    "wl, v, msg",
    [([1, 1, 2], [0, 0, 0], "increasing"), ([1, 2], [0, np.nan], "finite"),
     ([1, 2], [0, -1], "non-negative"), ([1, 2, 3], [0, 1], "3 wavelengths")],
)
def test_validate_spectrum_errors(wl, v, msg):
    with pytest.raises(SpectralError, match=msg):
        validate_spectrum(wl, v)
