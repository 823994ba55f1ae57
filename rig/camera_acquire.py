"""The camera behind the filters as a run instrument: per band, filter, HDR bracket, darks, ROI.

:class:`CameraInstrument` implements :class:`rig.instrument.Instrument`; the runner moves
and checks the stages, this measures the step's bands at the pose. Its state across
steps (the exposure memory per band, the band's white-reference rate, the filter slot,
the dark epoch) goes into each step's journal state and comes back on resume, with the
epoch's dark frames from the image store. A white-reference step starts a new dark
epoch. :mod:`rig.spectroradiometer` is the other instrument.

Determinism (simulation): each frame's noise is seeded from (seed, step, band, ladder
index) and each dark frame's from (seed, epoch, ladder index).
"""

from __future__ import annotations

import math

import numpy as np

from rig.config import RigConfig
from rig.hdr import auto_bracket, ladder, merge_hdr, roi_snr
from rig.instrument import StepContext, StepRecord
from rig.journal import Dark, Journal, Sample
from rig.ordering import estimate_duration
from rig.plan import Plan
from rig.store import ImageStore

_DARK_STREAM, _FRAME_STREAM = 1, 0


def seed_camera(camera, key: tuple[int, ...]) -> None:
    """Make the next frame's noise a function of ``key`` (simulated cameras only)."""
    if hasattr(camera, "seed_frame"):
        camera.seed_frame(key)
    elif hasattr(camera, "rng"):
        camera.rng = np.random.default_rng([int(v) & 0xFFFFFFFF for v in key])


class CameraInstrument:
    """Band measurement through the filter turret ``filters`` (FW102C protocol) and
    ``camera`` (Camera protocol), with ``config``'s band slots, ROI, full scale and noise.

    seed : noise seed of a simulated run (None: leave the camera's noise alone)
    store_images : also keep every raw frame (the BTF) in the image store
    """

    name = "camera"

    def __init__(self, filters, camera, *, config: RigConfig, seed: int | None = None,
                 store_images: bool = False):
        self.filters, self.camera, self.config = filters, camera, config
        self.seed, self.store_images = seed, store_images
        r = config.roi
        self._roi = (slice(None), slice(None)) if r is None else \
            (slice(r[1], r[1] + r[3]), slice(r[0], r[0] + r[2]))

    def estimate(self, plan: Plan) -> float:
        return estimate_duration(plan, self.config.timing).total_s

    def begin(self, plan: Plan, store: ImageStore, journal: Journal, state: dict | None) -> None:
        self._hdr, self._store = plan.hdr, store
        hdr = plan.hdr
        self._k_range = (math.floor(math.log(hdr.min_s / hdr.start_s, hdr.factor) + 1e-9),
                         math.floor(math.log(hdr.max_s / hdr.start_s, hdr.factor) + 1e-9))
        self._k, self._epoch, self._filter_slot = {}, 0, 1
        self._white_rate: dict[str, float] = {}
        self._darks, self._new_darks = {}, []
        if state is None:
            return
        self._k, self._epoch, self._filter_slot = state["k"], state["epoch"], state["filter"]
        self._white_rate = dict(state.get("white", {}))
        for d in journal.darks(self._epoch):
            self._darks[d.k] = np.asarray(store.get(d.file, mmap=False))

    def measure_step(self, ctx: StepContext) -> StepRecord:
        if ctx.step.is_white:                   # a white reference starts a dark epoch
            self._epoch, self._darks, self._new_darks = ctx.index, {}, []
        samples = [self._measure_band(ctx, band) for band in ctx.step.bands]
        state = {"filter": self._filter_slot, "k": dict(self._k), "epoch": self._epoch,
                 "white": dict(self._white_rate)}
        return StepRecord(samples, list(self._new_darks), state)

    def committed(self) -> None:
        self._new_darks = []

    def _measure_band(self, ctx: StepContext, band: int) -> Sample:
        index, step, hdr, full = ctx.index, ctx.step, self._hdr, self.config.full_scale
        slot = self.config.slot(band)
        self.filters.set_position(slot)         # the driver confirms with pos?
        self._filter_slot = slot
        key = f"{'white' if step.is_white else 'sample'}:{band}"
        k_min, k_max = self._k_range
        bracket = auto_bracket(lambda k: self._frame(ctx, band, k), self._k.get(key, 0),
                               k_min=k_min, k_max=k_max, saturation=full,
                               low_fraction=hdr.low_fraction, max_frames=hdr.max_frames,
                               roi=self._roi,
                               enough=lambda k, f: self._enough(band, step.is_white, k, f))
        darks = np.stack([self._dark(k)[self._roi] for k in bracket.indices])
        frames = np.stack([f[self._roi] for f in bracket.frames])
        exposures = ladder(np.array(bracket.indices), hdr.start_s, hdr.factor)
        res = merge_hdr(frames, exposures, darks, saturation=full,
                        read_noise_dn=self.config.read_noise_dn, gain=self.config.gain_e_per_dn)
        unsaturated = [k for k, f in zip(bracket.indices, frames, strict=True) if f.max() < full]
        self._k[key] = max(unsaturated) if unsaturated else min(bracket.indices)
        names = ()
        if self.store_images:
            names = tuple(self._store.put(self._store.frame_name(index, band, k), f)
                          for k, f in zip(bracket.indices, bracket.frames, strict=True))
        rate = res.rate
        if step.is_white:
            self._white_rate[str(band)] = float(np.mean(rate))
        return Sample(step=index, band=band, pose=step.pose, signal=float(np.mean(rate)),
                      var=float(np.var(rate) / rate.size), exposures=bracket.indices,
                      n_saturated=int(res.saturated.sum()), timestamp=ctx.now(), images=names)

    def _enough(self, band: int, white: bool, k: int, roi_frame: np.ndarray) -> bool:
        """A dim frame is enough when its ROI mean reaches the SNR target, or (samples) when
        its noise is below ``noise_floor`` of the band's white-reference rate."""
        hdr, dark = self._hdr, self._dark(k)[self._roi]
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

    def _frame(self, ctx: StepContext, band: int, k: int) -> np.ndarray:
        cam = self.camera
        cam.exposure_s = float(ladder(k, self._hdr.start_s, self._hdr.factor))
        if self.seed is not None:
            seed_camera(cam, (self.seed, _FRAME_STREAM, ctx.index, band, k + 1000))
        frame, meta = cam.acquire()
        if "stage_deg" in meta:                 # the camera saw the world: verify where
            ctx.check_position(meta["stage_deg"], "during the exposure")
        return frame

    def _dark(self, k: int) -> np.ndarray:
        """The epoch's dark frame at ladder index ``k`` (taken, stored and cached on first use)."""
        if k not in self._darks:
            cam = self.camera
            cam.exposure_s = float(ladder(k, self._hdr.start_s, self._hdr.factor))
            if self.seed is not None:
                seed_camera(cam, (self.seed, _DARK_STREAM, self._epoch, k + 1000))
            frame, _ = cam.acquire(dark=True)
            name = self._store.put(self._store.dark_name(self._epoch, k), frame)
            self._darks[k] = np.asarray(frame)
            self._new_darks.append(Dark(self._epoch, k, float(np.mean(frame[self._roi])), name))
        return self._darks[k]
