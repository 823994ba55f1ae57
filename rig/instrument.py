"""What the runner measures with: the instrument protocol and what it hands an instrument.

The runner (:mod:`rig.runner`) does everything that does not depend on the instrument:
order, stage moves confirmed before the measurement and checked after it, the white
reference schedule, one journal commit per step, faults, pause / resume / abort,
progress. An instrument measures one plan step at the pose the runner reached. Two
exist: :class:`rig.camera_acquire.CameraInstrument` (filter turret + camera, HDR
bracketing) and :class:`rig.spectroradiometer.SpectroradiometerInstrument` (one PR-655
spectrum per step); :func:`rig.runner.make_instrument` builds one by name.

An instrument is built with its devices and settings and gets everything else from the
runner through :meth:`Instrument.begin` (plan, image store, journal, resume state) and
:class:`StepContext`; it never reads the runner.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from rig.journal import Dark, Journal, Sample
from rig.plan import Plan, Step
from rig.store import ImageStore

#: instrument names, as recorded in a run's journal (meta ``"instrument"``)
INSTRUMENTS = ("camera", "spectroradiometer")


@dataclass(frozen=True)
class StepContext:
    """One plan step as the runner hands it over, the stages already at ``target``.

    index : step index in the plan; step : the plan step; target : stage target (degrees,
    :data:`rig.kinematics.AXES` order); now : the rig's clock (s, sample timestamps);
    check_position : ``check_position(reported, when)`` raises
    :class:`rig.errors.PositionMismatch` when positions reported during the measurement
    (axis -> degrees) are not the target.
    """

    index: int
    step: Step
    target: np.ndarray
    now: Callable[[], float]
    check_position: Callable[[Mapping[str, float], str], None]


@dataclass(frozen=True)
class StepRecord:
    """What a measured step commits: its samples, the dark frames taken since the last
    commit, and the instrument's part of the step's journal state (restored on resume)."""

    samples: list[Sample]
    darks: list[Dark]
    state: dict


class Instrument(Protocol):
    """The protocol the runner measures through."""

    #: one of :data:`INSTRUMENTS`; the journal records it, so a resume uses the same
    name: str

    def estimate(self, plan: Plan) -> float:
        """Estimated duration (s) of ``plan`` (the ETA before the first step)."""

    def begin(self, plan: Plan, store: ImageStore, journal: Journal, state: dict | None) -> None:
        """Start (``state`` None) or resume a run: ``state`` is the last committed step's."""

    def measure_step(self, ctx: StepContext) -> StepRecord:
        """Measure one step; raise a :class:`rig.errors.RigError` to have it retried."""

    def committed(self) -> None:
        """The last :class:`StepRecord` is in the journal."""
