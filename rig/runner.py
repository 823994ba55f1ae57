"""The acquisition runner: executes an ordered plan on the rig, off the calling thread.

One plan step (a pose, or the white reference, with its bands) is the unit of work and
of commit: move both stage controllers, confirm the positions (``Q:``), then per band
select the filter (confirmed with ``pos?``), bracket the exposure (:mod:`rig.hdr`), merge
with the epoch's dark frames and average the ROI; check the stages again; commit the
step to the journal. A move not confirmed is re-commanded, one stopped on a limit switch
re-homed and re-commanded, within a bounded budget (:mod:`rig.stage_moves`); positions
are read until two ``Q:`` readings agree. A frame whose metadata reports a stage position other than the
target is refused, so no sample is ever recorded at a wrong position.

Faults: a step that raises a :class:`RigError` (after the drivers' own retries) is
retried ``max_step_attempts`` times; then the runner pauses cleanly with the message
(:attr:`Runner.fault`); :meth:`Runner.resume` retries, :meth:`Runner.abort` stops.
A storage fault (:class:`rig.errors.StorageError`: the disk is full or read-only) pauses at
once, without retrying, until the operator has freed space (:mod:`rig.storage`).
Everything committed stays in the journal: ``Runner(..., run_dir)`` on an existing run
directory resumes after the last committed step. The journal alone says what is done: a
step whose row is committed is skipped, and an error surfacing after its commit does not
re-run it (that collided with its own row: the duplicate-step pause of issue 14).

What is measured at a pose is the instrument's business (:mod:`rig.instrument`): the
runner is given one (``instrument=``) or builds the one its journal names
(:func:`make_instrument`). The rig's clock and the resume restore are hooks
(:mod:`rig.hooks`): wall-clock time on hardware; a simulated rig passes its own, which
on resume puts the simulated world back to the end state of the last committed step
(stages, filter, clock) - what a real rig does by itself, since killing the software
does not move the stages. With seeded noise (:mod:`rig.camera_acquire`) an interrupted
and resumed run therefore records exactly the same samples.
"""

from __future__ import annotations

import enum
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rig.camera_acquire import CameraInstrument, seed_camera  # noqa: F401 (public name)
from rig.config import STAGE_AXES, RigConfig
from rig.errors import RigError, StorageError
from rig.hooks import HardwareHooks, RunHooks
from rig.instrument import INSTRUMENTS, Instrument, StepContext
from rig.journal import Journal
from rig.journal_check import check_journal
from rig.kinematics import AXES
from rig.ordering import white_stage
from rig.plan import Plan, Step
from rig.rundir import RunLock, binding_meta, check_binding
from rig.spectroradiometer import SpectroradiometerInstrument
from rig.stage_moves import DEFAULT_BUDGET, MoveBudget, check_position, confirmed_positions, move_stages
from rig.store import ImageStore

log = logging.getLogger("rig.runner")


class RunState(enum.StrEnum):
    """States of a run. The runner takes six of them (:data:`STATES`); an application
    adds ``STARTING`` (a run requested, its runner not built yet) and ``REDUCING`` (done,
    the journal being reduced to a material file)."""

    IDLE = "idle"
    STARTING = "starting"
    RUNNING = "running"
    PAUSED = "paused"
    REDUCING = "reducing"
    DONE = "done"
    ABORTED = "aborted"
    FAILED = "failed"


#: the states a :class:`Runner` takes
STATES = (RunState.IDLE, RunState.RUNNING, RunState.PAUSED, RunState.ABORTED, RunState.DONE,
          RunState.FAILED)
#: under way: a stop request applies, the plan may not change
ACTIVE_STATES = frozenset({RunState.STARTING, RunState.RUNNING, RunState.PAUSED})
#: the runner has returned; of these, aborted and failed runs can be continued from the journal
FINAL_STATES = frozenset({RunState.DONE, RunState.ABORTED, RunState.FAILED})
STOPPED_STATES = frozenset({RunState.ABORTED, RunState.FAILED})


def make_instrument(name: str, devices, *, config: RigConfig, seed: int | None = None,
                    store_images: bool = False) -> Instrument:
    """The instrument ``name`` (one of :data:`rig.instrument.INSTRUMENTS`) on ``devices``."""
    if name == "camera":
        return CameraInstrument(devices.filters, devices.camera, config=config, seed=seed,
                                store_images=store_images)
    if name == "spectroradiometer":
        return SpectroradiometerInstrument(devices.spectro, timing=config.timing)
    raise RigError(f"unknown instrument {name!r} in the journal; known: {', '.join(INSTRUMENTS)}")


@dataclass(frozen=True)
class Progress:
    """Progress report: steps and samples done/total, elapsed and remaining (run clock, s)."""

    steps_done: int
    steps_total: int
    samples_done: int
    samples_total: int
    elapsed_s: float
    eta_s: float
    state: RunState
    message: str = ""

    @property
    def fraction(self) -> float:
        return self.steps_done / self.steps_total if self.steps_total else 1.0


class Runner:
    """Run (or resume) ``plan`` on ``devices`` into the run directory ``run_dir``.

    Parameters
    ----------
    plan : ordered Plan (:func:`rig.ordering.order_plan`)
    devices : object with ``light_stage``, ``sample_stage`` (Shot702) and the instrument's
        devices: ``filters`` (FW102C) and ``camera`` (Camera protocol), or ``spectro``
        (PR655), e.g. :class:`rig.config.HardwareDevices`
    run_dir : journal + image store directory; an existing journal is resumed
    config : RigConfig (ROI, band slots, full scale, timing, provenance)
    seed : noise seed of a simulated run (None: leave the camera's noise alone)
    store_images : also keep every raw frame (the BTF), streamed to the store
    instrument : what measures at each pose (:class:`rig.instrument.Instrument`); default
        the one the journal names (meta ``instrument``, camera if none), built by
        :func:`make_instrument` from ``devices``, ``config``, ``seed``, ``store_images``
    hooks : the rig's clock and resume restore (:class:`rig.hooks.RunHooks`); default
        :class:`rig.hooks.HardwareHooks`; a simulated rig passes its own
    select_target : callable("sample" | "white") putting that target under the beam
    on_progress : callable(Progress), called from the worker thread after every step
    meta : extra run description for the journal (sample, output path...)
    max_step_attempts : tries of a failing step before the fault pause
    stop_on_fault : return from :meth:`run` in state "paused" instead of waiting for
        :meth:`resume` (command-line runs: the operator resumes from the journal later)
    move_budget : re-commands and re-homings of a move not confirmed or stopped on a
        limit switch (:class:`rig.stage_moves.MoveBudget`), before the step fails
    """

    def __init__(self, plan: Plan, devices, run_dir, *, config: RigConfig | None = None,
                 seed: int | None = None, store_images: bool = False,
                 instrument: Instrument | None = None, hooks: RunHooks | None = None,
                 select_target: Callable[[str], None] | None = None,
                 on_progress: Callable[[Progress], None] | None = None,
                 meta: dict | None = None, max_step_attempts: int = 2,
                 stop_on_fault: bool = False, move_budget: MoveBudget = DEFAULT_BUDGET):
        if not plan.steps:
            raise RigError("plan has no steps: order it first (rig.ordering.order_plan)")
        config = config or RigConfig()
        self.plan, self.dev, self.config = plan, devices, config
        self.seed, self.store_images = seed, store_images
        self.hooks = hooks or HardwareHooks()
        self.select_target, self.on_progress = select_target, on_progress
        self.max_step_attempts, self.stop_on_fault = max_step_attempts, stop_on_fault
        self.move_budget = move_budget
        meta = dict(meta or {})
        self._lock = RunLock(run_dir).acquire()
        try:
            self.journal = Journal(run_dir)
            self.store = ImageStore(run_dir)
            fresh = self.journal.meta("plan") is None
            name = (meta.get("instrument") or self.journal.meta("instrument") or "camera") \
                if fresh else self.journal.meta("instrument", "camera")
            self.instrument = instrument or make_instrument(
                name, devices, config=config, seed=seed, store_images=store_images)
            if fresh:
                self._check_marked_instrument()
                self._bind(meta)
            else:
                check_journal(run_dir)
                check_binding(self.journal, plan=plan, instrument=self.instrument.name,
                              sample=meta.get("sample"), config=config.to_dict())
        except BaseException:
            if hasattr(self, "journal"):
                self.journal.close()
            self._lock.release()
            raise
        self.state, self.fault, self.error = RunState.IDLE, "", None
        self.fault_error: RigError | None = None     # the exception behind ``fault``
        self._pause, self._abort = threading.Event(), threading.Event()
        self._wake = threading.Condition()
        self._thread: threading.Thread | None = None
        self._white = white_stage(plan)
        self.estimate_s = self.instrument.estimate(plan)

    # -- control (any thread) ---------------------------------------------------------------
    def start(self) -> Runner:
        """Run in a worker thread; returns at once."""
        self._thread = threading.Thread(target=self.run, name="rig-runner", daemon=True)
        self._thread.start()
        return self

    def pause(self) -> None:
        """Stop after the step in progress (which is committed)."""
        self._pause.set()

    def resume(self) -> None:
        """Continue after a pause (a fault pause retries the failed step)."""
        with self._wake:
            self._pause.clear()
            self._wake.notify_all()

    def abort(self) -> None:
        """Stop as soon as possible; the step in progress is discarded, the rest is kept."""
        with self._wake:
            self._abort.set()
            self._wake.notify_all()

    def join(self, timeout: float | None = None) -> RunState:
        if self._thread is not None:
            self._thread.join(timeout)
        return self.state

    # -- the run ----------------------------------------------------------------------------
    def run(self) -> RunState:
        """Execute every step not yet in the journal (synchronously); returns the final state."""
        self.state = RunState.RUNNING
        try:
            return self._run()
        finally:
            self._lock.release()

    def _run(self) -> RunState:
        try:
            self._prepare_resume()
            for index, step in enumerate(self.plan.steps):
                if self.journal.has_step(index):    # the journal, not memory, says what is done
                    self._done.add(index)
                    continue
                if not self._checkpoint():
                    return self._finish(RunState.ABORTED)
                self._run_with_retries(index, step)
                if self._abort.is_set():
                    return self._finish(RunState.ABORTED)
            return self._finish(RunState.DONE)
        except _Aborted:
            return self._finish(RunState.ABORTED)
        except _Stopped:
            return self._finish(RunState.PAUSED)
        except BaseException as exc:       # report, never lose the reason
            self.error = exc
            log.exception("acquisition failed")
            return self._finish(RunState.FAILED)

    def _finish(self, state: RunState) -> RunState:
        self.state = state
        self._report()
        return state

    def _checkpoint(self) -> bool:
        """Wait while paused; False when aborted."""
        with self._wake:
            if self._pause.is_set() and not self._abort.is_set():
                self.state = RunState.PAUSED
                self._report()
            while self._pause.is_set() and not self._abort.is_set():
                self._wake.wait(0.1)
        self.state = RunState.RUNNING
        return not self._abort.is_set()

    def _run_with_retries(self, index: int, step: Step) -> None:
        attempt = 0
        while True:
            try:
                n_samples = self._run_step(index, step)
            except _Aborted:
                raise
            except StorageError as exc:
                # a full or read-only disk stays so until the operator acts: no blind retry
                log.info("step %d: %s", index, exc)   # reported once, by the fault pause
                self._fault_pause(index, step, exc)
                continue
            except RigError as exc:
                if not self.journal.has_step(index):
                    attempt += 1
                    log.warning("step %d attempt %d failed: %s", index, attempt, exc)
                    if attempt >= self.max_step_attempts:
                        self._fault_pause(index, step, exc)
                        attempt = 0
                    continue
                # committed before the error surfaced: the step is done (the journal says
                # what is done); running it again would collide with its own row
                log.warning("step %d committed, then: %s", index, exc)
                n_samples = len(step.bands)
            self._after_commit(index, n_samples)
            return

    def _fault_pause(self, index: int, step: Step, exc: RigError) -> None:
        """Pause on a step that failed every attempt (or stop, with ``stop_on_fault``)."""
        self.fault = f"paused at step {index} (pose {step.pose}): {exc}"
        self.fault_error = exc
        if self.stop_on_fault:
            raise _Stopped() from exc
        self._pause.set()
        if not self._checkpoint():
            raise _Aborted() from exc

    def _after_commit(self, index: int, n_samples: int) -> None:
        """Bookkeeping of a committed step, outside the retry: nothing raised here may
        re-run a step the journal already holds."""
        self.fault, self.fault_error = "", None
        self.instrument.committed()
        self._done.add(index)
        self._samples_done += n_samples
        self._session_samples += n_samples
        self._report()

    # -- one step ---------------------------------------------------------------------------
    def _run_step(self, index: int, step: Step) -> int:
        """Measure and commit step ``index``; returns its number of samples."""
        t_start = self.hooks.now()
        target = self._white if step.is_white else self.plan.stages[step.pose]
        if self.select_target is not None:
            self.select_target("white" if step.is_white else "sample")
        self._move_to(target)
        record = self.instrument.measure_step(StepContext(
            index, step, target, self.hooks.now,
            lambda reported, when: self._check_position(target, when, reported)))
        if self._abort.is_set():
            raise _Aborted()
        here = self._positions()
        self._check_position(target, "after the step", here)
        state = {"t": self.hooks.now(), "stage": here, **record.state}
        self.journal.commit_step(index, step.pose, record.samples, record.darks,
                                 t_start=t_start, t_end=state["t"], state=state)
        return len(record.samples)

    def _move_to(self, target: np.ndarray) -> None:
        """Move, confirm with Q:, re-command / re-home within the budget (rig.stage_moves)."""
        by_axis = dict(zip(AXES, target, strict=True))
        reached = move_stages(self._stages(), {c: tuple(float(by_axis[a]) for a in axes)
                                               for c, axes in STAGE_AXES.items()},
                              self.move_budget)
        self._check_position(target, "after the move", {
            a: d for c, axes in STAGE_AXES.items()
            for a, d in zip(axes, reached[c].positions_deg, strict=True)})

    def _stages(self) -> dict:
        return {ctrl: getattr(self.dev, f"{ctrl}_stage") for ctrl in STAGE_AXES}

    def _positions(self) -> dict[str, float]:
        return confirmed_positions(self._stages(), STAGE_AXES)   # agreeing Q: readings

    def _check_position(self, target: np.ndarray, when: str, reported=None) -> None:
        check_position(AXES, target, self._positions() if reported is None else reported,
                       self.config.pulses_per_degree(), when)

    # -- bookkeeping ------------------------------------------------------------------------
    def _check_marked_instrument(self) -> None:
        """A directory marked for one instrument before its binding
        (:func:`rig.spectroradiometer.mark_journal`) is not measured with another."""
        recorded = self.journal.meta("instrument")
        if recorded is not None and recorded != self.instrument.name:
            raise RigError(f"{self.journal.run_dir} holds a {recorded} run, not a "
                           f"{self.instrument.name} run")

    def _bind(self, meta: dict) -> None:
        """Record the run's binding and description in one transaction, before any move
        (:mod:`rig.rundir`)."""
        meta.pop("instrument", None)
        meta["sample"] = meta.get("sample") or ""
        items = {**meta, **binding_meta(plan=self.plan.to_dict(), instrument=self.instrument.name,
                                        sample=meta["sample"], config=self.config.to_dict())}
        self.journal.bind(seed=self.seed, store_images=self.store_images, created=time.time(),
                          **items)

    def _prepare_resume(self) -> None:
        self._done = self.journal.done_steps()
        self._samples_done = sum(len(s.bands) for i, s in enumerate(self.plan.steps)
                                 if i in self._done)
        self._session_samples, self._t0_wall = 0, self.hooks.elapsed_clock()
        committed = {d.file for d in self.journal.darks()}
        removed = self.store.discard_uncommitted(self._done, committed)
        state = self.journal.last_state()
        self.instrument.begin(self.plan, self.store, self.journal, state)
        if state is None:
            return
        log.info("resuming after %d steps (%d orphan files removed)", len(self._done), removed)
        self.hooks.restore(state)

    def progress(self) -> Progress:
        total = len(self.plan.steps)
        samples_total = self.plan.n_measurements
        remaining = samples_total - self._samples_done
        elapsed = self.hooks.elapsed_clock() - self._t0_wall
        if self._session_samples:
            eta = elapsed / self._session_samples * remaining
        else:
            eta = self.estimate_s * remaining / max(samples_total, 1)
        return Progress(len(self._done), total, self._samples_done, samples_total, elapsed,
                        eta, self.state, self.fault)

    def _report(self) -> None:
        if self.on_progress is not None and hasattr(self, "_done"):
            self.on_progress(self.progress())


class _Aborted(Exception):
    """Internal: abort requested while paused on a fault."""


class _Stopped(Exception):
    """Internal: a fault stopped a run with ``stop_on_fault``."""
