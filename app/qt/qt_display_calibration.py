"""Display ▸ Calibrate…: calibrate the display with the PR-655 spectroradiometer.

The dialog runs :mod:`rig.display_calibration` (the same functions as
``spectracad display-calibrate``) in a worker thread. Each patch is painted full-screen
on the chosen screen through the output window (:class:`PatchScreen`, which waits for the
GUI thread to paint it before the meter measures), and, with no port given, also shown by
the simulated six-primary display that the simulated PR-655 behind a pty looks at
(:class:`rig.simulate_display.SimDisplayBench`). The result table gets one row per check:
the 30 held-out colours after the fit, after the display drifted, after a refit.

The main window needs one line, ``install_display_calibration(self)``.
"""

from __future__ import annotations

import threading

import numpy as np
from PySide6.QtCore import QEvent, QObject, Qt, QThread, Signal
from PySide6.QtGui import QGuiApplication
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QProgressBar,
    QPushButton,
    QSpinBox,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
)

from app.qt.qt_rig_worker import QtRigWorker
from rig.display_calibration import MIN_PATCHES, N_TEST, Stopped

#: result table columns: (header, report key, format)
COLUMNS = (("check", None, "{}"), ("ΔE00 mean", "dE00_mean", "{:.2f}"),
           ("ΔE00 p95", "dE00_p95", "{:.2f}"), ("ΔE00 max", "dE00_max", "{:.2f}"),
           ("ΔE*ab mean", "dEab_mean", "{:.2f}"), ("ΔE*ab max", "dEab_max", "{:.2f}"),
           ("white ΔE00", "white_dE00", "{:.2f}"), ("advice", "recalibrate", "{}"))
PROJECTORS = ("Projector A", "Projector B")
#: s between checks that the GUI painted a patch (the worker then looks at ``closed``)
PAINT_POLL_S = 0.1


def patch_rgb(signals: np.ndarray, wiring: dict, projector: int) -> np.ndarray:
    """(3,) uint8 the output window shows for six ``signals`` in [0, 1]: the chosen
    projector's channels of a dual-RGB wiring, the first three otherwise."""
    s = np.clip(np.asarray(signals, float), 0.0, 1.0)
    rgb = s[list(wiring["map"][projector])] if wiring.get("kind") == "dual-rgb" else s[:3]
    return np.round(rgb * 255).astype(np.uint8)


class PatchScreen(QObject):
    """The calibration's ``screen``: ``show(signals)`` from any thread paints the patch in
    the output window on the GUI thread, returns once it is painted, then shows it on the
    simulated display ``downstream`` (None on a real display)."""

    paint_requested = Signal(object)

    def __init__(self, output_window, wiring: dict, projector: int = 0, downstream=None,
                 parent=None):
        super().__init__(parent)
        self.output_window, self.wiring, self.projector = output_window, wiring, projector
        self.downstream, self.closed, self.painted = downstream, False, 0
        self._done = threading.Event()
        self.paint_requested.connect(self._paint)  # from the worker: queued to the GUI thread

    def show(self, signals) -> None:
        rgb = patch_rgb(signals, self.wiring, self.projector)
        if QThread.currentThread() == self.thread():
            self._paint(rgb)
        else:
            self._done.clear()
            self.paint_requested.emit(rgb)
            while not self._done.wait(PAINT_POLL_S):
                if self.closed:
                    raise Stopped("the calibration window closed")
        if self.downstream is not None:
            self.downstream.show(signals)

    def _paint(self, rgb) -> None:
        if not self.closed:
            self.output_window.show_patch(rgb)
            self.painted += 1
        self._done.set()


class QtDisplayCalibration(QDialog):
    """The dialog (module docstring). ``output_window()`` returns the output window to
    paint on (made and shown on demand); ``finished_check(name)`` after each check."""

    progressed = Signal(int, int, str)
    finished_check = Signal(str)
    failed = Signal(str)
    closed = Signal()

    def __init__(self, output_window, parent=None, *, notifier=None, choose_file=None):
        super().__init__(parent)
        self.setWindowTitle("Calibrate display")
        self._output_window, self.notifier = output_window, notifier
        self._choose_file = choose_file or _save_file_name
        self.worker = QtRigWorker(name="display-calibration", parent=self)
        self.calibration = self.bench = self.meter = self.screen = None
        self._stop = threading.Event()
        self._build()
        self.progressed.connect(self._progressed)
        self._set_running(False)

    # ------------------------------------------------------------------ widgets
    def _build(self) -> None:
        self.port = QLineEdit(placeholderText="empty: simulated six-primary display")
        self.screen_choice = QComboBox()
        self.screen_choice.addItems([s.name() for s in QGuiApplication.screens()])
        self.projector = QComboBox()
        self.projector.addItems(PROJECTORS)
        self.patches = QSpinBox(minimum=MIN_PATCHES, maximum=2000, value=120)
        self.drift_hours = QDoubleSpinBox(minimum=0.0, maximum=1e5, value=1000.0, decimals=0,
                                          suffix=" h")
        form = QFormLayout()
        for label, w in (("PR-655 port", self.port), ("Screen", self.screen_choice),
                         ("Patches on", self.projector), ("Fit patches", self.patches),
                         ("Simulated drift", self.drift_hours)):
            form.addRow(label, w)
        self.buttons = {name: QPushButton(name) for name in
                        ("Calibrate", "Stop", "Re-check", "Refit", "Save profile…")}
        row = QHBoxLayout()
        for b in self.buttons.values():
            row.addWidget(b)
        self.progress, self.message = QProgressBar(), QLabel(wordWrap=True)
        self.table = QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels([c[0] for c in COLUMNS])
        box = QVBoxLayout(self)
        for item in (form, row):
            box.addLayout(item)
        for w in (self.progress, self.message, self.table):
            box.addWidget(w)
        for name, slot in (("Calibrate", self.start), ("Stop", self.stop),
                           ("Re-check", self.recheck), ("Refit", self.refit),
                           ("Save profile…", self.save_dialog)):
            self.buttons[name].clicked.connect(slot)
        self.resize(760, 420)

    def _set_running(self, running: bool) -> None:
        have = self.calibration is not None
        for name, on in (("Calibrate", not running), ("Stop", running),
                         ("Re-check", have and not running), ("Refit", have and not running),
                         ("Save profile…", have and not running)):
            self.buttons[name].setEnabled(on)
        for w in (self.port, self.screen_choice, self.projector, self.patches):
            w.setEnabled(not running)

    # ------------------------------------------------------------------ actions
    def start(self) -> None:
        """Measure the fit patches, fit, verify on the held-out colours."""
        n = self.patches.value()
        self._run("calibration", lambda kw: self._session().calibrate(n, kw), self._calibrated)

    def recheck(self) -> None:
        """Age the simulated display by the drift hours (a real one: as it is) and measure
        white and the held-out colours again."""
        hours, cal = self.drift_hours.value(), self.calibration
        label = f"after {hours:g} h" if self.port.text().strip() == "" else "re-check"
        self._run(label, lambda kw: self._session().recheck(cal, hours, kw), self._rechecked)

    def refit(self) -> None:
        """Calibrate again with the same options."""
        cal = self.calibration
        self._run("refit", lambda kw: cal.refit(self.screen, self.meter, **kw), self._calibrated)

    def stop(self) -> None:
        self._stop.set()
        self.message.setText("stopping after this patch…")

    def save_dialog(self) -> None:
        path = self._choose_file(self, "Save display profile", "display-calibrated.json",
                                 "Display profiles (*.json)")
        if path:
            self.calibration.profile.save(path)
            self.message.setText(f"saved {path}")

    # ------------------------------------------------------------------ running
    def _run(self, label: str, job, on_done) -> None:
        self._stop.clear()
        self._prepare_screen()
        self._set_running(True)
        self.message.setText(f"{label}: showing patches on {self.screen_choice.currentText()}")
        kw = {"on_progress": self.progressed.emit, "should_stop": self._stop.is_set}
        self.worker.submit(lambda: (label, job(kw)), on_done, self._failed)

    def _prepare_screen(self) -> None:
        """Paint on the output window, full-screen on the chosen screen."""
        window = self._output_window()
        window.screen_choice.setCurrentIndex(self.screen_choice.currentIndex())
        if window.isFullScreen():   # perhaps on another screen: go there
            window.showNormal()
        window.toggle_full_screen()
        if self.screen is None:
            self.screen = PatchScreen(window, _wiring(), parent=self)
        self.screen.projector = self.projector.currentIndex()

    def _session(self) -> _Session:
        """The meter and, simulated, the bench (made on the first job, in the worker)."""
        return _Session(self)

    def _progressed(self, done: int, total: int, phase: str) -> None:
        self.progress.setRange(0, total)
        self.progress.setValue(done)
        self.progress.setFormat(f"{phase}: %v / %m")

    def _calibrated(self, result) -> None:
        label, cal = result
        self.calibration = cal
        self._add_row(label, cal.report["verification"])
        self._finish(label, f"{label}: profile fitted from {cal.report['patches']} patches; "
                            f"{N_TEST} held-out colours measured")

    def _rechecked(self, result) -> None:
        label, drift = result
        self._add_row(label, drift)
        advice = "re-calibration advised: Refit" if drift["recalibrate"] else "no refit needed"
        self._finish(label, f"{label}: white moved ΔE00 {drift['white_dE00']:.2f}; {advice}")

    def _failed(self, exc: BaseException) -> None:
        self._end_patches()
        self._set_running(False)
        self.message.setText(f"stopped: {exc}" if isinstance(exc, Stopped) else f"failed: {exc}")
        if self.notifier is not None and not isinstance(exc, Stopped):
            self.notifier.error("Display calibration", exc)
        self.failed.emit(str(exc))

    def _finish(self, label: str, text: str) -> None:
        self._end_patches()
        self._set_running(False)
        self.message.setText(text)
        self.finished_check.emit(label)

    def _end_patches(self) -> None:
        window = self._output_window()
        window.show_patch(None)
        if window.isFullScreen():
            window.toggle_full_screen()

    def _add_row(self, label: str, figures: dict) -> None:
        r = self.table.rowCount()
        self.table.insertRow(r)
        for c, (_h, key, fmt) in enumerate(COLUMNS):
            value = label if key is None else figures.get(key)
            if key == "recalibrate":
                value = "—" if value is None else ("recalibrate" if value else "ok")
            text = "—" if value is None else fmt.format(value)
            self.table.setItem(r, c, QTableWidgetItem(text))
        self.table.resizeColumnsToContents()

    # ------------------------------------------------------------------ close
    def reject(self) -> None:
        self.close()  # Escape: stop and clean up as the close button does

    def closeEvent(self, event):
        self._stop.set()
        if self.screen is not None:
            self.screen.closed = True
        self.worker.close(wait=True)
        if self.bench is not None:
            self.bench.stop()
            self.bench = None
        elif self.meter is not None:
            self.meter.t.close()
        self.meter = None
        event.accept()  # not QDialog's closeEvent: it calls reject(), which closes here
        self.closed.emit()


class _Session:
    """What a job needs, made on first use in the worker thread: the meter (the PR-655
    driver on the port, or on the simulated bench's pty) and the screen's downstream."""

    def __init__(self, dialog: QtDisplayCalibration):
        self.d = dialog
        if dialog.meter is None:
            self._connect(dialog.port.text().strip())

    def _connect(self, port: str) -> None:
        from rig.drivers import photoresearch_pr655

        if port:
            self.d.meter = photoresearch_pr655.connect(port)
            return
        from rig.simulate_display import SimDisplayBench

        self.d.bench = SimDisplayBench(seed=0).start()
        self.d.screen.downstream = self.d.bench.screen
        self.d.meter = self.d.bench.connect()

    def calibrate(self, n: int, kw: dict):
        from rig.display_calibration import calibrate
        from rig.simulate_display import CHANNELS

        sim = self.d.bench is not None
        return calibrate(self.d.screen, self.d.meter, n_patches=n, wiring=self.d.screen.wiring,
                         channel_names=CHANNELS if sim else (), **kw)

    def recheck(self, cal, hours: float, kw: dict) -> dict:
        if self.d.bench is not None:
            self.d.bench.age(hours)
        return cal.recheck(self.d.screen, self.d.meter, **kw)


def _wiring() -> dict:
    """The wiring the patches follow: the dual-projector map of the bundled six-primary
    profile, which the simulated display shares."""
    from rig.simulate_display import WIRING

    return WIRING


def _save_file_name(parent, caption: str, name: str, filt: str) -> str:
    return QFileDialog.getSaveFileName(parent, caption, name, filt)[0]


class _CloseWithWindow(QObject):
    def __init__(self, window, dialog_of):
        super().__init__(window)
        self.dialog_of = dialog_of
        window.installEventFilter(self)

    def eventFilter(self, obj, event):
        if event.type() == QEvent.Close and self.dialog_of() is not None:
            self.dialog_of().close()
        return False


def install_display_calibration(window) -> None:
    """Add Display ▸ Calibrate… to ``window`` (a main window with ``show_output()`` and
    ``output_window``); the dialog is made on first use and closes with the window."""
    menu = next((a.menu() for a in window.menuBar().actions()
                 if a.menu() is not None and a.text().replace("&", "") == "Display"), None)
    menu = menu or window.menuBar().addMenu("&Display")
    holder: dict = {}

    def output_window():
        if window.output_window is None or not window.output_window.isVisible():
            window.show_output()
        return window.output_window

    def open_dialog():
        if "dialog" not in holder:  # a closed dialog has shut its worker down: a new one
            d = QtDisplayCalibration(output_window, window,
                                     notifier=getattr(window, "notifier", None))
            d.setAttribute(Qt.WA_DeleteOnClose)
            d.closed.connect(lambda: holder.pop("dialog", None))
            holder["dialog"] = d
        holder["dialog"].show()
        holder["dialog"].raise_()

    window.display_calibration_action = menu.addAction("&Calibrate…", open_dialog)
    window.display_calibration_dialog = lambda: holder.get("dialog")
    _CloseWithWindow(window, window.display_calibration_dialog)
