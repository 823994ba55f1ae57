"""Spectral dock: illuminant (list, CCT slider, SPD file), estimation of G, and its plots.

Binds to :class:`app.core.state.SpectralModel`. "Applies to" picks the light group the
illuminant is for: every group (``illuminant``, clearing per-group choices) or one group
(``group_illuminants[group]``: a booth tube, an environment component); the groups are
those of the lights model. The lists come from the registries
(``spectral.illuminant_names()``, ``spectral.prior_names()``, ``spectral.ESTIMATORS``).
The plots (SPD, heat map of G, band sensitivities H) and the training error show the
data the session computes in the worker (:func:`app.qt.qt_session.spectral_info`).
"""

from __future__ import annotations

from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QFileDialog,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSlider,
    QVBoxLayout,
    QWidget,
)

import spectral
from app.core import import_checks
from app.core.illuminant_families import DAYLIGHT, family_of, nominal_cct
from app.qt.forms import form_rows
from app.qt.narrow import narrow_combo
from app.qt.qt_illuminant_chooser import QtIlluminantChooser
from app.qt.qt_plots import QtPlot
from spectral.core.specs import ILLUMINANT_FORMULAS, MARKOV_RHO, IlluminantSpec, NoiseSpec, PriorSpec

NOISE_CHOICES = ("camera", "1e-5", "1e-4", "1e-3", "1e-2")
#: while the CCT slider is dragged, relight at most this often (ms): live, and the worker keeps up
CCT_THROTTLE_MS = 80


def formula_of(spec: str):
    """The :class:`spectral.core.specs.Formula` a CCT slider drives for ``spec``, or None."""
    try:
        return IlluminantSpec(spec).formula
    except ValueError:
        return None


def cct_formula(spec: str):
    """The formula the CCT slider sets for ``spec``: its own, CIE daylight for the daylight
    family, else a blackbody (the slider works whatever the illuminant is)."""
    return formula_of(spec) or ILLUMINANT_FORMULAS["d" if family_of(spec) == DAYLIGHT else "blackbody"]


def markov_rho(spec: str) -> float | None:
    try:
        return PriorSpec(spec).rho
    except ValueError:
        return None


class QtSpectralPanel(QWidget):
    """Illuminant and G controls over :class:`SpectralModel`, plus the plots."""

    def __init__(self, model, parent=None, *, pick_file=None, lights=None):
        super().__init__(parent)
        self.model, self.lights = model, lights
        self.pick_file = pick_file or self._dialog
        #: check_import(kind, value, apply, **options): the session's (in its worker) replaces this
        self.check_import = self._check_now
        self.group = QComboBox()
        self.group.setToolTip("The light group the illuminant is for (every group, or one booth "
                              "tube / environment component): a relight either way")
        self.illuminant = QtIlluminantChooser()
        self.cct = QSlider(Qt.Horizontal)
        self.cct.setToolTip("Correlated colour temperature: dragging relights live with a blackbody "
                            "(or, for a daylight illuminant, CIE daylight) at this temperature")
        self.cct_label = QLabel()
        self.cct_label.setAlignment(Qt.AlignRight | Qt.AlignVCenter)
        self.cct_label.setMinimumWidth(self.cct_label.fontMetrics().horizontalAdvance("25000 K") + 6)
        self._cct_timer = QTimer(self, singleShot=True, interval=CCT_THROTTLE_MS)
        self.import_button = QPushButton("Import SPD…")
        self.import_button.setToolTip("Use a measured lamp spectrum from a file (CSV, TXT, JSON, "
                                      "SPDX: wavelength in nm, relative power)")
        self.prior = QComboBox()
        self.prior.addItems(spectral.prior_names())
        self.rho = QDoubleSpinBox(decimals=3, minimum=MARKOV_RHO.low, maximum=MARKOV_RHO.high - 1e-3,
                                  singleStep=MARKOV_RHO.step, value=MARKOV_RHO.default)
        self.estimator = QComboBox()
        self.prior.setToolTip("The reflectance set whose statistics the estimation of spectra "
                              "from the camera bands assumes")
        self.rho.setToolTip("Markov prior: correlation of neighbouring wavelengths (closer to 1: "
                            "smoother spectra)")
        self.estimator.setToolTip("The method that turns band signals into spectra")
        self.estimator.addItems(list(spectral.ESTIMATORS))
        self.noise = QComboBox(editable=True)
        self.noise.addItems(NOISE_CHOICES)
        self.noise.setToolTip("Signal noise the estimation allows for: the camera's model, a "
                              "variance, or snr:<dB>")
        self.error_label = QLabel("training error: –")
        self.error_label.setWordWrap(True)  # a long figure line must not widen the dock
        self.booth_label = QLabel("")
        self.booth_label.setToolTip("Mean / max ΔE00 of this estimator and prior under each booth "
                                    "illuminant: training spectra, then validation spectra")
        self.spd_plot, self.G_plot, self.H_plot = QtPlot(self), QtPlot(self), QtPlot(self)
        self._G_key = None
        for combo in (self.group, self.illuminant, self.prior, self.estimator, self.noise):
            narrow_combo(combo)
        self._layout()
        self._connect()
        self._sync()

    def _layout(self):
        cct = QHBoxLayout()
        cct.addWidget(self.cct, 1)
        cct.addWidget(self.cct_label)
        form = form_rows((("Applies to", self.group), ("Illuminant", self.illuminant), ("CCT", cct),
                          ("", self.import_button), ("Prior", self.prior), ("Markov ρ", self.rho),
                          ("Estimator", self.estimator), ("Noise", self.noise)))
        box = QVBoxLayout(self)
        box.addLayout(form)
        box.addWidget(self.spd_plot)
        box.addWidget(self.error_label)
        box.addWidget(self.booth_label)
        box.addWidget(self.G_plot)
        box.addWidget(self.H_plot)
        box.addStretch(1)

    def _connect(self):
        m = self.model
        self.illuminant.chosen.connect(self._set_illuminant)
        self.group.activated.connect(lambda _i: self._sync())
        self.cct.sliderReleased.connect(self._cct_released)
        self._cct_timer.timeout.connect(self._cct_set)
        self.cct.valueChanged.connect(self._cct_moved)
        self.import_button.clicked.connect(self._import)
        self.prior.activated.connect(lambda _i: self._set("prior", self._prior_text()))
        self.rho.valueChanged.connect(self._rho_changed)
        self.estimator.activated.connect(lambda _i: self._set("estimator", self.estimator.currentText()))
        self.noise.activated.connect(lambda _i: self._set_noise(self.noise.currentText()))
        for name in ("illuminant", "group_illuminants", "prior", "estimator", "noise"):
            getattr(m.events, name).connect(self._sync)
        if self.lights is not None:
            self.lights.events.sources.connect(self._sync)

    # ------------------------------------------------------------------ groups
    def group_names(self) -> list[str]:
        """The light groups of the lights model, in order (an environment's components each)."""
        if self.lights is None:
            return []
        return list(dict.fromkeys(g for spec in self.lights.sources for g in spec.groups))

    def selected_group(self) -> str | None:
        """The group the illuminant applies to (None: every group)."""
        return self.group.currentData()

    def select_group(self, group: str | None) -> None:
        """What choosing in "Applies to" does (tests, the Lights panel)."""
        i = self.group.findData(group)
        self.group.setCurrentIndex(max(i, 0))
        self._sync()

    def _shown_illuminant(self) -> str:
        group, m = self.selected_group(), self.model
        return m.group_illuminants.get(group, m.illuminant) if group else m.illuminant

    def _set_illuminant(self, spec: str) -> None:
        group = self.selected_group()
        if group is None:
            self.model.group_illuminants = {}
            self._set("illuminant", spec)
        else:
            self.model.group_illuminants = {**self.model.group_illuminants, group: spec}

    # ------------------------------------------------------------------ widget -> model
    def _set(self, name: str, value) -> None:
        setattr(self.model, name, value)

    def _set_noise(self, text: str) -> None:
        """A noise the schema accepts goes to the model; anything else is refused, shown, and undone."""
        try:
            spec = NoiseSpec.parse(text)
        except ValueError as exc:
            self.error_label.setText(f"noise: {exc}")
            self._sync()
            return
        self._set("noise", spec.to_json())

    def _prior_text(self) -> str:
        text = self.prior.currentText()
        return str(PriorSpec.markov(self.rho.value())) if markov_rho(text) is not None else text

    def _rho_changed(self, _value):
        if markov_rho(self.prior.currentText()) is not None:
            self._set("prior", self._prior_text())

    def _cct_moved(self, value):
        self.cct_label.setText(f"{value} K")
        if not self.cct.isSliderDown():
            self._cct_set()
        elif not self._cct_timer.isActive():  # throttled, not debounced: it relights while dragged
            self._cct_timer.start()

    def _cct_released(self):
        self._cct_timer.stop()
        self._cct_set()

    def _cct_set(self):
        spec = f"{cct_formula(self._shown_illuminant()).prefix}{self.cct.value()}"
        if spec != self._shown_illuminant():
            self._set_illuminant(spec)

    def _import(self):
        """An SPD file becomes the illuminant only once read; a bad one leaves the previous."""
        path = self.pick_file()
        if path:
            self.check_import("illuminant", str(path), self._set_illuminant)

    def _check_now(self, kind: str, value, apply, **_context) -> None:
        import_checks.apply_if_valid(kind, value, apply, self.error_label.setText)

    def _dialog(self) -> str | None:
        path, _ = QFileDialog.getOpenFileName(self, "Import illuminant SPD", "",
                                              "SPD (*.csv *.txt *.json *.spdx)")
        return path or None

    # ------------------------------------------------------------------ model -> widget
    def _sync(self, *_):
        m = self.model
        widgets = (self.group, self.illuminant, self.cct, self.prior, self.rho, self.estimator, self.noise)
        for w in widgets:
            w.blockSignals(True)
        self._sync_groups()
        shown = self._shown_illuminant()
        self.illuminant.show_spec(shown)
        lo, hi = cct_formula(shown).slider_k
        self.cct.setRange(int(lo), int(hi))
        kelvin = nominal_cct(shown)
        if kelvin is not None:
            self.cct.setValue(int(round(kelvin)))
        self.cct_label.setText(f"{self.cct.value()} K")
        rho = markov_rho(m.prior)
        self.prior.setCurrentText(str(PriorSpec.markov(MARKOV_RHO.default)) if rho is not None else m.prior)
        self.rho.setEnabled(rho is not None)
        if rho is not None:
            self.rho.setValue(rho)
        self.estimator.setCurrentText(m.estimator)
        self.noise.setCurrentText(str(m.noise))
        for w in widgets:
            w.blockSignals(False)

    def _sync_groups(self) -> None:
        """Refill "Applies to" when the groups change, keeping the selection if it still exists."""
        names = self.group_names()
        if [self.group.itemData(i) for i in range(1, self.group.count())] == names and self.group.count():
            return
        keep = self.selected_group() if self.group.count() else None
        self.group.clear()
        self.group.addItem("All light groups", None)
        for name in names:
            self.group.addItem(name, name)
        self.group.setCurrentIndex(max(self.group.findData(keep), 0) if keep in names else 0)

    def show_info(self, info: dict) -> None:
        """Plot the SPD, G and H the worker computed; show the training error."""
        wl = info["wavelengths"]
        ax = self.spd_plot.begin(f"Illuminant {info['illuminant']}")
        ax.plot(wl, info["spd"], color="k", lw=1)
        ax.set_xlabel("nm", fontsize=7)
        self.spd_plot.end()
        e = info["training_error"]
        self.error_label.setText(f"training error on {info['training_set']}: mean ΔE00 "
                                 f"{e['mean_dE00']:.2f}, max {e['max_dE00']:.2f}, rms {e['rms']:.4f}")
        self.booth_label.setText(booth_text(info.get("booth_errors", [])))
        key = (info["estimator"], info["prior"], info["G"].tobytes(), info["H"].tobytes())
        if key != self._G_key:  # an illuminant change leaves G and H as they are
            self._G_key = key
            self._plot_G_H(info, wl)

    def _plot_G_H(self, info: dict, wl) -> None:
        ax = self.G_plot.begin(f"G ({info['estimator']}, prior {info['prior']})")
        G = info["G"]
        ax.imshow(G, aspect="auto", cmap="RdBu_r", extent=(0.5, G.shape[1] + 0.5, wl[-1], wl[0]),
                  vmin=-abs(G).max(), vmax=abs(G).max())
        ax.set_xlabel("band", fontsize=7)
        ax.set_ylabel("nm", fontsize=7)
        self.G_plot.end()
        ax = self.H_plot.begin("Band sensitivities H")
        for row in info["H"]:
            ax.plot(wl, row, lw=0.8)
        self.H_plot.end()

    def disconnect_model(self):
        for name in ("illuminant", "group_illuminants", "prior", "estimator", "noise"):
            getattr(self.model.events, name).disconnect(self._sync)
        if self.lights is not None:
            self.lights.events.sources.disconnect(self._sync)


def booth_text(rows) -> str:
    """One line per booth illuminant: training and validation mean / max ΔE00."""
    return "\n".join(f"{r['illuminant']:<7} train {r['train_mean']:.2f}/{r['train_max']:.2f}  "
                     f"validation {r['val_mean']:.2f}/{r['val_max']:.2f}" for r in rows)
