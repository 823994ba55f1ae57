"""Display calibration with the spectroradiometer: patches, fit, verification, drift re-check.

The workflow (Qt-free; the CLI and the GUI dialog run the same functions):

1. :func:`calibration_patches`: black, white, per-channel ramps and random mixtures, in a
   seeded shuffled order (a display drifting during the run then adds noise, not bias);
2. :func:`measure_patches`: each patch goes to a *screen* (``show(signals)``: the output
   window, the simulated display) and is measured by a *meter* (the PR-655 driver:
   ``measure_spectrum() -> (wavelengths, radiance, status)``);
3. :func:`fit_calibration`: the ramps fit the profile
   (:func:`spectral.display.measurements.fit_profile_fields`), the tone LUTs are smoothed
   and the mixtures fit one scale per primary (:mod:`spectral.display.refine`);
4. :func:`verification_targets` and :func:`verify`: 30 colours that are not patches of
   the fit (seeded CIELAB colours inside the fitted gamut) are converted to signals with
   the profile, shown and measured; ΔE00 (and ΔE*ab) of displayed versus intended XYZ,
   Lab relative to the profile's white;
5. :func:`drift_check`: the same colours and white measured again later; the report says
   how far white moved from the white measured during the calibration (not from the
   profile's additive white, which the display's non-additivity puts ~1 ΔE00 away) and
   whether to calibrate again.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rig.errors import RigError
from spectral.core.colorimetry import XYZ_to_Lab, delta_E00
from spectral.core.wavelengths import WAVELENGTHS, resample
from spectral.display.gamut import Lab_to_XYZ, in_gamut
from spectral.display.methods import DISPLAY_METHODS, XYZ_to_display_signals
from spectral.display.profile import DisplayProfile, fit_profile
from spectral.display.refine import primary_scales, smooth_tone

#: verification colours (not used in the fit)
N_TEST = 30
#: fewest fit patches: black, white, two ramp levels per channel
MIN_PATCHES = 14
#: share of the fit patches that are random mixtures (for the primary scales)
MIX_SHARE = 0.2
#: a re-check advises calibrating again above this mean ΔE00 of the test colours ...
RECALIBRATE_DE00 = 1.0
#: ... or this ΔE00 of white against the white measured during the calibration
RECALIBRATE_WHITE_DE00 = 1.5

Progress = Callable[[int, int, str], None]  # (done, total, phase)


@dataclass(frozen=True)
class Patch:
    """One uniform patch: its role ("black", "white", "ramp", "mix", "test"), the six
    signals in [0, 1] and, for a ramp, the channel."""

    kind: str
    signals: tuple[float, ...]
    channel: int | None = None


@dataclass
class Measured:
    """Patches and their spectra, resampled on ``wavelengths`` (nm, the profile grid)."""

    patches: list[Patch]
    spectra: np.ndarray                 # (K, M) W sr⁻¹ m⁻² nm⁻¹
    wavelengths: np.ndarray = field(default_factory=lambda: WAVELENGTHS.copy())

    @property
    def signals(self) -> np.ndarray:
        return np.array([p.signals for p in self.patches], float)


class DisplayCalibrationError(RigError):
    """A calibration that cannot run as asked (bad option, no way to show patches)."""


class Stopped(DisplayCalibrationError):
    """The user stopped the calibration; ``.partial`` holds the patches measured so far."""

    def __init__(self, message: str, partial: Measured | None = None):
        super().__init__(message)
        self.partial = partial


def calibration_patches(n: int, n_channels: int = 6, seed: int = 0) -> list[Patch]:
    """``n`` fit patches (module docstring, step 1); ``n >= MIN_PATCHES``."""
    if n < MIN_PATCHES:
        raise DisplayCalibrationError(f"need at least {MIN_PATCHES} fit patches, got {n}")
    n_mix = int(round(MIX_SHARE * n))
    levels = max(2, (n - 2 - n_mix) // n_channels)
    n_mix = n - 2 - levels * n_channels
    rng = np.random.default_rng([seed, 13])
    out = [Patch("black", (0.0,) * n_channels), Patch("white", (1.0,) * n_channels)]
    for ch in range(n_channels):
        for d in np.linspace(0.0, 1.0, levels + 1)[1:]:
            s = np.zeros(n_channels)
            s[ch] = d
            out.append(Patch("ramp", tuple(s), ch))
    out += [Patch("mix", tuple(s)) for s in rng.random((n_mix, n_channels))]
    order = rng.permutation(len(out))
    return [out[i] for i in order]


def measure_patches(patches, screen, meter, *, on_progress: Progress | None = None,
                    should_stop: Callable[[], bool] | None = None, phase: str = "fit",
                    wavelengths: np.ndarray = WAVELENGTHS) -> Measured:
    """Show and measure each patch; raises :class:`Stopped` when ``should_stop()`` says so."""
    spectra = []
    for i, patch in enumerate(patches):
        if should_stop is not None and should_stop():
            partial = Measured(list(patches[:i]), np.array(spectra).reshape(i, len(wavelengths)),
                               np.asarray(wavelengths, float))
            raise Stopped(f"calibration stopped after {i} of {len(patches)} patches", partial)
        screen.show(np.asarray(patch.signals, float))
        wl, values, _status = meter.measure_spectrum()
        spectra.append(resample(wl, values, wavelengths, what="measured spectrum"))
        if on_progress is not None:
            on_progress(i + 1, len(patches), phase)
    return Measured(list(patches), np.array(spectra), np.asarray(wavelengths, float))


def _ramp_source(m: Measured) -> dict:
    rows = [i for i, p in enumerate(m.patches) if p.kind in ("black", "white", "ramp")]
    label = {"black": "black", "white": "white"}
    chan = [label.get(m.patches[i].kind, str(m.patches[i].channel)) for i in rows]
    drive = [1.0 if m.patches[i].kind == "white" else
             (0.0 if m.patches[i].kind == "black" else m.patches[i].signals[m.patches[i].channel])
             for i in rows]
    return {"wavelengths": m.wavelengths, "channel": chan, "drive": np.array(drive),
            "spectra": m.spectra[rows]}


def fit_calibration(m: Measured, *, name: str = "calibrated", wiring: dict | None = None,
                    channel_names: tuple[str, ...] = ()) -> DisplayProfile:
    """The profile of the measured fit patches (module docstring, step 3)."""
    ramp = fit_profile(_ramp_source(m), name=name, wiring=wiring, channel_names=channel_names,
                       wavelengths=m.wavelengths)
    smooth = DisplayProfile(**{**_fields(ramp), "tone": smooth_tone(ramp.tone)})
    mixed = [i for i, p in enumerate(m.patches) if p.kind in ("mix", "white")]
    scales = primary_scales(smooth, m.signals[mixed], smooth.spectra_to_XYZ(m.spectra[mixed]))
    n_ramp = sum(p.kind == "ramp" for p in m.patches)
    note = (f"Calibrated from {len(m.patches)} spectroradiometer patches ({n_ramp} ramp, "
            f"{len(mixed)} mixture/white); primary scales from the mixtures "
            f"{np.round(scales, 4).tolist()}; {ramp.description.split('; ', 1)[-1]}")
    return DisplayProfile(**{**_fields(smooth), "primaries": smooth.primaries * scales[:, None],
                             "additive": True, "description": note})


def _fields(p: DisplayProfile) -> dict:
    keys = ("name", "wavelengths", "primaries", "black", "tone", "wiring", "additive",
            "channel_names", "units", "description")
    return {k: getattr(p, k) for k in keys}


def verification_targets(profile: DisplayProfile, n: int = N_TEST, seed: int = 0,
                         margin: float = 1.15) -> np.ndarray:
    """(n, 3) intended XYZ: seeded CIELAB colours (L* 25–90, |a*|, |b*| ≤ 70) whose chroma
    scaled by ``margin`` still lies in the fitted gamut (off its boundary, where the real
    display may differ from the fit)."""
    rng = np.random.default_rng([seed, 30])
    found: list[np.ndarray] = []
    while sum(len(f) for f in found) < n:
        Lab = np.column_stack([rng.uniform(25, 90, 256), rng.uniform(-70, 70, (256, 2))])
        wide = Lab * np.array([1.0, margin, margin])
        ok = in_gamut(Lab_to_XYZ(wide, profile.white), profile)
        found.append(Lab_to_XYZ(Lab[ok], profile.white))
    return np.concatenate(found)[:n]


def target_patches(profile: DisplayProfile, XYZ: np.ndarray, method: str = "spectral"):
    """The test patches showing intended colours ``XYZ`` (K, 3) through the profile."""
    signals = XYZ_to_display_signals(XYZ, profile, method, out_of_gamut="clip")
    return [Patch("test", tuple(s)) for s in np.asarray(signals, float)]


def delta_E_figures(profile: DisplayProfile, intended: np.ndarray, spectra: np.ndarray) -> dict:
    """ΔE00 and ΔE*ab of measured spectra (K, M) against intended XYZ (K, 3)."""
    shown = profile.spectra_to_XYZ(spectra)
    lab_i, lab_s = XYZ_to_Lab(intended, profile.white), XYZ_to_Lab(shown, profile.white)
    de00 = delta_E00(lab_i, lab_s)
    deab = np.linalg.norm(lab_i - lab_s, axis=-1)
    return {"n": int(len(de00)), "dE00_mean": float(de00.mean()),
            "dE00_p95": float(np.percentile(de00, 95)), "dE00_max": float(de00.max()),
            "dEab_mean": float(deab.mean()), "dEab_max": float(deab.max()),
            "dE00": de00.round(4).tolist()}


def verify(profile: DisplayProfile, screen, meter, *, n: int = N_TEST, seed: int = 0,
           method: str = "spectral", **measure_kw) -> tuple[dict, list[Patch], np.ndarray]:
    """Show the verification colours and measure them -> (figures, patches, intended XYZ)."""
    intended = verification_targets(profile, n, seed)
    patches = target_patches(profile, intended, method)
    m = measure_patches(patches, screen, meter, phase="verify",
                        wavelengths=profile.wavelengths, **measure_kw)
    return delta_E_figures(profile, intended, m.spectra), patches, intended


def drift_check(profile: DisplayProfile, patches, intended, screen, meter, *,
                white_ref: np.ndarray | None = None, before: dict | None = None,
                **measure_kw) -> dict:
    """Measure white and the verification patches again (module docstring, step 5).

    ``white_ref`` (3,): white XYZ (profile scale) measured at calibration time; default the
    profile's white. ``before``: the verification figures, for ``dE00_mean_increase``."""
    white = Patch("white", (1.0,) * profile.n_primaries)
    m = measure_patches([white, *patches], screen, meter, phase="re-check",
                        wavelengths=profile.wavelengths, **measure_kw)
    figures = delta_E_figures(profile, intended, m.spectra[1:])
    w = profile.spectra_to_XYZ(m.spectra[0])
    ref = profile.white if white_ref is None else np.asarray(white_ref, float)
    white_de = float(delta_E00(XYZ_to_Lab(w, profile.white), XYZ_to_Lab(ref, profile.white)))
    figures.update(white_dE00=white_de,
                   white_luminance_change_pct=float(100.0 * (w[1] / ref[1] - 1.0)),
                   white_xy=(w[:2] / w.sum()).round(5).tolist(),
                   recalibrate=bool(figures["dE00_mean"] > RECALIBRATE_DE00
                                    or white_de > RECALIBRATE_WHITE_DE00))
    if before is not None:
        figures["dE00_mean_increase"] = figures["dE00_mean"] - before["dE00_mean"]
    return figures


@dataclass
class Calibration:
    """A finished calibration: the profile, its figures and what the re-check needs."""

    profile: DisplayProfile
    report: dict
    test_patches: list[Patch]
    intended: np.ndarray
    options: dict = field(default_factory=dict)  # what :func:`calibrate` was asked (refit)

    def recheck(self, screen, meter, **measure_kw) -> dict:
        """:func:`drift_check` of this calibration; also stored in ``report["drift"]``."""
        self.report["drift"] = drift_check(self.profile, self.test_patches, self.intended,
                                           screen, meter, before=self.report["verification"],
                                           white_ref=self.report["white_measured_XYZ"],
                                           **measure_kw)
        return self.report["drift"]

    def refit(self, screen, meter, **measure_kw) -> Calibration:
        """Calibrate again with the same options (after a re-check advised it)."""
        return calibrate(screen, meter, **self.options, **measure_kw)


def calibrate(screen, meter, *, n_patches: int = 120, seed: int = 0, method: str = "spectral",
              name: str = "calibrated", wiring: dict | None = None,
              channel_names: tuple[str, ...] = (), n_test: int = N_TEST,
              **measure_kw) -> Calibration:
    """Steps 1–4 of the module docstring. ``measure_kw``: ``on_progress``, ``should_stop``."""
    if method not in DISPLAY_METHODS:
        raise DisplayCalibrationError(
            f"display method {method!r} unknown; known: {', '.join(DISPLAY_METHODS)}")
    patches = calibration_patches(n_patches, seed=seed)
    m = measure_patches(patches, screen, meter, **measure_kw)
    profile = fit_calibration(m, name=name, wiring=wiring, channel_names=channel_names)
    figures, tests, intended = verify(profile, screen, meter, n=n_test, seed=seed,
                                      method=method, **measure_kw)
    white = next(i for i, p in enumerate(m.patches) if p.kind == "white")
    report = {"patches": len(patches), "method": method, "seed": seed,
              "white_measured_XYZ": profile.spectra_to_XYZ(m.spectra[white]).round(4).tolist(),
              "white_xy": (profile.white[:2] / profile.white.sum()).round(5).tolist(),
              "peak_luminance_cd_m2": profile.peak_luminance(), "verification": figures}
    options = {"n_patches": n_patches, "seed": seed, "method": method, "name": name,
               "wiring": wiring, "channel_names": channel_names, "n_test": n_test}
    return Calibration(profile, report, tests, intended, options)
