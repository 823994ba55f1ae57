"""The Measurement tab: connect to the rig (or the simulated rig), manual control, camera,
plan editor with the estimated duration, acquisition with progress and coverage, and the
measured material added to the session's material list.

The tab composes the widgets and wires them to :class:`app.core.rig_session.RigSession`;
it computes nothing. Device calls run in one worker thread (:class:`QtRigWorker`), plan
estimates in another (newest wins), the acquisition in the runner's own thread; all
results come back through queued signals and are written to the models of
:class:`app.core.rig_state.RigState` on the GUI thread. Errors reach :attr:`message` (and the
window's notifier when there is one) and the tab keeps working.

>>> tab = QtMeasurementTab(output_dir="measurements")        # doctest: +SKIP

:mod:`app.qt.qt_measurement_dock` docks it in the main window.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from types import SimpleNamespace

from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtWidgets import (
    QGroupBox,
    QLabel,
    QMessageBox,
    QScrollArea,
    QSplitter,
    QVBoxLayout,
    QWidget,
)

from app.core import rig_session
from app.core.messages import user_text
from app.core.rig_state import Coverage, RigState
from app.qt.qt_acquisition import QtAcquisition
from app.qt.qt_camera_view import QtCameraView
from app.qt.qt_hemisphere import QtHemisphere
from app.qt.qt_plan_editor import QtPlanEditor
from app.qt.qt_rig_connect import QtRigConnect
from app.qt.qt_rig_status import QtRigStatus
from app.qt.qt_rig_worker import QtLatest, QtRigWorker
from app.qt.qt_run_panel import QtRunPanel
from rig.runner import ACTIVE_STATES, RunState

#: plan edits settle this long (ms) before the planner runs
ESTIMATE_DELAY_MS = 150
#: a column's scroll area needs this much beyond its contents (frame, vertical scroll bar), px
SCROLL_MARGIN = 24
#: device operations during which the camera cannot be used
_EXCLUSIVE = ("acquisition", "connecting", "disconnecting")
#: answers of the close question while a run is under way (the last one is the escape)
CLOSE_CHOICES = ("Pause and keep the journal", "Abort the run", "Cancel")
DEFAULT_OUTPUT_DIR = Path.home() / "SpectraCAD" / "measurements"


def _group(title: str, *widgets) -> QGroupBox:
    box = QGroupBox(title)
    layout = QVBoxLayout(box)
    for w in widgets:
        layout.addWidget(w)
    return box


class QtMeasurementTab(QWidget):
    """The rig operator's tab (a standalone widget; see :mod:`app.qt.qt_measurement_dock`).

    Parameters
    ----------
    notifier : app.qt.qt_notifier.QtNotifier, optional; errors are also sent there
    output_dir : where automatically named material files go
    connect_options : extra :class:`app.core.rig_state.ConnectSpec` fields (tests: faults,
        timeouts, sensor size)
    ask : callable(title, text, choices) -> the chosen one of ``choices`` (button texts;
        the last is the safe answer, also given on Escape); default a modal
        :class:`QMessageBox`; tests pass their own
    """

    material_added = Signal(str)                   # path of the new material file
    run_finished = Signal(str)                     # final state: done, aborted, failed
    error_shown = Signal(str)
    status_updated = Signal()
    snapshot_shown = Signal()
    plan_ready = Signal()

    def __init__(self, parent=None, *, notifier=None, output_dir=None, connect_options=None,
                 ask=None):
        super().__init__(parent)
        self.state = RigState()
        self.session = rig_session.RigSession()
        self.notifier = notifier
        self.output_dir = Path(output_dir) if output_dir else DEFAULT_OUTPUT_DIR
        self.connect_options = dict(connect_options or {})
        self.ask = ask or self._ask
        self.worker = QtRigWorker(name="rig-devices", parent=self)
        self._plan_worker = QtRigWorker(name="rig-planner", parent=self)
        self.planner = QtLatest(self._plan_worker, self)
        self.plan = None
        self.message = ""
        self._snap_pending = False
        self.acquisition = QtAcquisition(self)
        self._closed = False
        self._build()
        self._wire()

    # ------------------------------------------------------------------ composition
    def _build(self) -> None:
        s = self.state
        import spectral

        bands = spectral.BandModel.default()
        self.band_labels = tuple(f"{c:.0f} nm" for c in bands.centers_nm)
        self.n_bands = bands.n_bands
        self.connect_panel = QtRigConnect(s.connection, s.devices)
        self.status_panel = QtRigStatus(s.devices, band_labels=self.band_labels)
        self.camera_view = QtCameraView(s.camera)
        self.plan_editor = QtPlanEditor(s.plan)
        self.run_panel = QtRunPanel(s.run, s.library)
        self.hemisphere = QtHemisphere(s.run)
        self.message_label = QLabel("")
        self.message_label.setWordWrap(True)
        self.message_label.setStyleSheet("color: #b00020")
        left = QWidget()
        lbox = QVBoxLayout(left)
        lbox.addWidget(_group("Connection", self.connect_panel))
        lbox.addWidget(_group("Devices", self.status_panel))
        lbox.addStretch()
        right = QWidget()
        rbox = QVBoxLayout(right)
        rbox.addWidget(_group("Plan", self.plan_editor))
        rbox.addWidget(_group("Acquisition", self.run_panel))
        rbox.addStretch()
        middle = QSplitter(Qt.Vertical)
        middle.addWidget(_group("Camera", self.camera_view))
        middle.addWidget(_group("Coverage", self.hemisphere))
        splitter = QSplitter(Qt.Horizontal)
        for w in (left, middle, right):
            scroll = QScrollArea()
            scroll.setWidget(w)
            scroll.setWidgetResizable(True)
            splitter.addWidget(scroll)
        # the side columns as wide as they need (no sideways scrolling), the camera takes the rest
        splitter.setStretchFactor(1, 1)
        sides = [w.minimumSizeHint().width() + SCROLL_MARGIN for w in (left, right)]
        splitter.setSizes([sides[0], max(self.width() - sum(sides), 1), sides[1]])
        box = QVBoxLayout(self)
        box.addWidget(splitter, 1)
        box.addWidget(self.message_label)

    def _wire(self) -> None:
        s = self.state
        self.connect_panel.connect_requested.connect(self.connect_rig)
        self.connect_panel.disconnect_requested.connect(self.disconnect_rig)
        self.status_panel.home_requested.connect(self.home)
        self.status_panel.refresh_requested.connect(self.refresh_status)
        self.status_panel.jog_requested.connect(self.jog)
        self.status_panel.filter_requested.connect(self.select_filter)
        self.camera_view.snap_requested.connect(self.snap)
        acq = self.acquisition
        self.run_panel.start_requested.connect(acq.start)
        self.run_panel.pause_requested.connect(acq.pause)
        self.run_panel.resume_requested.connect(acq.resume)
        self.run_panel.abort_requested.connect(acq.abort)
        self.run_panel.continue_requested.connect(acq.continue_run)
        self._estimate_timer = QTimer(self, singleShot=True, interval=ESTIMATE_DELAY_MS)
        self._estimate_timer.timeout.connect(self._estimate)
        s.plan.events.connect(self._plan_edited)
        s.devices.events.connect(self._update_enabled)
        s.run.events.state.connect(self._update_enabled)
        self.acquisition.material_added.connect(self.material_added)
        self.acquisition.run_finished.connect(self.run_finished)
        self._update_enabled()

    def _update_enabled(self, *_args) -> None:
        d, r = self.state.devices, self.state.run
        idle = d.connected and not d.operation
        # the camera queues behind manual moves; only a run or a (dis)connection owns it
        owner = d.operation.partition(" ")[0]       # "acquisition (paused)" -> acquisition
        self.camera_view.set_enabled(d.connected and owner not in _EXCLUSIVE)
        self.plan_editor.set_editable(r.state not in ACTIVE_STATES | {RunState.REDUCING})
        self.run_panel.set_ready(plan_ok=self.plan is not None, idle=idle)

    # ------------------------------------------------------------------ errors
    def report_error(self, title: str):
        def show(exc: BaseException) -> None:
            self.state.devices.operation = ""
            self.message = f"{title}: {user_text(exc)}"
            self.message_label.setText(self.message)
            if self.notifier is not None:
                self.notifier.error(title, exc)
            self.error_shown.emit(self.message)
        return show

    def clear_message(self) -> None:
        self.message = ""
        self.message_label.setText("")

    # ------------------------------------------------------------------ connection
    def connect_rig(self) -> None:
        spec = self.state.connection.to_spec(**self.connect_options)
        self.state.devices.operation = "connecting"
        self.clear_message()
        self.worker.submit(lambda: self.session.connect(spec), self._connected,
                           self.report_error("Connect"))

    def _connected(self, description: str) -> None:
        d = self.state.devices
        d.n_slots = self.session.config.filter_positions
        d.description, d.connected, d.operation = description, True, ""
        self.refresh_status()
        self._estimate_soon()

    def disconnect_rig(self) -> None:
        self.state.camera.live = False
        self.state.devices.operation = "disconnecting"
        self.worker.submit(self.session.disconnect, self._disconnected,
                           self.report_error("Disconnect"))

    def _disconnected(self, _result=None) -> None:
        d = self.state.devices
        d.connected, d.status, d.description, d.operation = False, None, "", ""
        if self.state.run.state in ACTIVE_STATES:
            self.state.run.state = RunState.ABORTED

    # ------------------------------------------------------------------ manual control
    def _device_op(self, label: str, fn) -> None:
        self.state.devices.operation = label
        self.clear_message()
        self.worker.submit(fn, self._status, self.report_error(label))

    def _status(self, status) -> None:
        d = self.state.devices
        d.status, d.operation = status, ""
        self.status_updated.emit()

    def refresh_status(self) -> None:
        self._device_op("reading status", self.session.status)

    def home(self) -> None:
        self._device_op("homing", self.session.home)

    def jog(self, axis: str, delta_deg: float) -> None:
        self._device_op(f"jogging {axis} {delta_deg:+g}°",
                        lambda: self.session.jog(axis, delta_deg))

    def select_filter(self, slot: int) -> None:
        self._device_op(f"filter → {slot}", lambda: self.session.set_filter(slot))

    def snap(self) -> None:
        """One frame at the current exposure (dropped while the previous one is in flight)."""
        if self._snap_pending:
            return
        exposure = self.state.camera.exposure_s
        self._snap_pending = True
        self.worker.submit(lambda: self.session.snap(exposure), self._snapped, self._snap_failed)

    def _snapped(self, snapshot) -> None:
        self._snap_pending = False
        self.state.camera.snapshot = snapshot
        self.snapshot_shown.emit()

    def _snap_failed(self, exc) -> None:
        self._snap_pending = False
        self.state.camera.live = False
        self.report_error("Snap")(exc)

    # ------------------------------------------------------------------ plan
    def _plan_edited(self, *_args) -> None:
        if not self._estimating:      # the planner's own answer is not an edit
            self._estimate_soon()

    _estimating = False

    def _estimate_soon(self) -> None:
        self.plan = None
        self._update_enabled()
        self._estimate_timer.start()

    def _estimate(self) -> None:
        m = self.state.plan
        values = SimpleNamespace(**{f.name: getattr(m, f.name) for f in fields(m)})
        config, n = self.session.config, self.n_bands
        self._set_plan_info(estimate="estimating…")
        self.planner.submit(lambda: rig_session.build_plan(values, config, n),
                            self._planned, self._plan_failed)

    def _set_plan_info(self, **values) -> None:
        self._estimating = True
        try:
            for key, value in values.items():
                setattr(self.state.plan, key, value)
        finally:
            self._estimating = False

    def _planned(self, result) -> None:
        plan, duration = result
        self.plan = plan
        self._set_plan_info(estimate=rig_session.describe(plan, duration), n_poses=plan.n_poses)
        if self.state.run.state not in ACTIVE_STATES:
            self.state.run.coverage = Coverage(plan.angles, plan.angles[:0, 0].astype(int),
                                               plan.angles[:0, 0])
        self._update_enabled()
        self.plan_ready.emit()

    def _plan_failed(self, exc) -> None:
        self.plan = None
        self._set_plan_info(estimate=f"invalid plan: {exc}", n_poses=0)
        self._update_enabled()

    def _ask(self, title: str, text: str, choices) -> str:
        """A modal question with one button per choice; the last one is the escape."""
        box = QMessageBox(QMessageBox.Warning, title, text, parent=self)
        buttons = [box.addButton(c, QMessageBox.AcceptRole) for c in choices[:-1]]
        buttons.append(box.addButton(choices[-1], QMessageBox.RejectRole))
        box.setDefaultButton(buttons[-1])
        box.setEscapeButton(buttons[-1])
        box.exec()
        clicked = box.clickedButton()
        return choices[buttons.index(clicked)] if clicked in buttons else choices[-1]

    # ------------------------------------------------------------------ close
    def confirm_close(self) -> bool:
        """Ask what becomes of a run under way before the tab closes; False keeps it open.

        "Pause and keep the journal" waits for the step in progress to be committed, so the
        run continues later from its journal; "Abort the run" stops at once (what was
        measured stays in the journal); "Cancel" keeps the window open, the run going.
        """
        if self._closed or not self.session.running:
            return True
        answer = self.ask("A measurement is running",
                          "Closing stops the acquisition. Pause it and keep the journal to "
                          "continue later, or abort the run?", CLOSE_CHOICES)
        if answer == CLOSE_CHOICES[0]:
            self.acquisition.target_prompt.release()
            self.session.pause_run()
        elif answer != CLOSE_CHOICES[1]:
            return False
        return True

    def close_tab(self) -> None:
        """Stop live view and any run (its journal keeps what was measured), close ports."""
        if self._closed:
            return
        self._closed = True
        self.state.camera.live = False
        self.acquisition.target_prompt.release()
        self.worker.close()
        self._plan_worker.close()
        self.session.disconnect()
        self.camera_view.close_view()
        for panel in (self.connect_panel, self.status_panel, self.plan_editor, self.run_panel,
                      self.hemisphere):
            panel.disconnect_model()
        self.state.plan.events.disconnect(self._plan_edited)

    def showEvent(self, event):
        """The first estimate waits until the tab is seen (or a rig is connected)."""
        super().showEvent(event)
        if self.plan is None and not self._estimate_timer.isActive():
            self._estimate_soon()

    def closeEvent(self, event):
        if not self.confirm_close():
            event.ignore()
            return
        self.close_tab()
        super().closeEvent(event)


__all__ = ["QtMeasurementTab"]
