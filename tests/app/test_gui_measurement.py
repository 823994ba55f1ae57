"""The Measurement tab driven against the simulated rig (pytest-qt, under Xvfb).

Tiny plans (45° isotropic grid, 2 bands, a grey Lambertian) on a small simulated
camera keep the whole file well under a minute. Waits use qtbot.waitSignal/waitUntil.
"""

from __future__ import annotations

import numpy as np
import pytest

from rig.sim.faults import FaultPlan

pytestmark = pytest.mark.gui

#: ms to wait for one device operation (serial exchanges through ptys, simulated moves)
OP_MS = 20_000
#: ms to wait for a tiny acquisition and its reduction
RUN_MS = 60_000
#: position readback tolerance (degrees): half a pulse at 400 pulses/°
POS_TOL = 0.5 / 400
#: every command of the sample stage but the relative set-up M: is spared by the fault
#: simulated seconds per wall second of the acquisition tests
RUN_ACCELERATION = 50.0
SPARED = ("Q:", "!:", "A:", "G:", "H:", "R:", "L:", "D:", "?:")


class Answers:
    """The tab's ``ask``: records each question's choices and answers from ``answers``
    (then the first choice)."""

    def __init__(self, *answers):
        self.answers, self.asked = list(answers), []

    def __call__(self, title, text, choices):
        self.asked.append((title, text, tuple(choices)))
        return self.answers.pop(0) if self.answers else choices[0]


def _tab(qtbot, tmp_path, acceleration=0.0, ask=None, **options):
    from app.qt.qt_measurement import QtMeasurementTab

    tab = QtMeasurementTab(output_dir=tmp_path, ask=ask or Answers(), connect_options={
        "sensor_shape": (24, 32), "timeout_s": 0.2, **options})
    qtbot.addWidget(tab)
    _configure(tab, acceleration)
    return tab


def _configure(tab, acceleration):
    tab.state.connection.sample = "lambert:0.5"
    tab.state.connection.acceleration = acceleration  # 0: virtual clock, moves cost no time
    p = tab.state.plan
    p.step_deg, p.theta_max_deg, p.bands, p.isotropic = 45.0, 80.0, "1,9", True
    return tab


def _connect(qtbot, tab):
    with qtbot.waitSignal(tab.status_updated, timeout=OP_MS):
        tab.connect_panel.connect_button.click()
    assert tab.state.devices.connected
    qtbot.waitUntil(lambda: tab.plan is not None, timeout=OP_MS)


@pytest.fixture
def tab(qtbot, tmp_path):
    tab = _tab(qtbot, tmp_path)
    yield tab
    tab.close_tab()


@pytest.fixture
def connected(qtbot, tab):
    _connect(qtbot, tab)
    return tab


@pytest.fixture
def slow(qtbot, tmp_path):
    """Connected at 50x real time: a tiny run lasts about a second, long enough to pause."""
    tab = _tab(qtbot, tmp_path, acceleration=RUN_ACCELERATION)
    _connect(qtbot, tab)
    yield tab
    tab.close_tab()


def test_connect_shows_status_and_plan_estimate(connected, qtbot):
    tab = connected
    st = tab.state.devices.status
    assert set(st.positions) == {"arm", "yaw", "tilt", "spin"}
    assert tab.status_panel.position_labels["tilt"].text().endswith("°")
    assert "simulated rig" in tab.connect_panel.description.text()
    plan = tab.plan
    assert plan.bands == (0, 8) and plan.grid.kind == "isotropic3d"
    assert f"{plan.n_poses} poses" in tab.plan_editor.estimate_label.text()
    assert "estimated" in tab.plan_editor.estimate_label.text()
    qtbot.waitUntil(tab.run_panel.start_button.isEnabled, timeout=OP_MS)
    assert not tab.connect_panel.connect_button.isEnabled()


def test_plan_edit_updates_estimate(connected, qtbot):
    tab = connected
    before = tab.plan.n_poses
    tab.plan_editor.fields["step_deg"].setValue(20.0)
    qtbot.waitUntil(lambda: tab.plan is not None and tab.plan.n_poses > before, timeout=OP_MS)
    assert f"{tab.plan.n_poses} poses" in tab.plan_editor.estimate_label.text()
    tab.plan_editor.bands.setText("99")
    tab.plan_editor.bands.editingFinished.emit()
    qtbot.waitUntil(lambda: "invalid plan" in tab.plan_editor.estimate_label.text(),
                    timeout=OP_MS)
    assert tab.plan is None and not tab.run_panel.start_button.isEnabled()


def test_jog_home_and_filter_reflected_in_status(connected, qtbot):
    tab = connected
    tab.status_panel.jog_axis.setCurrentText("tilt")
    tab.status_panel.jog_step.setValue(7.5)
    with qtbot.waitSignal(tab.status_updated, timeout=OP_MS):
        tab.status_panel.jog_plus.click()
    assert tab.state.devices.status.positions["tilt"] == pytest.approx(7.5, abs=POS_TOL)
    assert tab.status_panel.position_labels["tilt"].text() == "+7.500°"
    assert tab.session.sim.world.stage()["tilt"] == pytest.approx(7.5, abs=POS_TOL)
    tab.status_panel.filter_slot.setValue(5)
    with qtbot.waitSignal(tab.status_updated, timeout=OP_MS):
        tab.status_panel.filter_button.click()
    assert tab.state.devices.status.filter_slot == 5
    assert tab.status_panel.filter_label.text().startswith("5 (")
    assert tab.session.sim.world.filter_slot == 5
    with qtbot.waitSignal(tab.status_updated, timeout=OP_MS):
        tab.status_panel.home_button.click()
    assert all(abs(v) <= POS_TOL for v in tab.state.devices.status.positions.values())


def test_snap_shows_frame_with_saturation_overlay(connected, qtbot):
    tab = connected
    view = tab.camera_view
    view.exposure.setValue(10.0)                     # ms
    with qtbot.waitSignal(tab.snapshot_shown, timeout=OP_MS):
        view.snap_button.click()
    snap = tab.state.camera.snapshot
    assert snap.frame.shape == (24, 32) and snap.frame.dtype == np.uint16
    assert snap.meta["exposure_s"] == pytest.approx(0.01)
    assert view.image is not None and view.image.shape == (24, 32, 3)
    assert not view.picture.pixmap().isNull()
    dim_saturated = snap.n_saturated
    view.exposure.setValue(60000.0)                  # a minute: everything saturates
    with qtbot.waitSignal(tab.snapshot_shown, timeout=OP_MS):
        view.snap_button.click()
    snap = tab.state.camera.snapshot
    assert snap.n_saturated > dim_saturated and snap.n_saturated == snap.frame.size
    red = np.all(view.image == (255, 0, 0), axis=-1)
    assert red.all(), "every saturated pixel is overlaid in red"
    assert f"{snap.n_saturated} saturated" in view.stats.text()


def test_live_view_refreshes_frames(connected, qtbot):
    tab = connected
    shown = []
    tab.snapshot_shown.connect(lambda: shown.append(tab.state.camera.snapshot))
    tab.camera_view.live.setChecked(True)
    qtbot.waitUntil(lambda: len(shown) >= 2, timeout=OP_MS)
    tab.camera_view.live.setChecked(False)
    assert not tab.camera_view.timer.isActive()
    assert shown[0] is not shown[1]


def _start(qtbot, tab):
    with qtbot.waitSignal(tab.acquisition.progress, timeout=RUN_MS):
        tab.run_panel.start_button.click()


def test_run_pause_resume_finish_adds_material(slow, qtbot):
    import spectral

    tab = slow
    _start(qtbot, tab)
    tab.run_panel.pause_button.click()
    qtbot.waitUntil(lambda: tab.state.run.state == "paused", timeout=RUN_MS)
    p = tab.state.run.progress
    assert p.steps_done < p.steps_total
    assert tab.run_panel.resume_button.isEnabled() and not tab.run_panel.pause_button.isEnabled()
    assert not tab.status_panel.home_button.isEnabled(), "no manual control during a run"
    with qtbot.waitSignal(tab.material_added, timeout=RUN_MS) as blocker:
        tab.run_panel.resume_button.click()
    path = blocker.args[0]
    assert tab.state.run.state == "done"
    assert tab.state.library.materials == (path,)
    assert tab.run_panel.materials.item(0).text() == path
    material = spectral.MeasuredBRDF.load(path)
    assert material.n_bands == 2
    assert tab.hemisphere.n_measured == tab.plan.n_poses == tab.hemisphere.n_planned
    tab.show()
    qtbot.waitExposed(tab)
    planned, measured = tab.hemisphere.figure.axes[0].collections
    cov = tab.state.run.coverage
    assert len(planned.get_offsets()) == len(measured.get_offsets()) == tab.plan.n_poses
    np.testing.assert_array_equal(measured.get_array(), cov.signal)
    assert np.ptp(cov.signal) > 0, "signal differs between directions (cos θi)"
    assert tab.run_panel.bar.value() == 1000
    qtbot.waitUntil(tab.status_panel.home_button.isEnabled, timeout=OP_MS)


def test_abort_keeps_measured_steps_in_journal(slow, qtbot):
    from rig.journal import Journal

    tab = slow
    _start(qtbot, tab)
    with qtbot.waitSignal(tab.run_finished, timeout=RUN_MS) as blocker:
        tab.run_panel.abort_button.click()
    assert blocker.args == ["aborted"]
    assert tab.acquisition.tab.ask.asked[-1][0] == "Abort the measurement?"
    run = tab.state.run
    assert run.state == "aborted" and run.result == ""
    with Journal(run.run_dir) as j:
        kept = j.done_steps()
        samples = j.samples()
    assert 0 < len(kept) < len(tab.plan.steps)
    assert len(samples) == sum(len(tab.plan.steps[i].bands) for i in kept)
    assert f"{len(kept)} of {len(tab.plan.steps)} steps kept" in run.message
    qtbot.waitUntil(tab.run_panel.start_button.isEnabled, timeout=OP_MS)
    assert tab.state.library.materials == ()
    # continue from the journal: only the missing steps are measured, none twice
    assert tab.run_panel.continue_button.isEnabled()
    with qtbot.waitSignal(tab.material_added, timeout=RUN_MS):
        tab.run_panel.continue_button.click()
    with Journal(run.run_dir) as j:
        assert j.done_steps() == set(range(len(tab.plan.steps)))
        assert len(j.samples()) == sum(len(s.bands) for s in tab.plan.steps)


def test_fault_during_a_run_pauses_with_the_message_and_resumes(slow, qtbot):
    from rig.sim.faults import FaultInjector

    tab = slow
    filters = tab.session.sim.servers["filters"]
    _start(qtbot, tab)
    filters.faults = FaultInjector(FaultPlan(rates={"ng": 1.0}))     # the wheel refuses all
    qtbot.waitUntil(lambda: tab.state.run.state == "paused", timeout=RUN_MS)
    assert "paused at step" in tab.state.run.message and "Command error" in tab.state.run.message
    assert tab.state.run.message in tab.run_panel.label.text()
    filters.faults = FaultInjector(None)
    with qtbot.waitSignal(tab.material_added, timeout=RUN_MS):
        tab.run_panel.resume_button.click()
    assert tab.state.run.state == "done"


def test_fault_injected_timeout_is_shown_and_tab_keeps_working(qtbot, tmp_path):
    faults = {"sample": FaultPlan(rates={"drop": 1.0}, spare=SPARED)}
    tab = _tab(qtbot, tmp_path, faults=faults)
    try:
        _connect(qtbot, tab)
        tab.status_panel.jog_axis.setCurrentText("tilt")
        with qtbot.waitSignal(tab.error_shown, timeout=OP_MS) as blocker:
            tab.status_panel.jog_plus.click()
        # in the operator's words: what did not answer, not the exception's class
        assert "no complete reply" in blocker.args[0] and "DeviceTimeout" not in blocker.args[0]
        assert tab.message_label.text() == blocker.args[0]
        assert tab.state.devices.operation == "" and tab.state.devices.connected
        # the other stage and the filter wheel still answer
        tab.status_panel.jog_axis.setCurrentText("arm")
        tab.status_panel.jog_step.setValue(15.0)
        with qtbot.waitSignal(tab.status_updated, timeout=OP_MS):
            tab.status_panel.jog_plus.click()
        assert tab.state.devices.status.positions["arm"] == pytest.approx(15.0, abs=POS_TOL)
        assert tab.message_label.text() == ""
    finally:
        tab.close_tab()


def test_connect_error_is_shown(qtbot, tmp_path):
    from app.qt.qt_notifier import QtNotifier

    tab = _tab(qtbot, tmp_path)
    tab.notifier = QtNotifier(dialogs=False)
    try:
        tab.state.connection.mode = "ports"
        tab.state.connection.ports = {"light": str(tmp_path / "no-such-port"),
                                      "sample": str(tmp_path / "no-such-port"),
                                      "filters": str(tmp_path / "no-such-port")}
        with qtbot.waitSignal(tab.error_shown, timeout=OP_MS) as blocker:
            tab.connect_panel.connect_button.click()
        assert blocker.args[0].startswith("Connect:")
        assert tab.notifier.messages[-1][:2] == ("error", "Connect")
        assert not tab.state.devices.connected
        assert tab.connect_panel.connect_button.isEnabled()
    finally:
        tab.close_tab()


def test_main_window_docks_the_tab(gui_window, tmp_path):
    w = gui_window
    tab = w.measurement_tab
    assert w.measurement_dock.widget() is tab and tab.notifier is w.notifier
    window_menu = next(a.menu() for a in w.menuBar().actions() if a.text() == "&Window")
    assert w.measurement_dock.toggleViewAction() in window_menu.actions()
    path = str(tmp_path / "measured.h5")
    tab.material_added.emit(path)
    assert path in w.scene_tree.materials()


def test_plan_editor_mirror_symmetry_reaches_the_plan(connected, qtbot):
    tab = connected
    editor = tab.plan_editor
    assert not editor.symmetry.isEnabled()  # isotropic grid: nothing to mirror
    editor.checks["isotropic"].setChecked(False)
    assert editor.symmetry.isEnabled()
    qtbot.waitUntil(lambda: tab.plan is not None and tab.plan.grid.kind != "isotropic3d",
                    timeout=OP_MS)
    full_poses = tab.plan.n_poses
    editor.symmetry.setCurrentIndex(editor.symmetry.findData("orthotropic"))
    assert tab.state.plan.symmetry == "orthotropic"
    qtbot.waitUntil(lambda: tab.plan is not None and tab.plan.symmetry == "orthotropic",
                    timeout=OP_MS)
    assert tab.plan.n_poses < full_poses
    assert "orthotropic" in editor.estimate_label.text()


def _docked(qtbot, tmp_path, ask):
    """A Measurement tab docked in a bare main window at 10x real time (a run of a few s)."""
    from PySide6.QtWidgets import QMainWindow

    from app.qt.qt_measurement_dock import install_measurement_tab

    window = QMainWindow()
    qtbot.addWidget(window)
    tab = install_measurement_tab(window, output_dir=tmp_path, ask=ask, connect_options={
        "sensor_shape": (24, 32), "timeout_s": 0.2})
    _configure(tab, 10.0)
    window.show()
    _connect(qtbot, tab)
    return window, tab


def _resume_in_a_new_session(run_dir, out):
    """Continue ``run_dir`` on a freshly connected simulated rig (a restart); the path."""
    from app.core.rig_session import RigSession, journal_plan
    from app.core.rig_state import ConnectSpec

    session = RigSession()
    session.connect(ConnectSpec(sample="lambert:0.5", acceleration=0.0, sensor_shape=(24, 32)))
    try:
        session.start_run(journal_plan(run_dir), run_dir, on_progress=lambda *report: None,
                          resume=True)
        return session.finish_run(out)
    finally:
        session.disconnect()


def test_close_during_a_run_asks_cancel_keeps_it_pause_keeps_the_journal(qtbot, tmp_path):
    from app.qt.qt_measurement import CLOSE_CHOICES
    from rig.journal import Journal

    ask = Answers("Cancel", "Pause and keep the journal")
    window, tab = _docked(qtbot, tmp_path, ask)
    _start(qtbot, tab)
    window.close()
    assert ask.asked[0][2] == CLOSE_CHOICES
    assert window.isVisible() and tab.session.running, "Cancel keeps the window and the run"
    run_dir, plan = tab.state.run.run_dir, tab.plan
    window.close()
    assert len(ask.asked) == 2 and not window.isVisible()
    assert not tab.session.running and tab.session.devices is None
    with Journal(run_dir) as j:
        kept, samples = j.done_steps(), j.samples()
    assert 0 < len(kept) < len(plan.steps)
    assert len(samples) == sum(len(plan.steps[i].bands) for i in kept)
    out = _resume_in_a_new_session(run_dir, tmp_path / "resumed.h5")
    with Journal(run_dir) as j:
        assert j.done_steps() == set(range(len(plan.steps)))
    assert (tmp_path / "resumed.h5").exists() and out.endswith("resumed.h5")


def test_close_during_a_run_can_abort_it(qtbot, tmp_path):
    from rig.journal import Journal

    window, tab = _docked(qtbot, tmp_path, Answers("Abort the run"))
    _start(qtbot, tab)
    window.close()
    assert not window.isVisible() and not tab.session.running
    with Journal(tab.state.run.run_dir) as j:
        assert len(j.done_steps()) < len(tab.plan.steps)


def test_close_without_a_run_does_not_ask(qtbot, tmp_path):
    ask = Answers()
    window, _tab_ = _docked(qtbot, tmp_path, ask)
    window.close()
    assert not window.isVisible() and ask.asked == []


def test_abort_asks_and_keep_measuring_keeps_the_run(qtbot, tmp_path):
    from app.qt.qt_acquisition import ABORT_CHOICES

    ask = Answers("Keep measuring")
    tab = _tab(qtbot, tmp_path, acceleration=RUN_ACCELERATION, ask=ask)
    try:
        _connect(qtbot, tab)
        _start(qtbot, tab)
        with qtbot.waitSignal(tab.run_finished, timeout=RUN_MS) as blocker:
            tab.run_panel.abort_button.click()
            assert ask.asked[-1][2] == ABORT_CHOICES
            assert tab.session.runner is not None and not tab.session.runner._abort.is_set()
        assert blocker.args == ["done"], "the run was not aborted"
    finally:
        tab.close_tab()


def test_device_panel_follows_the_run_state_and_the_stages(slow, qtbot):
    from rig.journal import Journal

    tab = slow
    readouts = []
    tab.state.devices.events.status.connect(
        lambda *_: readouts.append({a: lab.text() for a, lab in
                                    tab.status_panel.position_labels.items()}))
    _start(qtbot, tab)
    qtbot.waitUntil(lambda: "running" in tab.status_panel.busy_label.text(), timeout=RUN_MS)
    tab.run_panel.pause_button.click()
    qtbot.waitUntil(lambda: tab.state.run.state == "paused", timeout=RUN_MS)
    assert tab.status_panel.busy_label.text() == "acquisition (paused)"
    with Journal(tab.state.run.run_dir) as j:
        stage = j.last_state()["stage"]
    for axis, label in tab.status_panel.position_labels.items():
        assert label.text() == f"{stage[axis]:+.3f}°"
    with qtbot.waitSignal(tab.material_added, timeout=RUN_MS):
        tab.run_panel.resume_button.click()
    assert len({tuple(r.values()) for r in readouts}) > 2, "the readouts move with the stages"
    assert any(t != "+0.000°" for r in readouts for t in r.values())


def test_an_output_file_that_cannot_be_written_is_explained(connected, qtbot, tmp_path):
    blocker_file = tmp_path / "not-a-folder"
    blocker_file.write_text("")
    tab = connected
    tab.run_panel.output.setText(str(blocker_file / "satin.h5"))
    with qtbot.waitSignal(tab.error_shown, timeout=OP_MS) as blocker:
        tab.run_panel.start_button.click()
    message = blocker.args[0]
    assert "Error" not in message, message
    assert f"The material file '{blocker_file / 'satin.h5'}' cannot be written" in message
    assert "Choose another material file" in message


def test_serial_ports_missing_are_named_by_their_labels(qtbot, tmp_path):
    from app.core.rig_state import PORT_DEVICES

    tab = _tab(qtbot, tmp_path)
    try:
        tab.state.connection.mode = "ports"
        tab.state.connection.ports = {"light": "", "sample": str(tmp_path / "tty"),
                                      "filters": ""}
        with qtbot.waitSignal(tab.error_shown, timeout=OP_MS) as blocker:
            tab.connect_panel.connect_button.click()
        message = blocker.args[0]
        assert (f"No serial port chosen for {PORT_DEVICES['light']}, {PORT_DEVICES['filters']}"
                in message), message
        assert "'light'" not in message and "'filters'" not in message and "Error" not in message
    finally:
        tab.close_tab()


def test_continue_with_another_sample_is_refused(slow, qtbot):
    from rig.journal import Journal

    tab = slow
    _start(qtbot, tab)
    with qtbot.waitSignal(tab.run_finished, timeout=RUN_MS):
        tab.run_panel.abort_button.click()
    qtbot.waitUntil(tab.connect_panel.disconnect_button.isEnabled, timeout=OP_MS)
    tab.disconnect_rig()
    qtbot.waitUntil(lambda: not tab.state.devices.connected, timeout=OP_MS)
    tab.state.connection.sample = "plastic"
    _connect(qtbot, tab)
    with Journal(tab.state.run.run_dir) as j:
        before = j.done_steps()
    qtbot.waitUntil(tab.run_panel.continue_button.isEnabled, timeout=OP_MS)
    with qtbot.waitSignal(tab.error_shown, timeout=RUN_MS) as blocker:
        tab.run_panel.continue_button.click()
    assert ("This run measured sample 'lambert:0.5'; the rig now holds 'plastic'. Load the "
            "original sample or start a new run.") in blocker.args[0]
    assert tab.state.library.materials == ()
    with Journal(tab.state.run.run_dir) as j:
        assert j.done_steps() == before


def test_the_default_question_is_a_message_box_with_the_choices(qtbot, tmp_path):
    from PySide6.QtCore import QTimer
    from PySide6.QtWidgets import QApplication, QMessageBox

    from app.qt.qt_measurement import CLOSE_CHOICES, QtMeasurementTab

    tab = QtMeasurementTab(output_dir=tmp_path)
    qtbot.addWidget(tab)
    seen = []

    def answer():
        box = QApplication.activeModalWidget()
        if not isinstance(box, QMessageBox):
            QTimer.singleShot(10, answer)
            return
        seen.extend(b.text() for b in box.buttons())
        next(b for b in box.buttons() if b.text() == CLOSE_CHOICES[1]).click()

    QTimer.singleShot(0, answer)
    try:
        assert tab.ask("A measurement is running", "…", CLOSE_CHOICES) == CLOSE_CHOICES[1]
        assert sorted(seen) == sorted(CLOSE_CHOICES)
    finally:
        tab.close_tab()
