"""The acquisition side of the Measurement tab: start, continue, pause, resume, abort,
progress and coverage from the runner thread, and the material written at the end.

:class:`QtAcquisition` drives :meth:`app.core.rig_session.RigSession.start_run` from the
tab's device worker; the runner reports from its own thread through the queued
``progress`` signal, and every model change happens here, on the GUI thread.
"""

from __future__ import annotations

import time
from pathlib import Path

from PySide6.QtCore import QObject, Signal

from app.core import rig_session
from app.qt.qt_run_panel import QtTargetPrompt
from rig.runner import FINAL_STATES, STOPPED_STATES, RunState

#: the devices' operation while a run owns them (the run's state follows in brackets)
ACQUISITION = "acquisition"
#: answers of the abort confirmation (the last one is the escape)
ABORT_CHOICES = ("Abort the run", "Keep measuring")
#: run states after which runner reports are stale
_FINAL = FINAL_STATES | {RunState.REDUCING}


class QtAcquisition(QObject):
    """Runs of one :class:`app.qt.qt_measurement.QtMeasurementTab` (``tab``)."""

    material_added = Signal(str)                   # path of the new material file
    run_finished = Signal(str)                     # final state: done, aborted, failed
    progress = Signal(object, object, object)      # Progress, Coverage, DeviceStatus | None

    def __init__(self, tab):
        super().__init__(tab)
        self.tab = tab
        self._out: Path | None = None
        self.target_prompt = QtTargetPrompt(tab)
        self.progress.connect(self._on_progress)

    def _output_path(self) -> Path:
        text = self.tab.run_panel.output.text().strip()
        if text:
            return Path(text)
        sample = self.tab.state.connection.sample if self.tab.state.connection.mode == "simulated" \
            else "measured"
        stem = f"{sample.replace(':', '-')}-{time.strftime('%Y%m%d-%H%M%S')}"
        path, n = self.tab.output_dir / f"{stem}.h5", 1
        while path.exists() or Path(f"{path}.run").exists():   # never join another run
            n += 1
            path = self.tab.output_dir / f"{stem}-{n}.h5"
        return path

    def start(self) -> None:
        """A new run of the editor's plan into a new run directory."""
        if self.tab.plan is None or not self.tab.state.devices.connected:
            error = RuntimeError("connect to a rig and wait for a valid plan")
            self.tab.report_error("Start")(error)
            return
        out = self._output_path()
        self._launch(self.tab.plan, out, Path(f"{out}.run"), resume=False)

    def continue_run(self) -> None:
        """Continue the last stopped run from its journal: its own plan, nothing repeated."""
        r = self.tab.state.run
        if not r.run_dir or self._out is None:
            self.tab.report_error("Continue")(RuntimeError("no stopped run to continue"))
            return
        run_dir, out = Path(r.run_dir), self._out
        self.tab.worker.submit(lambda: rig_session.journal_plan(run_dir),
                               lambda plan: self._launch(plan, out, run_dir, resume=True),
                               self.tab.report_error("Continue"))

    def _launch(self, plan, out: Path, run_dir: Path, *, resume: bool) -> None:
        self._out = out
        r = self.tab.state.run
        r.state, r.progress, r.result, r.run_dir = RunState.STARTING, None, "", str(run_dir)
        r.message = f"run directory {run_dir}"
        self.tab.state.camera.live = False
        self.tab.state.devices.operation = ACQUISITION
        self.tab.clear_message()
        self.tab.worker.submit(
            lambda: self.tab.session.start_run(plan, run_dir, on_progress=self.progress.emit,
                                           select_target=self.target_prompt.wait,
                                           resume=resume),
            lambda _runner: None, self._start_failed)

    def _start_failed(self, exc) -> None:
        self.tab.state.run.state = RunState.FAILED
        self.tab.report_error("Start")(exc)

    def _on_progress(self, progress, coverage, status=None) -> None:
        r, d = self.tab.state.run, self.tab.state.devices
        if r.state in _FINAL:
            return  # a report overtaken by the end of the run
        r.progress, r.message = progress, progress.message
        if coverage is not None:
            r.coverage = coverage
        if status is not None:
            d.status = status            # the stages as the run leaves them after each step
        d.operation = f"{ACQUISITION} ({progress.state})"
        if progress.state == RunState.DONE:
            r.state = RunState.REDUCING
            out = self._out
            self.tab.worker.submit(lambda: self.tab.session.finish_run(out), self._material_written,
                               self._run_failed)
        elif progress.state in STOPPED_STATES:
            self.tab.worker.submit(self.tab.session.release_run,
                                   lambda res: self._stopped(progress, *res), self._run_failed)
        else:
            r.state = progress.state

    def _material_written(self, path: str) -> None:
        r = self.tab.state.run
        r.state, r.result = RunState.DONE, path
        r.message = f"material written: {path}"
        self.tab.state.library.add(path)
        self.tab.state.devices.operation = ""
        self.material_added.emit(path)
        self.run_finished.emit(RunState.DONE)
        self.tab.refresh_status()

    def _stopped(self, progress, run_dir: str, error) -> None:
        r = self.tab.state.run
        r.state = progress.state
        r.message = (f"{progress.state}: {progress.steps_done} of {progress.steps_total} steps "
                     f"kept in the journal {run_dir}")
        self.tab.state.devices.operation = ""
        self.target_prompt.release()
        if error is not None:
            self.tab.report_error("Acquisition")(error)
        self.run_finished.emit(progress.state)
        self.tab.refresh_status()

    def _run_failed(self, exc) -> None:
        self.tab.state.run.state = RunState.FAILED
        self.tab.report_error("Acquisition")(exc)
        self.run_finished.emit(RunState.FAILED)

    def pause(self) -> None:
        if self.tab.session.runner is not None:
            self.tab.session.runner.pause()

    def resume(self) -> None:
        if self.tab.session.runner is not None:
            self.tab.state.run.message = ""
            self.tab.session.runner.resume()

    def abort(self) -> None:
        """Abort after the operator confirms; what was measured stays in the journal."""
        if self.tab.session.runner is None:
            return
        answer = self.tab.ask("Abort the measurement?",
                              "The step in progress is discarded; the steps measured so far "
                              "stay in the journal and Continue resumes from them.",
                              ABORT_CHOICES)
        if answer == ABORT_CHOICES[0] and self.tab.session.runner is not None:
            self.tab.session.runner.abort()
            self.target_prompt.release()
