"""The spectroradiometer as a run instrument: one PR-655/670 spectrum per plan step.

Instead of the camera's filter loop and HDR bracketing (:mod:`rig.camera_acquire`), the
spectroradiometer measures the whole spectrum at once (``M5``, adaptive integration), so
a plan has a single channel, :data:`SPECTRUM_CHANNEL`, and one reading per step;
:class:`SpectroradiometerInstrument` implements :class:`rig.instrument.Instrument` and
the runner (:mod:`rig.runner`) does the rest: order, stage moves confirmed with ``Q:``
before the reading and checked again after it, the white-reference schedule, one journal
commit per step, faults, pause / resume / abort, progress with ETA.

Which instrument a run uses is recorded in its journal (meta ``"instrument"``), written
before the first step (:func:`mark_journal`), so that a resume after ``kill -9`` measures
with the same instrument. Each reading is stored as ``images/s<step>_spectrum.npy``
((K, 2): wavelength nm, radiance W sr⁻¹ m⁻² nm⁻¹) by atomic rename before the step's
commit, so the store's orphan clean-up and the journal's one-transaction-per-step give
the camera path's guarantee: a crash loses at most the pose in progress, and none is
recorded twice. Reduction: :mod:`rig.spectro_reduce`; a simulated run:
``run_simulated_spectro`` of the simulation entry point.
"""

from __future__ import annotations

import numpy as np

from rig.errors import RigError
from rig.instrument import StepContext, StepRecord
from rig.journal import Journal, Sample
from rig.ordering import Duration, as_cost, order_plan, step_stages
from rig.plan import Plan, build_plan
from rig.store import ImageStore

INSTRUMENT = "spectroradiometer"
#: the only "band" of a spectroradiometer plan: the whole spectrum, read at once
SPECTRUM_CHANNEL = 0


def spectro_plan(grid, *, timing=None, **build_kwargs):
    """Ordered plan for the spectroradiometer: the poses of ``grid``, one reading each.

    ``build_kwargs`` go to :func:`rig.plan.build_plan` (geometry, reciprocal, cell_mask,
    hdr, white_every); ``timing`` to the ordering's cost model (filter changes cost
    nothing here, so only stage moves decide the order).
    """
    return order_plan(build_plan(grid, (SPECTRUM_CHANNEL,), **build_kwargs), as_cost(timing))


def estimate_spectro_duration(plan, timing, integration_s: float | None = None) -> Duration:
    """Estimated duration of a spectroradiometer plan (seconds, by component).

    Parameters
    ----------
    plan : ordered Plan (:func:`spectro_plan`)
    timing : rig.timing.TimingModel (moves, reading overhead, integration limits)
    integration_s : integration time of every reading; default the longest adaptive
        integration (``timing.spectro_max_integration_s``), so the estimate is an upper
        bound: a bright pose integrates for less

    Returns
    -------
    Duration : moves in ``move_s``, readings (integration + overhead) in ``exposure_s``
    """
    stages = step_stages(plan, plan.steps)
    move = float(as_cost(timing).move_time(stages[:-1], stages[1:]).sum())
    t_int = timing.spectro_max_integration_s if integration_s is None else float(integration_s)
    return Duration(move, 0.0, len(plan.steps) * timing.spectro_time(t_int), 0.0)


def describe_spectro_plan(plan, timing, full=None) -> str:
    """Plan size and duration bounds, for ``spectracad measure --dry-run``; ``full``: the
    full plan of a scene-driven one (the saving is reported)."""
    longest = estimate_spectro_duration(plan, timing)
    shortest = estimate_spectro_duration(plan, timing, timing.spectro_min_integration_s)
    n_white = sum(1 for s in plan.steps if s.is_white)
    return (f"plan: {plan.grid.kind} grid {plan.grid.shape}, {plan.n_poses} poses x 1 "
            f"spectrum (+{n_white} white references), {len(plan.steps)} steps "
            f"(spectroradiometer)\n"
            f"estimated duration: at most {longest.total_s / 3600:.2f} h (moves "
            f"{longest.move_s / 3600:.2f} h, readings {longest.exposure_s / 3600:.2f} h at "
            f"{timing.spectro_max_integration_s:g} s integration); at least "
            f"{shortest.total_s / 3600:.2f} h if every reading integrates "
            f"{timing.spectro_min_integration_s:g} s" + _saving(plan, full, timing))


def _saving(plan, full, timing) -> str:
    if full is None:
        return ""
    t_full = estimate_spectro_duration(full, timing).total_s
    t = estimate_spectro_duration(plan, timing).total_s
    return (f"\nscene-driven: {plan.n_poses} of {full.n_poses} poses; saves "
            f"{(t_full - t) / 3600:.2f} h of {t_full / 3600:.2f} h")


def spectrum_name(index: int) -> str:
    """Store name of step ``index``'s spectrum (matches the store's orphan pattern)."""
    return f"images/s{index:06d}_spectrum.npy"


class SpectroradiometerInstrument:
    """One spectrum per step from ``spectro`` (PR655 driver); ``timing`` (TimingModel)
    gives the duration estimate. It keeps no state across steps."""

    name = INSTRUMENT

    def __init__(self, spectro, *, timing):
        self.spectro, self.timing = spectro, timing

    def estimate(self, plan: Plan) -> float:
        return estimate_spectro_duration(plan, self.timing).total_s

    def begin(self, plan: Plan, store: ImageStore, journal: Journal, state: dict | None) -> None:
        self._store = store

    def measure_step(self, ctx: StepContext) -> StepRecord:
        """Read the step's spectrum (the runner moved and confirmed the stages already).

        One :class:`Sample`: ``signal`` is the instrument's integrated radiance
        (W sr⁻¹ m⁻²), ``var`` 0 (the instrument reports none), ``images`` the stored spectrum.
        """
        index, step = ctx.index, ctx.step
        if step.bands != (SPECTRUM_CHANNEL,):
            raise RigError(f"a spectroradiometer step reads channel {SPECTRUM_CHANNEL} only, "
                           f"got bands {step.bands} (build the plan with spectro_plan)")
        nm, radiance, status = self.spectro.measure_spectrum()
        timestamp = ctx.now()
        name = self._store.put(spectrum_name(index), np.stack([nm, radiance], axis=1))
        sample = Sample(step=index, band=SPECTRUM_CHANNEL, pose=step.pose,
                        signal=float(status.integrated), var=0.0, exposures=(), n_saturated=0,
                        timestamp=timestamp, images=(name,))
        return StepRecord([sample], [], {})

    def committed(self) -> None:
        pass


def mark_journal(run_dir, instrument: str = INSTRUMENT) -> None:
    """Record the run's instrument before its first step (a resume keeps it).

    Raises
    ------
    RigError
        ``run_dir`` already holds a run measured with another instrument.
    """
    with Journal(run_dir) as j:
        recorded = j.meta("instrument", "camera" if j.meta("plan") is not None else None)
        if recorded is not None and recorded != instrument:
            raise RigError(f"{run_dir} holds a {recorded} run, not a {instrument} run")
        j.set_meta(instrument=instrument)
