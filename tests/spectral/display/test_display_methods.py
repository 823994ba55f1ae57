"""XYZ -> display signals: exactness, bounds, black/white, degeneracy, gamut policy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from spectral import WAVELENGTHS, SpectralError
from spectral.core.colorimetry import XYZ_to_Lab, delta_E00_XYZ
from spectral.display.gamut import in_gamut
from spectral.display.lut import cached_table
from spectral.display.methods import DISPLAY_METHODS, XYZ_to_display_signals
from spectral.display.profile import DisplayProfile
from spectral.display.softproof import signals_to_spectra, signals_to_XYZ
from spectral.display.tone import ToneResponse

EXACT = ("spectral", "matrix-switching")
XYZ_TOL = 1e-6
SIGNAL_TOL = 1e-9
LAB_TOL = 1e-3
LUT_MEAN_DE = 0.3
PROFILES = {n: DisplayProfile.load(n) for n in ("six-primary", "sRGB", "apple-studio-display")}


def _gauss(c, w=30.0):
    return np.exp(-0.5 * ((WAVELENGTHS - c) / (w / 2.3548)) ** 2)


def _XYZ(p, a):
    return p.black_XYZ() + np.asarray(a) @ p.primaries_XYZ()


def _degenerate(eps):
    """Six primaries where G2 is G1 shifted by eps nm: almost the same chromaticity."""
    centres = (440.0, 475.0, 520.0, 520.0 + eps, 590.0, 635.0)
    return DisplayProfile(
        name=f"degenerate-{eps}",
        wavelengths=WAVELENGTHS,
        primaries=np.stack([_gauss(c) for c in centres]),
        black=np.full(WAVELENGTHS.size, 1e-4),
        tone=ToneResponse.gamma_all(2.2, 6),
    )


drives6 = arrays(np.float64, (8, 6), elements=st.floats(0, 1))
drives3 = arrays(np.float64, (8, 3), elements=st.floats(0, 1))


@pytest.mark.parametrize("method", EXACT)
@settings(max_examples=40, deadline=None)
@given(a=drives6)
def test_six_primary_round_trip_exact(method, a):
    p = PROFILES["six-primary"]
    XYZ = _XYZ(p, a)
    s = XYZ_to_display_signals(XYZ, p, method)
    assert np.all((s >= 0) & (s <= 1))
    assert np.allclose(signals_to_XYZ(s, p), XYZ, atol=XYZ_TOL, rtol=0)


@pytest.mark.parametrize("name", ["sRGB", "apple-studio-display"])
@pytest.mark.parametrize("method", EXACT)
@settings(max_examples=20, deadline=None)
@given(a=drives3)
def test_rgb_round_trip_exact_and_methods_agree(name, method, a):
    p = PROFILES[name]
    s = XYZ_to_display_signals(_XYZ(p, a), p, method)
    assert np.allclose(p.tone.to_linear(s), a, atol=XYZ_TOL)  # 3 primaries: one solution


@settings(max_examples=30, deadline=None)
@given(
    XYZ=arrays(np.float64, (16, 3), elements=st.floats(-50, 300)),
    method=st.sampled_from(sorted(DISPLAY_METHODS)),
    policy=st.sampled_from(["lab-neutral", "clip"]),
)
def test_signals_always_in_unit_range(XYZ, method, policy):
    p = PROFILES["six-primary"]
    s, mask = XYZ_to_display_signals(
        XYZ, p, method, out_of_gamut=policy, return_mask=True, lut_size=9
    )
    assert s.shape == (16, 6) and mask.shape == (16,)
    assert np.all(np.isfinite(s)) and np.all((s >= 0) & (s <= 1))
    assert np.array_equal(mask, ~in_gamut(XYZ, p))


@pytest.mark.parametrize("name", list(PROFILES))
@pytest.mark.parametrize("method", sorted(DISPLAY_METHODS))
def test_black_to_zero_and_white_to_ones(name, method):
    p = PROFILES[name]
    for XYZ, want in ((p.black_XYZ(), 0.0), (np.zeros(3), 0.0), (p.white, 1.0)):
        s = XYZ_to_display_signals(XYZ, p, method, lut_size=9)
        assert np.allclose(s, want, atol=SIGNAL_TOL)


@pytest.mark.parametrize("eps", [0.0, 1e-6, 1e-3, 0.5])
@pytest.mark.parametrize("method", sorted(DISPLAY_METHODS))
def test_near_degenerate_pyramids_no_nan_or_wild(eps, method):
    p = _degenerate(eps)
    a = np.random.default_rng(3).random((500, 6))
    XYZ = _XYZ(p, a)
    s = XYZ_to_display_signals(XYZ, p, method, lut_size=9)
    assert np.all(np.isfinite(s)) and np.all((s >= 0) & (s <= 1))
    dE = delta_E00_XYZ(XYZ, signals_to_XYZ(s, p), p.white)
    assert dE.max() < (0.05 if method != "lut" else 5.0)


def test_spectral_method_recovers_a_reproducible_spectrum():
    p = PROFILES["six-primary"]
    a = np.random.default_rng(4).random((50, 6))
    target = p.black + a @ p.primaries
    s = XYZ_to_display_signals(p.spectra_to_XYZ(target), p, "spectral", spectra=target * 7.0)
    assert np.allclose(p.tone.to_linear(s), a, atol=1e-6)  # target used only for its shape


def test_spectral_target_beats_default_on_its_spectrum():
    p = PROFILES["six-primary"]
    target = 0.2 + 0.6 * _gauss(600, 80)  # a smooth emission spectrum the display cannot copy
    XYZ = 0.5 * p.spectra_to_XYZ(target)
    with_target = XYZ_to_display_signals(XYZ, p, "spectral", spectra=target)
    default = XYZ_to_display_signals(XYZ, p, "spectral")
    assert np.allclose(signals_to_XYZ(with_target, p), XYZ, atol=XYZ_TOL)

    def error(s):
        return np.linalg.norm(signals_to_spectra(s, p) - 0.5 * target)

    assert error(with_target) < error(default)


@pytest.mark.parametrize("method", sorted(DISPLAY_METHODS))
def test_lab_neutral_keeps_lightness_and_hue(method):
    p = PROFILES["sRGB"]
    Lab_in = np.array([[60.0, 100.0, 20.0], [40.0, -80.0, 60.0], [70.0, -30.0, -90.0]])
    from spectral.display.gamut import Lab_to_XYZ

    XYZ = Lab_to_XYZ(Lab_in, p.white)
    s, mask = XYZ_to_display_signals(XYZ, p, method, return_mask=True, lut_size=33)
    assert mask.all()
    Lab = XYZ_to_Lab(signals_to_XYZ(s, p), p.white)
    tol = LAB_TOL if method != "lut" else 0.05
    assert np.allclose(Lab[:, 0], Lab_in[:, 0], atol=tol)
    hue = lambda L: np.arctan2(L[:, 2], L[:, 1])  # noqa: E731
    assert np.allclose(hue(Lab), hue(Lab_in), atol=tol)
    chroma = np.hypot(Lab[:, 1], Lab[:, 2])
    assert np.all(chroma < np.hypot(Lab_in[:, 1], Lab_in[:, 2]))
    # on the boundary: 1 % more chroma leaves the gamut
    more = Lab.copy()
    more[:, 1:] *= 1.01
    assert not np.any(in_gamut(Lab_to_XYZ(more, p.white), p))


def test_lighter_than_white_maps_to_white_and_clip_policy_clips():
    p = PROFILES["six-primary"]
    s = XYZ_to_display_signals(p.white * 1.5, p, "spectral")
    assert np.allclose(s, 1.0, atol=1e-6)
    s = XYZ_to_display_signals(
        np.array([80.0, 20.0, 0.0]), p, "matrix-switching", out_of_gamut="clip"
    )
    assert np.all((s >= 0) & (s <= 1)) and (s.min() == 0 or s.max() == 1)


def test_lut_accuracy_cache_and_broadcasting():
    p = PROFILES["six-primary"]
    a = np.random.default_rng(5).random((2, 500, 6))
    XYZ = _XYZ(p, a)
    s = XYZ_to_display_signals(XYZ, p, "lut", lut_size=17)
    assert s.shape == (2, 500, 6)
    assert delta_E00_XYZ(XYZ, signals_to_XYZ(s, p), p.white).mean() < LUT_MEAN_DE
    assert cached_table(p, 17, "spectral") is cached_table(p, 17, "spectral")


def test_nan_input_gives_zero_drive_and_is_masked():
    p = PROFILES["sRGB"]
    s, mask = XYZ_to_display_signals(
        np.array([[np.nan, 1, 1], [20, 20, 20]]), p, "spectral", return_mask=True
    )
    assert np.all(s[0] == 0) and mask.tolist() == [True, False]


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"method": "nope"}, "display method"),
        ({"out_of_gamut": "nope"}, "out_of_gamut"),
        ({"spectra": np.ones((2, 5))}, "spectra must have shape"),
        ({"lut_size": 1, "method": "lut"}, "lut_size"),
        ({"lut_base": "lut", "method": "lut"}, "LUT base"),
    ],
)
def test_bad_arguments(kwargs, message):
    with pytest.raises(SpectralError, match=message):
        XYZ_to_display_signals(np.ones((2, 3)), PROFILES["sRGB"], **kwargs)


def test_bad_XYZ_shape():
    with pytest.raises(SpectralError, match=r"\(\.\.\., 3\)"):
        XYZ_to_display_signals(np.ones((2, 4)), PROFILES["sRGB"])


@settings(max_examples=5, deadline=None)
@given(a=arrays(np.float64, (6, 6), elements=st.floats(0, 1)),
       centre=st.floats(420, 680), width=st.floats(20, 200))
def test_spectral_active_set_is_the_exact_optimum(a, centre, width):
    """Bounded case: the vectorised active set equals brute force over all 3^6 active sets."""
    from spectral.display import spectral_method as sm

    p = PROFILES["six-primary"]
    t = a @ p.primaries_XYZ()
    target = np.broadcast_to(_gauss(centre, width) + 0.05, (len(t), WAVELENGTHS.size))
    # internals on purpose: the solver's scaled problem and targets are what brute force checks
    prob = sm._problem(p)
    q = sm._targets(t, p, prob, target)
    got = sm.linear_drive(t, p, target)
    brute = sm._enumerate(prob, q, t / prob.c_scale)

    def objective(x):
        return 0.5 * np.einsum("np,pk,nk->n", x, prob.Q, x) - np.einsum("np,np->n", q, x)

    assert np.all((got > -1e-9) & (got < 1 + 1e-9))
    assert np.allclose(got @ p.primaries_XYZ(), t, atol=XYZ_TOL)
    # float64 rounding of two different solution paths: hypothesis found drives
    # (1, 1, 1, 1, 1, 1e-10) 1.5e-9 above brute force with an absolute 1e-9 bound
    assert np.all(objective(got) <= objective(brute) + 1e-8 * (1.0 + np.abs(objective(brute))))
