"""Timing model of the rig: how long a move, a filter change, an exposure or a
spectroradiometer reading takes.

The same :class:`TimingModel` gives the planner's duration estimates
(:mod:`rig.ordering`), the ``[timing]`` table of ``rig.toml`` (:mod:`rig.config`) and the
simulators' durations, so a plan's estimated time is the simulated time of its run. It
lives here, in the core; the simulator imports it (and its timing module re-exports it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TimingModel:
    """Durations of rig actions in simulated seconds (documented in docs/rig.md).

    Stage motion follows the Sigma Koki ``D:`` speed profile: start speed ``stage_start_pps``,
    linear ramp over ``stage_accel_s`` to ``stage_speed_pps``, trapezoidal (triangular for
    short moves), plus ``stage_settle_s``.
    """

    pulses_per_degree: float = 400.0
    stage_start_pps: float = 500.0
    stage_speed_pps: float = 4000.0
    stage_accel_s: float = 0.2
    stage_settle_s: float = 0.05
    home_speed_pps: float = 2000.0
    command_s: float = 0.005
    filter_slots: int = 16
    filter_base_s: float = 0.25
    filter_per_slot_s: float = 0.15
    readout_s: float = 0.112
    spectro_overhead_s: float = 1.0
    spectro_min_integration_s: float = 0.006
    spectro_max_integration_s: float = 6.0

    def move_pulses_time(self, pulses: float, start_pps: float | None = None,
                         speed_pps: float | None = None, accel_s: float | None = None) -> float:
        """Time (s) of a move of ``pulses`` with a trapezoidal speed profile (0 for 0 pulses)."""
        d = abs(float(pulses))
        if d == 0:
            return 0.0
        s = self.stage_start_pps if start_pps is None else start_pps
        f = max(self.stage_speed_pps if speed_pps is None else speed_pps, s)
        r = self.stage_accel_s if accel_s is None else accel_s
        ramp = 0.5 * (s + f) * r  # pulses covered while accelerating
        if r <= 0 or f == s:
            return d / f + self.stage_settle_s
        if d >= 2 * ramp:
            return 2 * r + (d - 2 * ramp) / f + self.stage_settle_s
        a = (f - s) / r
        t_half = (-s + math.sqrt(s * s + a * d)) / a  # s t + a t²/2 = d/2
        return 2 * t_half + self.stage_settle_s

    def move_time(self, delta_deg: float, pulses_per_degree: float | None = None) -> float:
        """Time (s) of a stage move of ``delta_deg`` degrees."""
        ppd = self.pulses_per_degree if pulses_per_degree is None else pulses_per_degree
        return self.move_pulses_time(delta_deg * ppd)

    def home_time(self, from_deg: float, pulses_per_degree: float | None = None) -> float:
        """Time (s) to seek the mechanical origin from ``from_deg`` (at the home speed)."""
        ppd = self.pulses_per_degree if pulses_per_degree is None else pulses_per_degree
        return abs(from_deg) * ppd / self.home_speed_pps + 2 * self.stage_settle_s

    def filter_steps(self, from_slot: int, to_slot: int) -> int:
        """Slots travelled between two positions (the wheel turns the shorter way)."""
        d = abs(int(to_slot) - int(from_slot)) % self.filter_slots
        return min(d, self.filter_slots - d)

    def filter_time(self, from_slot: int, to_slot: int) -> float:
        """Time (s) of a filter change (0 when the slot does not change)."""
        steps = self.filter_steps(from_slot, to_slot)
        return 0.0 if steps == 0 else self.filter_base_s + self.filter_per_slot_s * steps

    def exposure_time(self, exposure_s: float) -> float:
        """Time (s) of one camera frame: exposure plus readout."""
        return float(exposure_s) + self.readout_s

    def spectro_integration(self, peak_radiance: float, full_scale: float = 0.5) -> float:
        """Adaptive integration (s) of the spectroradiometer for a given peak signal."""
        if peak_radiance <= 0:
            return self.spectro_max_integration_s
        t = 0.1 * full_scale / peak_radiance
        return min(max(t, self.spectro_min_integration_s), self.spectro_max_integration_s)

    def spectro_time(self, integration_s: float) -> float:
        """Time (s) of one spectroradiometer measurement (integration plus overhead)."""
        return float(integration_s) + self.spectro_overhead_s
