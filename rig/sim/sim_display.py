"""A simulated six-primary display, seen by the simulated PR-655 through a shared world.

The display shows one patch (six drive signals) at a time; :class:`DisplayWorld` is a
:class:`rig.sim.world.SimWorld` whose radiance is the display's, so a :class:`SimPR655`
behind a pty measures the patch on screen. The model holds what a calibration does not
know (all seeded, none written to the fitted profile):

* primaries: smooth, skewed LED/filter-like SPDs (a skewed Gaussian with a weak side
  band each), black: a flat-ish leakage at ``1 / contrast`` of white;
* drive quantisation to ``bits`` (the output window is 8-bit);
* signal crosstalk: the drives pass a near-identity matrix before the tone curves
  (neighbouring channels of one projector leak into each other);
* per-channel tone curves: a blend of a power law and a smoothstep with a toe,
  distinct per channel (not a pure gamma);
* non-additivity: the output falls by ``loss`` times the luminance share of every
  channel but the brightest (a power supply that sags when several channels are on);
* drift: a warm-up (output ``1 - warmup · exp(-t / tau)``) and a slow per-channel decay
  per 1000 h of use (blue fastest), on the world's clock plus :meth:`SimDisplay.age`.
"""

from __future__ import annotations

import numpy as np

from rig.sim.world import SimWorld
from spectral.core.colorimetry import spectra_to_XYZ

#: (peak nm, width nm, skew, side band nm, side band weight) of the six primaries
PRIMARIES = ((446.0, 11.0, 0.8, 560.0, 0.010), (473.0, 13.0, 1.2, 540.0, 0.015),
             (514.0, 17.0, 0.6, 600.0, 0.020), (548.0, 18.0, -0.5, 480.0, 0.025),
             (594.0, 14.0, -0.4, 520.0, 0.015), (636.0, 12.0, -0.7, 700.0, 0.040))
#: channel names and the dual-projector wiring of the bundled six-primary profile
CHANNELS = ("B1", "B2", "G1", "G2", "R1", "R2")
WIRING = {"kind": "dual-rgb", "map": [[4, 2, 0], [5, 3, 1]]}
#: relative peak radiance per channel: a white near D65
GAINS = (0.88, 0.70, 0.46, 0.50, 0.55, 0.88)
#: per-channel decay per 1000 h of use (fraction of output lost)
DECAY_PER_KH = (0.060, 0.050, 0.030, 0.025, 0.015, 0.012)


def _skewed(wl: np.ndarray, peak, width, skew) -> np.ndarray:
    z = (wl - peak) / width
    return np.exp(-0.5 * z**2) * (1.0 + np.tanh(skew * z)) / 2.0 + np.exp(-0.5 * z**2) / 2.0


def primary_spds(wl: np.ndarray, peak_radiance: float) -> np.ndarray:
    """(6, M) full-drive SPDs (W sr⁻¹ m⁻² nm⁻¹) of the six channels on ``wl`` (nm)."""
    rows = []
    for (peak, width, skew, side, weight), gain in zip(PRIMARIES, GAINS, strict=True):
        s = _skewed(wl, peak, width, skew) + weight * np.exp(-0.5 * ((wl - side) / 30.0) ** 2)
        rows.append(gain * s / s.max())
    return peak_radiance * np.array(rows)


class SimDisplay:
    """The display (module docstring). ``show(signals)`` puts a patch on screen;
    ``radiance(wavelengths, t)`` is what leaves the screen at simulated time ``t``.

    Parameters
    ----------
    seed : draws the tone curves and crosstalk (same seed, same display).
    peak_radiance : peak spectral radiance of the brightest primary (W sr⁻¹ m⁻² nm⁻¹).
    contrast : white / black luminance.
    crosstalk : largest signal leak between neighbouring channels of one projector.
    loss : non-additive loss at full white (fraction of output).
    warmup, tau_s : warm-up deficit at t = 0 and its time constant.
    bits : drive quantisation.
    """

    def __init__(self, seed: int = 0, *, peak_radiance: float = 0.004, contrast: float = 1500.0,
                 crosstalk: float = 0.015, loss: float = 0.02, warmup: float = 0.004,
                 tau_s: float = 900.0, bits: int = 8):
        rng = np.random.default_rng([seed, 655])
        self.peak_radiance, self.contrast, self.loss = peak_radiance, contrast, loss
        self.warmup, self.tau_s, self.levels = warmup, tau_s, 2**bits - 1
        self.gamma = rng.uniform(1.9, 2.5, 6)
        self.blend = rng.uniform(0.15, 0.35, 6)    # share of the smoothstep in each curve
        self.toe = rng.uniform(0.005, 0.02, 6)
        self.crosstalk = self._crosstalk(rng, crosstalk)
        self.age_s = 0.0
        self.signals = np.zeros(6)
        self.patches_shown = 0
        self._cache: dict = {}

    @staticmethod
    def _crosstalk(rng, amount: float) -> np.ndarray:
        X = np.eye(6)
        for proj in WIRING["map"]:           # each projector's R, G, B leak into their neighbours
            for a, b in zip(proj[:-1], proj[1:], strict=True):
                X[a, b], X[b, a] = rng.uniform(0.3, 1.0, 2) * amount
        return X

    # -- what the calibration drives ------------------------------------------------------
    def show(self, signals) -> None:
        """Put a uniform patch of six drive signals in [0, 1] on the screen."""
        s = np.clip(np.asarray(signals, float).reshape(6), 0.0, 1.0)
        self.signals = np.round(s * self.levels) / self.levels
        self.patches_shown += 1

    def age(self, hours: float) -> None:
        """Let ``hours`` of use pass (the slow decay; a virtual clock need not move)."""
        self.age_s += 3600.0 * float(hours)

    # -- the hidden model ---------------------------------------------------------------
    def tone(self, drive: np.ndarray) -> np.ndarray:
        """Linear light (6,) of effective drives (6,): power law blended with a smoothstep."""
        d = np.clip(drive, 0.0, 1.0)
        smooth = d * d * (3.0 - 2.0 * d)
        raw = (1 - self.blend) * d**self.gamma + self.blend * smooth
        return (np.maximum(raw - self.toe * (1 - d) * d, 0.0))

    def channel_factors(self, t: float) -> np.ndarray:
        """(6,) output of each channel relative to a new, warm display at time ``t`` (s)."""
        warm = 1.0 - self.warmup * np.exp(-t / self.tau_s)
        return warm * (1.0 - np.asarray(DECAY_PER_KH) * (t + self.age_s) / 3.6e6)

    def radiance(self, wavelengths: np.ndarray, t: float) -> np.ndarray:
        """Spectral radiance (M,) of the patch on screen at simulated time ``t``."""
        spd, lum_full, black = self._spectra(np.asarray(wavelengths, float))
        lin = self.tone(self.crosstalk @ self.signals) * self.channel_factors(t)
        lum = lin * lum_full
        others = (lum.sum() - lum.max()) / lum_full.sum()  # 0 for one channel, ~0.7 at white
        return black + (1.0 - self.loss * others) * (lin @ spd)

    def _spectra(self, wl: np.ndarray):
        """Primaries (6, M), their luminances (6,) and black (M,) on ``wl`` (cached)."""
        key = wl.tobytes()
        if key not in self._cache:
            spd = primary_spds(wl, self.peak_radiance)
            lum = spectra_to_XYZ(spd, wl)[:, 1]
            black = spd.sum(axis=0).mean() / self.contrast * (0.7 + 0.3 * wl / wl.max())
            self._cache[key] = spd, lum, black
        return self._cache[key]


class DisplayWorld(SimWorld):
    """A world whose spectroradiometer looks at a screen: :meth:`radiance` is the display's."""

    def __init__(self, display: SimDisplay, **kwargs):
        super().__init__(**kwargs)
        self.display = display

    def lamp_spd(self, wavelengths: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(wavelengths))  # no lamp: the screen is the source

    def radiance(self, wavelengths: np.ndarray) -> np.ndarray:
        with self.lock:
            return self.display.radiance(wavelengths, self.clock.now())
