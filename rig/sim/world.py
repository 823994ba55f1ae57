"""The simulated world shared by every simulator: stage positions, filter, lamp, sample, time.

The serial simulators write to it as they execute commands (a stage simulator updates
the axes it drives, the filter wheel its slot); the simulated camera and
spectroradiometer read it to "see" the virtual sample through the current geometry and
filter. The mapping from stage angles to local angles is injected (``geometry``);
the default is the rig's kinematics, :func:`rig.kinematics.stage_to_sample_angles`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping

import numpy as np

import spectral
from rig.kinematics import AXES, angles_to_vectors, stage_to_sample_angles
from rig.sim.faults import LampDrift
from rig.sim.samples import LambertSample, VirtualSample
from rig.sim.timing import SimClock
from rig.timing import TimingModel
from spectral.core.wavelengths import WAVELENGTHS

Geometry = Callable[[Mapping[str, float]], tuple]

#: lamp spectrum of the spectroradiometer path (the band model's lamp is inside H)
LAMP_NAME = "Kinoton 75P"


class SimWorld:
    """State of the simulated rig.

    Parameters
    ----------
    sample : VirtualSample, default a 50 % grey Lambertian.
    geometry : callable(stage mapping axis -> deg) -> (theta_i, phi_i, theta_o, phi_o) radians.
    clock : SimClock, default real time scaled 1000×.
    timing : TimingModel shared with the simulators (and the planner).
    bands : spectral.BandModel, default ``BandModel.default(wavelengths)``; row k is filter
        slot k + 1. ``H @ (π f cos θi)`` is the signal as a fraction of full scale at the
        camera's ``reference_exposure_s``.
    lamp_drift : LampDrift, default none.
    lamp_irradiance : float
        Peak spectral irradiance (W m⁻² nm⁻¹) on the sample, for the spectroradiometer.
    axes : names of the stage axes (default the kinematics' ``AXES``), all starting at 0.
    """

    def __init__(self, sample: VirtualSample | None = None, geometry: Geometry | None = None, *,
                 clock: SimClock | None = None, timing: TimingModel | None = None, bands=None,
                 wavelengths: np.ndarray = WAVELENGTHS, lamp_drift: LampDrift | None = None,
                 lamp_irradiance: float = 0.05, axes: tuple[str, ...] = AXES):
        self.sample = sample if sample is not None else LambertSample(0.5)
        self.geometry = geometry or stage_to_sample_angles
        self.clock = clock or SimClock(1000.0)
        self.timing = timing or TimingModel()
        self._bands = bands
        self._band_grid = np.asarray(wavelengths, float)
        self._lamp_cache: dict[bytes, np.ndarray] = {}
        self.lamp_drift = lamp_drift or LampDrift()
        self.lamp_irradiance = float(lamp_irradiance)
        self.lamp_on = True
        self.filter_slot = 1
        # axis -> (from_deg, to_deg, t_start, t_end): a stage moves linearly in sim time
        self._motion = {axis: (0.0, 0.0, 0.0, 0.0) for axis in axes}
        self.lock = threading.RLock()

    @property
    def bands(self):
        """The band model (loaded on first use: stage-only simulations never need it)."""
        if self._bands is None:
            self._bands = spectral.BandModel.default(self._band_grid)
        return self._bands

    @property
    def wavelengths(self) -> np.ndarray:
        return np.asarray(self.bands.wavelengths, float)

    # -- state written by the simulators ------------------------------------------------
    def move_stage(self, axis: str, to_deg: float, duration_s: float = 0.0) -> float:
        """Start moving ``axis`` from where it is now to ``to_deg`` over ``duration_s``
        simulated seconds; returns the simulated end time."""
        with self.lock:
            if axis not in self._motion:
                raise KeyError(f"unknown stage axis {axis!r}; axes: {tuple(self._motion)}")
            now = self.clock.now()
            start = self._position(axis, now)
            self._motion[axis] = (start, float(to_deg), now, now + max(duration_s, 0.0))
            return now + max(duration_s, 0.0)

    def set_stage(self, axis: str, deg: float) -> None:
        """Put ``axis`` at ``deg`` at once (stop, or test set-up)."""
        self.move_stage(axis, deg, 0.0)

    def stop_stage(self, axis: str) -> float:
        """Stop ``axis`` where it is now; returns that position (degrees)."""
        with self.lock:
            here = self._position(axis, self.clock.now())
            self.set_stage(axis, here)
            return here

    def motion_end(self, axis: str) -> float:
        """Simulated time at which ``axis`` stops (in the past when it is at rest)."""
        with self.lock:
            return self._motion[axis][3]

    def _position(self, axis: str, now: float) -> float:
        d0, d1, t0, t1 = self._motion[axis]
        if now >= t1 or t1 <= t0:
            return d1
        return d0 + (d1 - d0) * (now - t0) / (t1 - t0)

    def stage(self) -> dict[str, float]:
        """Current stage positions (axis -> degrees) at the current simulated time."""
        with self.lock:
            now = self.clock.now()
            return {axis: self._position(axis, now) for axis in self._motion}

    def set_filter(self, slot: int) -> None:
        with self.lock:
            self.filter_slot = int(slot)

    # -- what the sensors see -----------------------------------------------------------
    def local_angles(self) -> tuple[float, float, float, float]:
        """(theta_i, phi_i, theta_o, phi_o) radians of light and camera in the sample frame."""
        return tuple(float(a) for a in self.geometry(self.stage()))

    def directions(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors wi, wo (3,) in the sample frame."""
        ti, pi_, to, po = self.local_angles()
        return angles_to_vectors(ti, pi_), angles_to_vectors(to, po)

    def lamp_factor(self) -> float:
        """Lamp output relative to nominal now (1 without drift, 0 when off)."""
        return self.lamp_drift.factor(self.clock.now()) if self.lamp_on else 0.0

    def _reflected(self, wavelengths: np.ndarray) -> np.ndarray:
        """π f(wi, wo, λ) cos θi (M,): the reflectance factor times foreshortening."""
        wi, wo = self.directions()
        f = np.asarray(self.sample.brdf(wi, wo, wavelengths), float).reshape(-1)
        return np.pi * f * max(float(wi[2]), 0.0)

    def band_signal(self, slot: int | None = None) -> float:
        """Signal of filter ``slot`` (default current) as a fraction of full scale at the
        reference exposure; 0 for an empty slot (beyond the band model's N bands)."""
        slot = self.filter_slot if slot is None else int(slot)
        if not 1 <= slot <= self.bands.n_bands:
            return 0.0
        reflected = self._reflected(self.wavelengths)
        return self.lamp_factor() * float(self.bands.H[slot - 1] @ reflected)

    def lamp_spd(self, wavelengths: np.ndarray) -> np.ndarray:
        """Spectral irradiance (W m⁻² nm⁻¹) on the sample (M,), including drift."""
        wl = np.asarray(wavelengths, float)
        key = wl.tobytes()
        if key not in self._lamp_cache:  # loading the SPD is slow: never inside a reply
            e = np.asarray(spectral.illuminant(LAMP_NAME, wl), float)
            self._lamp_cache[key] = e / e.max()
        return self.lamp_irradiance * self.lamp_factor() * self._lamp_cache[key]

    def radiance(self, wavelengths: np.ndarray) -> np.ndarray:
        """Spectral radiance (W sr⁻¹ m⁻² nm⁻¹) the spectroradiometer sees: E(λ) f cos θi."""
        wl = np.asarray(wavelengths, float)
        return self.lamp_spd(wl) * self._reflected(wl) / np.pi


class SimWorldHooks:
    """The runner's hooks (:class:`rig.hooks.RunHooks`) of a simulated rig on ``world``.

    Timestamps are the simulated clock's; elapsed time and ETA too on a virtual clock,
    whose wall-clock time says nothing (a 9-hour plan runs in minutes), wall-clock time
    otherwise. On resume the world is put back where the last committed step left it
    (stages, filter, a virtual clock's time): what a real rig does by itself, since
    killing the software does not move the stages.
    """

    def __init__(self, world: SimWorld):
        self.world = world

    def now(self) -> float:
        return self.world.clock.now()

    def elapsed_clock(self) -> float:
        return self.world.clock.now() if self.world.clock.virtual else time.monotonic()

    def restore(self, state: dict) -> None:
        for axis, deg in state["stage"].items():
            self.world.set_stage(axis, deg)
        if "filter" in state:                   # camera runs (the turret's slot)
            self.world.set_filter(state["filter"])
        if self.world.clock.virtual:
            self.world.clock.advance_to(state["t"])
