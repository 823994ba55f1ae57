"""Acquisition controls: start / pause / resume / abort, progress with ETA, the output file
and the materials measured in this session.

Binds to :class:`app.core.rig_state.RunModel` and :class:`app.core.rig_state.MaterialListModel`;
buttons emit requests, the tab drives the runner.
"""

from __future__ import annotations

import threading

from PySide6.QtCore import QObject, Signal
from PySide6.QtWidgets import (
    QGridLayout,
    QLabel,
    QLineEdit,
    QListWidget,
    QMessageBox,
    QProgressBar,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from app.core.rig_session import format_duration
from rig.runner import RunState

#: run state -> buttons enabled (start, pause, resume, abort, continue)
_BUTTONS = {RunState.IDLE: (1, 0, 0, 0, 0), RunState.STARTING: (0, 0, 0, 1, 0),
            RunState.RUNNING: (0, 1, 0, 1, 0), RunState.PAUSED: (0, 0, 1, 1, 0),
            RunState.DONE: (1, 0, 0, 0, 0), RunState.ABORTED: (1, 0, 0, 0, 1),
            RunState.FAILED: (1, 0, 0, 0, 1), RunState.REDUCING: (0, 0, 0, 0, 0)}


def progress_text(p) -> str:
    """``step 3/7, 6/10 samples, ETA 12 s`` of a :class:`rig.runner.Progress`."""
    text = (f"step {p.steps_done}/{p.steps_total}, {p.samples_done}/{p.samples_total} samples, "
            f"ETA {format_duration(p.eta_s)}")
    return text + (f" — {p.message}" if p.message else "")


class QtRunPanel(QWidget):
    """``start_requested``, ``pause_requested``, ``resume_requested``, ``abort_requested``,
    ``continue_requested`` (the last stopped run, from its journal)."""

    start_requested = Signal()
    pause_requested = Signal()
    resume_requested = Signal()
    abort_requested = Signal()
    continue_requested = Signal()

    def __init__(self, run, library, parent=None):
        super().__init__(parent)
        self.run, self.library = run, library
        self.output = QLineEdit(placeholderText="material file (.h5); empty: automatic name")
        self.buttons = [QPushButton(t) for t in ("Start", "Pause", "Resume", "Abort", "Continue")]
        (self.start_button, self.pause_button, self.resume_button, self.abort_button,
         self.continue_button) = self.buttons
        self.continue_button.setToolTip("continue the stopped run from its journal")
        self.output.setToolTip("Where the measured material is written (.h5)")
        for button, tip in zip(self.buttons[:4], ("Start measuring the plan", "Pause after the "
                               "current pose", "Go on with a paused run", "Stop the run; what was "
                               "measured stays in its journal"), strict=True):
            button.setToolTip(tip)
        self.bar = QProgressBar(minimum=0, maximum=1000)
        self.label = QLabel("")
        self.label.setWordWrap(True)
        self.materials = QListWidget()
        self.materials.setMaximumHeight(90)
        row = QGridLayout()  # two rows of buttons: five in one clipped "Continue" in a narrow column
        for i, b in enumerate(self.buttons):
            row.addWidget(b, i // 3, i % 3)
        box = QVBoxLayout(self)
        box.addWidget(self.output)
        box.addLayout(row)
        box.addWidget(self.bar)
        box.addWidget(self.label)
        box.addWidget(QLabel("Measured materials"))
        box.addWidget(self.materials)
        for button, signal in zip(self.buttons, (self.start_requested, self.pause_requested,
                                                 self.resume_requested, self.abort_requested,
                                                 self.continue_requested),
                                  strict=True):
            button.clicked.connect(signal)
        run.events.connect(self._sync)
        library.events.materials.connect(self._sync_library)
        self.plan_ok = self.idle = False
        self._sync()
        self._sync_library()

    def set_ready(self, *, plan_ok: bool, idle: bool) -> None:
        """Start needs a valid plan and a connected, idle rig; Continue only the rig."""
        self.plan_ok, self.idle = plan_ok, idle
        self._sync()

    def _sync(self, *_args) -> None:
        r = self.run
        enabled = _BUTTONS.get(r.state, (0, 0, 0, 0))
        for button, on in zip(self.buttons, enabled, strict=True):
            button.setEnabled(bool(on))
        self.start_button.setEnabled(bool(enabled[0]) and self.plan_ok and self.idle)
        self.continue_button.setEnabled(bool(enabled[4]) and self.idle and bool(r.run_dir))
        self.output.setEnabled(bool(enabled[0]))
        p = r.progress
        self.bar.setValue(0 if p is None else int(round(p.fraction * 1000)))
        parts = [r.state] + ([progress_text(p)] if p is not None else [])
        if r.message and (p is None or r.message != p.message):
            parts.append(r.message)
        self.label.setText(": ".join(parts[:2]) + "".join(f"\n{m}" for m in parts[2:]))

    def _sync_library(self, *_args) -> None:
        self.materials.clear()
        self.materials.addItems(list(self.library.materials))

    def disconnect_model(self) -> None:
        self.run.events.disconnect(self._sync)
        self.library.events.materials.disconnect(self._sync_library)


class QtTargetPrompt(QObject):
    """A real rig's white-reference steps: the operator swaps sample and white panel.

    :meth:`wait` is the runner's ``select_target``: called in the runner thread, it asks
    on the GUI thread (a non-modal box) and blocks until OK, or until :meth:`release`
    (abort, close).
    """

    _needed = Signal(str, object)       # "white" | "sample", threading.Event

    def __init__(self, parent=None):
        super().__init__(parent)
        self._parent, self._waits = parent, []
        self._needed.connect(self._ask)

    def wait(self, name: str) -> None:
        done = threading.Event()
        self._waits.append(done)
        self._needed.emit(name, done)
        done.wait()

    def _ask(self, name: str, done: threading.Event) -> None:
        what = "white reference" if name == "white" else "sample"
        box = QMessageBox(QMessageBox.Information, "Measurement",
                          f"Put the {what} on the table, then press OK.", QMessageBox.Ok,
                          self._parent)
        box.setModal(False)
        box.finished.connect(lambda _code: done.set())
        box.show()

    def release(self) -> None:
        for event in self._waits:
            event.set()
        self._waits.clear()
