"""Quality dock: Manual, or Auto with a target ΔE00 (``--quality auto --target-de`` in the GUI).

:class:`QtQuality` binds to :class:`app.core.state.QualityModel`: its slots set one model value
(mode, target) and it shows the model (busy bar, chosen settings, the chooser's reasons).
:class:`QualityRunner` runs :func:`app.core.quality.choose` in the render worker whenever Auto
needs a choice (switching to Auto, a new target, another part, material, illuminant or
light: a booth needs more passes than a directional light) and sets ``changes`` and
``report`` back on the GUI thread; the changes are applied generically
(:meth:`app.core.state.AppState.to_settings`), whatever knobs the chooser returns (the
passes too: the booth panel's spp box shows them).
"""

from __future__ import annotations

from PySide6.QtCore import QObject, QTimer
from PySide6.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QLabel,
    QPlainTextEdit,
    QProgressBar,
    QVBoxLayout,
    QWidget,
)

MODES = {"manual": "Manual", "auto": "Auto (target ΔE00)"}
#: a burst of model changes (a material per part, an illuminant typed in) runs one choice
RERUN_MS = 300


def choose_job(pipe, settings, target_de: float):
    """Worker job: :func:`app.core.quality.choose` for ``settings`` (the view without quality changes).

    The worker's pipeline gives the loaded scene; the choice starts from ``settings`` so that
    an earlier choice never feeds into the next one.
    """
    from app.core import quality
    from app.core.pipeline import Pipeline

    if pipe is None or str(pipe.settings.part) != str(settings.part):
        raise RuntimeError("auto quality: the view has no rendered part yet; open a part first")
    return quality.choose(Pipeline(pipe.scene, settings), target_de)


def settings_text(changes: dict) -> str:
    """The applied changes, one ``name = value`` per line (or the defaults)."""
    if not changes:
        return "default settings"
    return "\n".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                     for k, v in sorted(changes.items()))


class QtQuality(QWidget):
    """Mode combo, target ΔE spin box, busy bar, chosen settings and the chooser's report."""

    def __init__(self, model, parent=None):
        super().__init__(parent)
        self.model = model
        self.mode = QComboBox()
        for key, label in MODES.items():
            self.mode.addItem(label, key)
        self.mode.setSizeAdjustPolicy(QComboBox.AdjustToMinimumContentsLengthWithIcon)  # a narrow dock
        self.target = QDoubleSpinBox(minimum=0.1, maximum=10.0, singleStep=0.1, decimals=2)
        self.target.setKeyboardTracking(False)  # one choice per entered value, not per keystroke
        self.busy = QProgressBar()
        self.busy.setRange(0, 0)  # indeterminate: choose() reports no progress
        self.busy.setFormat("choosing settings…")
        self.settings_label = QLabel(wordWrap=True)
        self.report = QPlainTextEdit(readOnly=True)
        self.report.setLineWrapMode(QPlainTextEdit.WidgetWidth)
        form = QFormLayout()
        form.addRow("Quality", self.mode)
        form.addRow("Target ΔE00", self.target)
        box = QVBoxLayout(self)
        box.addLayout(form)
        box.addWidget(self.busy)
        box.addWidget(QLabel("Settings used:"))
        box.addWidget(self.settings_label)  # full width: the dock is narrow
        box.addWidget(self.report, 1)
        self.mode.activated.connect(lambda i: setattr(self.model, "mode", self.mode.itemData(i)))
        self.target.valueChanged.connect(lambda v: setattr(self.model, "target_de", float(v)))
        model.events.connect(self._sync)
        self._sync()

    def set_mode(self, mode: str) -> None:
        """What choosing ``mode`` in the combo does (tests, scripting)."""
        i = self.mode.findData(mode)
        self.mode.setCurrentIndex(i)
        self.mode.activated.emit(i)

    def _sync(self, *_):
        m = self.model
        for w in (self.mode, self.target):
            w.blockSignals(True)
        self.mode.setCurrentIndex(self.mode.findData(m.mode))
        self.target.setValue(m.target_de)
        for w in (self.mode, self.target):
            w.blockSignals(False)
        self.target.setEnabled(m.mode == "auto")
        self.busy.setVisible(m.busy)
        self.settings_label.setText(settings_text(m.changes))
        if self.report.toPlainText() != m.report:
            self.report.setPlainText(m.report)

    def disconnect_model(self):
        self.model.events.disconnect(self._sync)


class QualityRunner(QObject):
    """Runs the auto chooser in the render worker when Auto needs a (new) choice.

    Parameters
    ----------
    state : app.core.state.AppState; its ``quality`` model is set on the GUI thread only.
    worker : app.qt.qt_worker.QtRenderWorker (``call_async``).
    notifier : app.qt.qt_notifier.QtNotifier, shown when the choice fails.
    """

    def __init__(self, state, worker, notifier, parent=None):
        super().__init__(parent)
        self.state, self.worker, self.notifier = state, worker, notifier
        self.model = state.quality
        self._again = self._closed = False
        self._timer = QTimer(self, singleShot=True, interval=RERUN_MS)
        self._timer.timeout.connect(self.run)
        self._sources = ((self.model.events.mode, self._mode_changed),
                         (self.model.events.target_de, self._schedule),
                         (state.scene.events.part, self._schedule),
                         (state.scene.events.material, self._schedule),
                         (state.scene.events.material_map, self._schedule),
                         (state.spectral.events, self._schedule),
                         (state.lights.events, self._schedule))
        for signal, slot in self._sources:
            signal.connect(slot)

    def _mode_changed(self, mode: str) -> None:
        if mode == "auto":
            self.run()
        else:  # manual: back to the settings' defaults
            self._timer.stop()
            self.model.changes, self.model.report = {}, ""

    def _schedule(self, *_):
        if self.model.mode == "auto":
            self._timer.start()

    def run(self) -> None:
        """Choose now (after the queued renders); a request while busy runs once it is done."""
        if self.model.busy:
            self._again = True
            return
        settings, target = self.state.base_settings(), self.model.target_de
        self.model.busy = True
        self.worker.call_async(lambda pipe: choose_job(pipe, settings, target), self._chosen,
                               lambda exc: self._failed(exc, settings))

    def _chosen(self, choice) -> None:
        if self._closed:
            return
        self.model.busy = False
        again, self._again = self._again, False
        if self.model.mode != "auto":
            return  # switched to manual meanwhile
        if again:  # the view or the target changed meanwhile: this choice is stale
            self.run()
        else:
            self.model.report = f"{choice.report()}\n(chosen in {choice.seconds:.1f} s)"
            self.model.changes = dict(choice.changes)  # the next render uses them

    def _failed(self, exc, settings=None) -> None:
        if self._closed:  # the window closed under the job: nobody to tell
            return
        self.model.busy = False
        self._again = False
        if settings is not None and settings != self.state.base_settings():
            # the settings changed meanwhile (a failed render put them back): the render reports
            # the cause; a choice for the settings now replaces this one
            self._schedule()
            return
        self.model.report = f"auto quality failed: {exc}"
        self.notifier.error("Auto quality", exc)

    def close(self) -> None:
        self._closed = True
        self._timer.stop()
        for signal, slot in self._sources:
            signal.disconnect(slot)
