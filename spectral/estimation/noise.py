"""Noise of a linear camera (shot, read, dark and quantisation), in full-scale units."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class CameraNoise:
    """Noise of a linear camera, in signal units normalised to full scale = 1.

    Defaults: Kodak KAF-8300 CCD (SBIG STF-8300M figures, gunagala performance.yaml:
    full well 25 500 e⁻, read noise 9.3 e⁻, dark current 0.04 e⁻/s) behind a 12-bit ADC
    spanning the full well.
    """

    full_well_e: float = 25500.0
    read_noise_e: float = 9.3
    bits: int = 12
    dark_current: float = 0.04  # e⁻ / (s · pixel)
    exposure_s: float = 1.0
    frames: int = 1  # frames averaged per measurement

    def variance(self, signal_fraction) -> np.ndarray:
        """Variance of a measured signal (shot + read + dark + quantisation).

        Parameters
        ----------
        signal_fraction : (...) mean signal, 0–1 of full scale (clipped to ≥ 0).

        Returns
        -------
        (...) variance in (full scale)² units, divided by ``frames``.
        """
        s = np.clip(np.asarray(signal_fraction, dtype=float), 0.0, None)
        fw = self.full_well_e
        electrons = s / fw + (self.dark_current * self.exposure_s) / fw
        read = (self.read_noise_e / fw) ** 2
        lsb = 1.0 / (2**self.bits)
        return (electrons + read + lsb**2 / 12.0) / self.frames

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)
