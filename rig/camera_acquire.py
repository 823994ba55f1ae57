"""The camera's part of an acquisition step: per band, filter, HDR bracket, darks, ROI.

A mixin of :class:`rig.runner.Runner` (which holds the devices, plan, journal, store and
the HDR state these methods read); :mod:`rig.spectro_acquire` is the spectroradiometer's
counterpart. Kept apart so the runner stays about control and commit, this about measuring.

Determinism (simulation): each frame's noise is seeded from (seed, step, band, ladder
index) and each dark frame's from (seed, epoch, ladder index).
"""

from __future__ import annotations

import numpy as np

from rig.hdr import auto_bracket, ladder, merge_hdr, roi_snr
from rig.journal import Dark, Sample
from rig.plan import Step

_DARK_STREAM, _FRAME_STREAM = 1, 0


def seed_camera(camera, key: tuple[int, ...]) -> None:
    """Make the next frame's noise a function of ``key`` (simulated cameras only)."""
    if hasattr(camera, "seed_frame"):
        camera.seed_frame(key)
    elif hasattr(camera, "rng"):
        camera.rng = np.random.default_rng([int(v) & 0xFFFFFFFF for v in key])



class CameraMeasurement:
    """Band measurement through the filter turret and the camera (a Runner mixin)."""

    def _measure_bands(self, index: int, step: Step, target: np.ndarray) -> list[Sample]:
        return [self._measure_band(index, step, band, target) for band in step.bands]

    def _measure_band(self, index: int, step: Step, band: int, target: np.ndarray) -> Sample:
        slot = self.config.slot(band)
        self.dev.filters.set_position(slot)    # the driver confirms with pos?
        self._filter_slot = slot
        key = f"{'white' if step.is_white else 'sample'}:{band}"
        k_min, k_max = self._k_range
        bracket = auto_bracket(lambda k: self._frame(index, band, k, target),
                               self._k.get(key, 0), k_min=k_min, k_max=k_max,
                               saturation=self.config.full_scale,
                               low_fraction=self.plan.hdr.low_fraction,
                               max_frames=self.plan.hdr.max_frames, roi=self._roi,
                               enough=lambda k, f: self._enough(band, step.is_white, k, f))
        darks = np.stack([self._dark(k)[self._roi] for k in bracket.indices])
        frames = np.stack([f[self._roi] for f in bracket.frames])
        exposures = ladder(np.array(bracket.indices), self.plan.hdr.start_s, self.plan.hdr.factor)
        res = merge_hdr(frames, exposures, darks, saturation=self.config.full_scale,
                        read_noise_dn=self.config.read_noise_dn, gain=self.config.gain_e_per_dn)
        unsaturated = [k for k, f in zip(bracket.indices, frames, strict=True)
                       if f.max() < self.config.full_scale]
        self._k[key] = max(unsaturated) if unsaturated else min(bracket.indices)
        names = ()
        if self.store_images:
            names = tuple(self.store.put(self.store.frame_name(index, band, k), f)
                          for k, f in zip(bracket.indices, bracket.frames, strict=True))
        rate = res.rate
        if step.is_white:
            self._white_rate[str(band)] = float(np.mean(rate))
        return Sample(step=index, band=band, pose=step.pose, signal=float(np.mean(rate)),
                      var=float(np.var(rate) / rate.size), exposures=bracket.indices,
                      n_saturated=int(res.saturated.sum()), timestamp=self._now(), images=names)

    def _enough(self, band: int, white: bool, k: int, roi_frame: np.ndarray) -> bool:
        """A dim frame is enough when its ROI mean reaches the SNR target, or (samples) when
        its noise is below ``noise_floor`` of the band's white-reference rate."""
        hdr, dark = self.plan.hdr, self._dark(k)[self._roi]
        gain, read = self.config.gain_e_per_dn, self.config.read_noise_dn
        if hdr.target_snr > 0 and roi_snr(roi_frame, dark, gain=gain,
                                          read_noise_dn=read) >= hdr.target_snr:
            return True
        white_rate = self._white_rate.get(str(band))
        if white or hdr.noise_floor <= 0 or not white_rate:
            return False
        t = float(ladder(k, hdr.start_s, hdr.factor))
        signal = max(float(np.mean(roi_frame - dark)), 0.0)
        sigma_rate = np.sqrt((signal / gain + 2 * read ** 2) / roi_frame.size) / t
        return sigma_rate <= hdr.noise_floor * white_rate

    def _frame(self, index: int, band: int, k: int, target: np.ndarray) -> np.ndarray:
        cam = self.dev.camera
        cam.exposure_s = float(ladder(k, self.plan.hdr.start_s, self.plan.hdr.factor))
        if self.seed is not None:
            seed_camera(cam, (self.seed, _FRAME_STREAM, index, band, k + 1000))
        frame, meta = cam.acquire()
        if "stage_deg" in meta:                 # the camera saw the world: verify where
            self._check_position(target, "during the exposure", meta["stage_deg"])
        return frame

    def _dark(self, k: int) -> np.ndarray:
        """The epoch's dark frame at ladder index ``k`` (taken, stored and cached on first use)."""
        if k not in self._darks:
            cam = self.dev.camera
            cam.exposure_s = float(ladder(k, self.plan.hdr.start_s, self.plan.hdr.factor))
            if self.seed is not None:
                seed_camera(cam, (self.seed, _DARK_STREAM, self._epoch, k + 1000))
            frame, _ = cam.acquire(dark=True)
            name = self.store.put(self.store.dark_name(self._epoch, k), frame)
            self._darks[k] = np.asarray(frame)
            self._new_darks.append(Dark(self._epoch, k, float(np.mean(frame[self._roi])), name))
        return self._darks[k]
