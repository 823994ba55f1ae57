"""The acquisition runner: executes an ordered plan on the rig, off the calling thread.

One plan step (a pose, or the white reference, with its bands) is the unit of work and
of commit: move both stage controllers, confirm the positions (``Q:``), then per band
select the filter (confirmed with ``pos?``), bracket the exposure (:mod:`rig.hdr`), merge
with the epoch's dark frames and average the ROI; check the stages again; commit the
step to the journal. A frame whose metadata reports a stage position other than the
target is refused, so no sample is ever recorded at a wrong position.

Faults: a step that raises a :class:`RigError` (after the drivers' own retries) is
retried ``max_step_attempts`` times; then the runner pauses cleanly with the message
(:attr:`Runner.fault`); :meth:`Runner.resume` retries, :meth:`Runner.abort` stops.
Everything committed stays in the journal: ``Runner(..., run_dir)`` on an existing run
directory resumes after the last committed step.

Determinism (simulation): each frame's noise is seeded from (seed, step, band, ladder
index) and each dark frame's from (seed, epoch, ladder index); on resume the simulated
world is put back to the end state of the last committed step (stages, filter, clock)
- what a real rig does by itself, since killing the software does not move the stages.
An interrupted and resumed seeded run therefore records exactly the same samples.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rig.camera_acquire import CameraMeasurement, seed_camera  # noqa: F401 (public name)
from rig.config import STAGE_AXES, RigConfig
from rig.errors import PositionMismatch, RigError
from rig.journal import Journal
from rig.kinematics import AXES
from rig.ordering import estimate_duration, white_stage
from rig.plan import Plan, Step
from rig.store import ImageStore

log = logging.getLogger("rig.runner")

STATES = ("idle", "running", "paused", "aborted", "done", "failed")


@dataclass(frozen=True)
class Progress:
    """Progress report: steps and samples done/total, elapsed and remaining (run clock, s)."""

    steps_done: int
    steps_total: int
    samples_done: int
    samples_total: int
    elapsed_s: float
    eta_s: float
    state: str
    message: str = ""

    @property
    def fraction(self) -> float:
        return self.steps_done / self.steps_total if self.steps_total else 1.0


class Runner(CameraMeasurement):
    """Run (or resume) ``plan`` on ``devices`` into the run directory ``run_dir``.

    Parameters
    ----------
    plan : ordered Plan (:func:`rig.ordering.order_plan`)
    devices : object with ``light_stage``, ``sample_stage`` (Shot702), ``filters`` (FW102C)
        and ``camera`` (Camera protocol), e.g. :meth:`rig.sim.rig.SimRig.connect`; a run
        whose journal names the spectroradiometer (meta ``instrument``) uses ``spectro``
        (PR655) instead of filters and camera (:mod:`rig.spectro_acquire`)
    run_dir : journal + image store directory; an existing journal is resumed
    config : RigConfig (ROI, band slots, full scale, provenance)
    seed : noise seed of a simulated run (None: leave the camera's noise alone)
    store_images : also keep every raw frame (the BTF), streamed to the store
    world : the SimWorld of a simulated rig (clock and resume restore); None on hardware
    select_target : callable("sample" | "white") putting that target under the beam
    on_progress : callable(Progress), called from the worker thread after every step
    meta : extra run description for the journal (sample, output path...)
    max_step_attempts : tries of a failing step before the fault pause
    stop_on_fault : return from :meth:`run` in state "paused" instead of waiting for
        :meth:`resume` (command-line runs: the operator resumes from the journal later)
    """

    def __init__(self, plan: Plan, devices, run_dir, *, config: RigConfig | None = None,
                 seed: int | None = None, store_images: bool = False, world=None,
                 select_target: Callable[[str], None] | None = None,
                 on_progress: Callable[[Progress], None] | None = None,
                 meta: dict | None = None, max_step_attempts: int = 2,
                 stop_on_fault: bool = False):
        if not plan.steps:
            raise RigError("plan has no steps: order it first (rig.ordering.order_plan)")
        config = config or RigConfig()
        self.plan, self.dev, self.config = plan, devices, config
        self.seed, self.store_images, self.world = seed, store_images, world
        self.select_target, self.on_progress = select_target, on_progress
        self.max_step_attempts, self.stop_on_fault = max_step_attempts, stop_on_fault
        self.journal = Journal(run_dir)
        self.store = ImageStore(run_dir)
        self._init_meta(meta or {})
        self.state, self.fault, self.error = "idle", "", None
        self._pause, self._abort = threading.Event(), threading.Event()
        self._wake = threading.Condition()
        self._thread: threading.Thread | None = None
        self._white = white_stage(plan)
        hdr = plan.hdr
        self._k_range = (math.floor(math.log(hdr.min_s / hdr.start_s, hdr.factor) + 1e-9),
                         math.floor(math.log(hdr.max_s / hdr.start_s, hdr.factor) + 1e-9))
        # the journal says which instrument measures (set before the first run), so a
        # resume measures with the same one; other instruments: rig.spectro_acquire
        self.instrument = self.journal.meta("instrument", "camera")
        self._measure_step = self._measure_bands
        self.estimate_s = estimate_duration(plan, config.timing).total_s
        if self.instrument != "camera":
            from rig.spectro_acquire import bind_instrument

            bind_instrument(self, self.instrument)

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

    def join(self, timeout: float | None = None) -> str:
        if self._thread is not None:
            self._thread.join(timeout)
        return self.state

    # -- the run ----------------------------------------------------------------------------
    def run(self) -> str:
        """Execute every step not yet in the journal (synchronously); returns the final state."""
        self.state = "running"
        try:
            self._prepare_resume()
            for index, step in enumerate(self.plan.steps):
                if index in self._done:
                    continue
                if not self._checkpoint():
                    return self._finish("aborted")
                self._run_with_retries(index, step)
                if self._abort.is_set():
                    return self._finish("aborted")
            return self._finish("done")
        except _Aborted:
            return self._finish("aborted")
        except _Stopped:
            return self._finish("paused")
        except BaseException as exc:       # report, never lose the reason
            self.error = exc
            log.exception("acquisition failed")
            return self._finish("failed")

    def _finish(self, state: str) -> str:
        self.state = state
        self._report()
        return state

    def _checkpoint(self) -> bool:
        """Wait while paused; False when aborted."""
        with self._wake:
            if self._pause.is_set() and not self._abort.is_set():
                self.state = "paused"
                self._report()
            while self._pause.is_set() and not self._abort.is_set():
                self._wake.wait(0.1)
        self.state = "running"
        return not self._abort.is_set()

    def _run_with_retries(self, index: int, step: Step) -> None:
        attempt = 0
        while True:
            try:
                self._run_step(index, step)
                self.fault = ""
                return
            except _Aborted:
                raise
            except RigError as exc:
                attempt += 1
                log.warning("step %d attempt %d failed: %s", index, attempt, exc)
                if attempt < self.max_step_attempts:
                    continue
                self.fault = f"paused at step {index} (pose {step.pose}): {exc}"
                if self.stop_on_fault:
                    raise _Stopped() from exc
                self._pause.set()
                if not self._checkpoint():
                    raise _Aborted() from exc
                attempt = 0

    # -- one step ---------------------------------------------------------------------------
    def _run_step(self, index: int, step: Step) -> None:
        t_start = self._now()
        target = self._white if step.is_white else self.plan.stages[step.pose]
        if step.is_white:
            self._epoch, self._darks, self._new_darks = index, {}, []
        if self.select_target is not None:
            self.select_target("white" if step.is_white else "sample")
        self._move_to(target)
        samples = self._measure_step(index, step, target)
        if self._abort.is_set():
            raise _Aborted()
        here = self._positions()
        self._check_position(target, "after the step", here)
        state = {"t": self._now(), "stage": here, "filter": self._filter_slot,
                 "k": self._k, "epoch": self._epoch, "white": self._white_rate}
        self.journal.commit_step(index, step.pose, samples, self._new_darks, t_start=t_start,
                                 t_end=state["t"], state=state)
        self._new_darks = []
        self._done.add(index)
        self._samples_done += len(samples)
        self._session_samples += len(samples)
        self._report()

    def _move_to(self, target: np.ndarray) -> None:
        by_axis = dict(zip(AXES, target, strict=True))
        moves = [(getattr(self.dev, f"{ctrl}_stage"),
                  getattr(self.dev, f"{ctrl}_stage").move_absolute_deg(
                      "W", tuple(float(by_axis[a]) for a in axes)))
                 for ctrl, axes in STAGE_AXES.items()]
        for _, status in moves:
            status.wait()                      # Q: confirms each controller's position
        self._check_position(target, "after the move")

    def _positions(self) -> dict[str, float]:
        out = {}
        for ctrl, axes in STAGE_AXES.items():
            st = getattr(self.dev, f"{ctrl}_stage").status()
            out.update(dict(zip(axes, st.positions_deg, strict=True)))
        return out

    def _tolerance(self) -> dict[str, float]:
        return {a: 0.5 / p + 1e-9 for a, p in self.config.pulses_per_degree().items()}

    def _check_position(self, target: np.ndarray, when: str, reported=None) -> None:
        here = self._positions() if reported is None else reported
        tol = self._tolerance()
        wrong = {a: (float(t), float(here[a])) for a, t in zip(AXES, target, strict=True)
                 if abs(here[a] - t) > tol[a]}
        if wrong:
            raise PositionMismatch(f"stage position {when}: axis -> (target, reported) {wrong}",
                                   expected=tuple(float(t) for t in target),
                                   actual=tuple(float(here[a]) for a in AXES))

    # -- bookkeeping ------------------------------------------------------------------------
    def _init_meta(self, meta: dict) -> None:
        if self.journal.meta("plan") is None:
            self.journal.set_meta(plan=self.plan.to_dict(), config=self.config.to_dict(),
                                  seed=self.seed, store_images=self.store_images,
                                  created=time.time(), **meta)

    def _prepare_resume(self) -> None:
        self._done = self.journal.done_steps()
        self._samples_done = sum(len(s.bands) for i, s in enumerate(self.plan.steps)
                                 if i in self._done)
        self._session_samples, self._t0_wall = 0, self._progress_clock()
        self._k, self._epoch, self._filter_slot = {}, 0, 1
        self._white_rate: dict[str, float] = {}
        self._darks, self._new_darks = {}, []
        r = self.config.roi
        self._roi = (slice(None), slice(None)) if r is None else \
            (slice(r[1], r[1] + r[3]), slice(r[0], r[0] + r[2]))
        committed = {d.file for d in self.journal.darks()}
        removed = self.store.discard_uncommitted(self._done, committed)
        state = self.journal.last_state()
        if state is None:
            return
        log.info("resuming after %d steps (%d orphan files removed)", len(self._done), removed)
        self._k, self._epoch, self._filter_slot = state["k"], state["epoch"], state["filter"]
        self._white_rate = dict(state.get("white", {}))
        for d in self.journal.darks(self._epoch):
            self._darks[d.k] = np.asarray(self.store.get(d.file, mmap=False))
        self._restore_world(state)

    def _restore_world(self, state: dict) -> None:
        """Simulation only: the rig is where the last committed step left it."""
        if self.world is None:
            return
        for axis, deg in state["stage"].items():
            self.world.set_stage(axis, deg)
        self.world.set_filter(state["filter"])
        if self.world.clock.virtual:
            self.world.clock.advance_to(state["t"])

    def _now(self) -> float:
        return self.world.clock.now() if self.world is not None else time.time()

    def _progress_clock(self) -> float:
        """Seconds for elapsed/ETA: wall-clock, except on a virtual simulated clock, whose
        wall-clock time says nothing (a 9-hour plan runs in minutes): there the rig's time."""
        if self.world is not None and self.world.clock.virtual:
            return self.world.clock.now()
        return time.monotonic()

    def progress(self) -> Progress:
        total = len(self.plan.steps)
        samples_total = sum(len(s.bands) for s in self.plan.steps)
        remaining = samples_total - self._samples_done
        elapsed = self._progress_clock() - self._t0_wall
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
