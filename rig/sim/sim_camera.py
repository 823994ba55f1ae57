"""Simulated monochrome camera (ORCA-ER class) implementing the ``Camera`` protocol.

The frame shows the virtual sample through the current geometry and filter
(:meth:`SimWorld.band_signal`): per pixel, the expected photo-electrons are

    e = scene(y, x) · band_signal · full_well / reference_exposure_s · exposure_s · gain
        + dark_current · exposure_s

then shot noise (Poisson; drawn as a Gaussian of the same variance where e ≥ 100, which
is 4× faster on a full frame and differs from Poisson by a skew below 0.1 σ), read noise
(Gaussian, e⁻), conversion to ADU
(``e_per_adu / gain``), a bias, rounding, and clipping to the ADC range
(12 bit: 0..4095, stored in uint16; values at 4095 are saturated). Seeded.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from rig.drivers.camera import TriggerMode, check_roi
from rig.errors import RigError
from rig.sim.world import SimWorld

Scene = Callable[[tuple[int, int]], np.ndarray]

#: below this many expected electrons shot noise is drawn from the exact Poisson law
POISSON_EXACT_BELOW = 100.0


def uniform_scene(shape: tuple[int, int]) -> np.ndarray:
    """The sample fills the field of view."""
    return np.ones(shape)


class SimCamera:
    """Camera protocol on a :class:`SimWorld`.

    Parameters
    ----------
    world : SimWorld
    scene : callable(shape (h, w)) -> weights (h, w) in [0, 1] of the sample in each pixel
        (unbinned, ROI-cropped), default uniform.
    sensor_shape : (height, width), default ORCA-ER 1024 × 1344.
    bit_depth : ADC bits (12).
    full_well_e, read_noise_e, dark_e_per_s, e_per_adu, bias_adu : sensor constants.
    reference_exposure_s : exposure at which ``band_signal`` = 1 fills the full well.
    seed : noise seed.
    """

    def __init__(self, world: SimWorld, scene: Scene = uniform_scene, *,
                 sensor_shape: tuple[int, int] = (1024, 1344), bit_depth: int = 12,
                 full_well_e: float = 18000.0, read_noise_e: float = 8.0,
                 dark_e_per_s: float = 0.1, e_per_adu: float = 4.5, bias_adu: float = 100.0,
                 reference_exposure_s: float = 0.1, seed: int = 0):
        self.world, self.scene = world, scene
        self._sensor_shape = tuple(int(v) for v in sensor_shape)
        self._bit_depth = int(bit_depth)
        self.full_well_e, self.read_noise_e = full_well_e, read_noise_e
        self.dark_e_per_s, self.e_per_adu, self.bias_adu = dark_e_per_s, e_per_adu, bias_adu
        self.reference_exposure_s = reference_exposure_s
        self.rng = np.random.default_rng(seed)
        self.exposure_s = 0.01
        self.gain = 1.0
        self.binning = 1
        self.trigger = TriggerMode.SOFTWARE
        self._roi = (0, 0, self._sensor_shape[1], self._sensor_shape[0])
        self.frames = 0

    @property
    def sensor_shape(self) -> tuple[int, int]:
        return self._sensor_shape

    @property
    def bit_depth(self) -> int:
        return self._bit_depth

    @property
    def saturation_adu(self) -> int:
        return 2**self._bit_depth - 1

    @property
    def roi(self) -> tuple[int, int, int, int]:
        return self._roi

    @roi.setter
    def roi(self, value) -> None:
        self._roi = check_roi(value, self._sensor_shape, self.binning)

    def expected_electrons(self, dark: bool = False) -> np.ndarray:
        """Noise-free electrons per (binned) pixel for the current state (h, w)."""
        if self.exposure_s <= 0:
            raise RigError(f"exposure must be > 0 s, got {self.exposure_s}")
        weights = self._weights()
        rate = 0.0 if dark else self.world.band_signal() * self.full_well_e \
            / self.reference_exposure_s
        dark_e = np.float32(self.dark_e_per_s * self.exposure_s * self.binning**2)
        return weights * np.float32(rate * self.exposure_s * self.gain) + dark_e

    def _weights(self) -> np.ndarray:
        """Binned, ROI-cropped scene weights (h, w) float32, cached per ROI/binning/scene."""
        key = (self._roi, self.binning, self.scene)
        if getattr(self, "_weights_key", None) != key:
            x, y, w, h = self._roi
            b = self.binning
            hb, wb = h // b, w // b
            full = np.asarray(self.scene(self._sensor_shape), np.float32)
            crop = full[y:y + hb * b, x:x + wb * b]
            self._weights_cache = crop.reshape(hb, b, wb, b).sum(axis=(1, 3))
            self._weights_key = key
        return self._weights_cache

    def acquire(self, *, dark: bool = False) -> tuple[np.ndarray, dict[str, Any]]:
        """Expose (simulated time passes: exposure + readout), then read one frame."""
        if self.trigger is TriggerMode.EXTERNAL:
            raise RigError("SimCamera has no external trigger input; use SOFTWARE or INTERNAL")
        with self.world.lock:
            expected = self.expected_electrons(dark)
            state = {"stage_deg": self.world.stage(), "filter_slot": self.world.filter_slot}
        self.world.clock.sleep(self.world.timing.exposure_time(self.exposure_s))
        electrons = self._noisy(expected)
        well = self.full_well_e * self.binning**2
        adu = np.minimum(electrons, well) * self.gain / self.e_per_adu + self.bias_adu
        frame = np.clip(np.rint(adu), 0, self.saturation_adu).astype(np.uint16)
        self.frames += 1
        meta = {"exposure_s": self.exposure_s, "gain": self.gain, "roi": self._roi,
                "binning": self.binning, "bit_depth": self._bit_depth,
                "saturation_adu": self.saturation_adu, "timestamp": self.world.clock.now(),
                "frame_index": self.frames - 1, "dark": dark, "trigger": self.trigger.value,
                "bias_adu": self.bias_adu, **state}
        return frame, meta

    def _noisy(self, expected: np.ndarray) -> np.ndarray:
        """Shot plus read noise (e⁻) around ``expected`` (see the module docstring)."""
        z = self.rng.standard_normal(expected.shape, dtype=np.float32)
        read = np.float32(self.read_noise_e)
        low = expected < POISSON_EXACT_BELOW
        if low.all():  # dark frames, faint bands: exact Poisson, no masking
            return self.rng.poisson(expected).astype(np.float32) + read * z
        electrons = expected + np.sqrt(expected + read * read) * z
        if low.any():
            electrons[low] = self.rng.poisson(expected[low]) + read * z[low]
        return electrons

    def close(self) -> None:
        """Nothing to release."""
