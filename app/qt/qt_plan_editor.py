"""Plan editor: angular step, θ range, bands, isotropy / reciprocity, HDR bracketing,
white-reference interval, and the planner's estimated duration.

Binds to :class:`app.core.rig_state.PlanModel`: each field sets one model value; the tab
recomputes the plan off the GUI thread when the model changes and writes the answer to
``model.estimate``, which this widget shows.
"""

from __future__ import annotations

from PySide6.QtCore import QSignalBlocker
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QLabel,
    QLineEdit,
    QSpinBox,
    QWidget,
)

from app.qt.narrow import narrow_combo

#: PlanModel field -> (label, widget factory)
_NUMBERS = {
    "step_deg": ("Step", lambda: QDoubleSpinBox(decimals=1, minimum=1.0, maximum=90.0,
                                                suffix=" °")),
    "theta_min_deg": ("θ min", lambda: QDoubleSpinBox(decimals=1, minimum=0.0, maximum=89.0,
                                                      suffix=" °")),
    "theta_max_deg": ("θ max", lambda: QDoubleSpinBox(decimals=1, minimum=0.0, maximum=89.0,
                                                      suffix=" °")),
    "hdr_start_s": ("HDR first exposure", lambda: QDoubleSpinBox(decimals=4, minimum=1e-4,
                                                                maximum=8.0, suffix=" s")),
    "hdr_factor": ("HDR exposure ratio", lambda: QDoubleSpinBox(decimals=1, minimum=1.5,
                                                                maximum=16.0)),
    "hdr_max_frames": ("HDR max frames / band", lambda: QSpinBox(minimum=1, maximum=16)),
    "white_every": ("White reference every", lambda: QSpinBox(minimum=1, maximum=10000,
                                                              suffix=" poses")),
}
#: what each number of the plan means
_TIPS = {"step_deg": "Angular step of the measurement grid",
         "theta_min_deg": "Smallest zenith angle of light and view",
         "theta_max_deg": "Largest zenith angle of light and view",
         "hdr_start_s": "Exposure of the first frame of each HDR bracket",
         "hdr_factor": "Each further HDR frame is exposed this many times longer",
         "hdr_max_frames": "At most this many frames per band and pose",
         "white_every": "Measure the white reference again after this many poses"}
_CHECKS = {"isotropic": "Isotropic sample (3-D grid)", "reciprocal": "Use reciprocity"}
#: mirror symmetries of anisotropic samples (rig.symmetry.SYMMETRIES), with what they mean
SYMMETRY_LABELS = {"none": "none (measure every azimuth)",
                   "mirror_u": "mirror about the u axis",
                   "mirror_v": "mirror about the v axis",
                   "orthotropic": "orthotropic (satin, woven, brushed)"}


class QtPlanEditor(QWidget):
    """Fields of the plan; ``estimate_label`` shows the size and estimated duration."""

    def __init__(self, model, parent=None):
        super().__init__(parent)
        self.model = model
        self.fields = {name: make() for name, (_label, make) in _NUMBERS.items()}
        self.bands = QLineEdit(placeholderText="all, or filters 1,5,9 / 1-8")
        self.checks = {name: QCheckBox(label) for name, label in _CHECKS.items()}
        self.symmetry = QComboBox()
        for name, w in self.fields.items():
            w.setToolTip(_TIPS[name])
        self.bands.setToolTip("The filter-wheel bands to measure: all, a list (1,5,9) or a range "
                              "(1-8)")
        self.checks["isotropic"].setToolTip("The sample looks the same turned about its normal: "
                                            "measure a 3-D grid (far fewer poses)")
        self.checks["reciprocal"].setToolTip("Light and view may swap (Helmholtz reciprocity): "
                                             "measure each pair once")
        for key, label in SYMMETRY_LABELS.items():
            self.symmetry.addItem(label, key)
        self.symmetry.setToolTip("Measure one mirror image of each configuration plus "
                                 "verification poses; only for anisotropic samples")
        narrow_combo(self.symmetry, chars=12)
        self.estimate_label = QLabel("")
        self.estimate_label.setWordWrap(True)
        form = QFormLayout(self)
        for name, (label, _make) in _NUMBERS.items():
            form.addRow(label, self.fields[name])
            if name == "theta_max_deg":
                form.addRow("Bands", self.bands)
        for box in self.checks.values():
            form.addRow(box)
        form.addRow("Mirror symmetry", self.symmetry)
        form.addRow("Estimate", self.estimate_label)
        for name, w in self.fields.items():
            cast = int if isinstance(w, QSpinBox) else float
            w.valueChanged.connect(lambda v, n=name, c=cast: setattr(model, n, c(v)))
        self.bands.editingFinished.connect(lambda: setattr(model, "bands", self.bands.text()))
        for name, box in self.checks.items():
            box.toggled.connect(lambda on, n=name: setattr(model, n, bool(on)))
        self.symmetry.currentIndexChanged.connect(
            lambda i: setattr(model, "symmetry", self.symmetry.itemData(i)))
        model.events.connect(self._sync)
        self._sync()

    def _sync(self, *_args) -> None:
        m = self.model
        widgets = [*self.fields.values(), self.bands, *self.checks.values(), self.symmetry]
        blockers = [QSignalBlocker(w) for w in widgets]
        for name, w in self.fields.items():
            w.setValue(getattr(m, name))
        if self.bands.text() != m.bands:
            self.bands.setText(m.bands)
        for name, box in self.checks.items():
            box.setChecked(getattr(m, name))
        self.symmetry.setCurrentIndex(max(self.symmetry.findData(m.symmetry), 0))
        self.symmetry.setEnabled(self.fields["step_deg"].isEnabled() and not m.isotropic)
        del blockers
        self.estimate_label.setText(m.estimate)

    def set_editable(self, editable: bool) -> None:
        for w in (*self.fields.values(), self.bands, *self.checks.values()):
            w.setEnabled(editable)
        self.symmetry.setEnabled(editable and not self.model.isotropic)

    def disconnect_model(self) -> None:
        self.model.events.disconnect(self._sync)
