"""Booth controls: a viewing-booth preset, its tubes (light groups) on or off, samples per pixel
and how area and environment lights are sampled.

Choosing a booth asks the session to light the part with it (:func:`app.core.booths.apply_booth`);
a tube's check box sets one value of :class:`app.core.state.LightModel` (``group_scale``):
a relight, no ray casting. The samples-per-pixel box sets ``RenderQualityModel.spp``; while
auto quality has chosen the passes (``QualityModel.changes["spp"]``) it shows that count,
disabled (the Quality dock says why; Manual gives the box back). The sampling combo (filled
from :data:`app.core.settings_fields.LIGHT_SAMPLING`) sets its ``sampling``. An environment's
groups have no tube boxes: the environment box scales them (:mod:`app.qt.qt_environment`).
"""

from __future__ import annotations

from PySide6.QtWidgets import QCheckBox, QComboBox, QFormLayout, QGridLayout, QSpinBox, QWidget

from app.core.booths import BOOTHS, booth_names
from app.core.settings import knob_doc
from app.core.settings_fields import LIGHT_SAMPLING, MAX_SPP
from app.qt.signals import signals_blocked

NO_BOOTH = "(none)"
#: the spin box's largest value: every pass ray-casts, so the GUI stops well below MAX_SPP
GUI_MAX_SPP = min(256, MAX_SPP)
SPP_TIP = "Samples per pixel: passes with pixel jitter and area-light samples"
AUTO_SPP_TIP = "Samples per pixel chosen by auto quality (Quality dock); Manual sets them here"


class QtBooth(QWidget):
    """Booth preset combo, one check box per light group, the spp box, the sampling combo and
    the terminator box (``RenderQualityModel.terminator``: shadow rays the flat triangles block
    retried from the smooth surface, cad.terminator).

    ``auto_model``: the :class:`app.core.state.QualityModel` whose chosen ``spp`` the box
    shows instead of ``quality_model``'s while there is one.
    """

    def __init__(self, lights_model, quality_model, on_booth, auto_model=None, parent=None):
        super().__init__(parent)
        self.lights, self.quality, self.on_booth = lights_model, quality_model, on_booth
        self.auto = auto_model
        self.booth = QComboBox()
        self.booth.addItems([NO_BOOTH, *booth_names()])
        for i, name in enumerate(booth_names(), start=1):
            self.booth.setItemData(i, BOOTHS[name].description, 3)  # Qt.ToolTipRole
        self.booth.setToolTip("Light the part in a viewing booth (overhead diffuser, floor)")
        self.spp = QSpinBox(minimum=1, maximum=GUI_MAX_SPP)
        self.spp.setToolTip(SPP_TIP)
        self.sampling = QComboBox()
        for i, (name, text) in enumerate(LIGHT_SAMPLING.items()):
            self.sampling.addItem(name)
            self.sampling.setItemData(i, f"{name}: {text}", 3)  # Qt.ToolTipRole
        self.sampling.setToolTip(knob_doc("quality", "sampling").capitalize())
        self.terminator = QCheckBox("Smooth")
        self.terminator.setToolTip(knob_doc("quality", "terminator").capitalize())
        self.tubes = QGridLayout()  # two tubes per row: the dock stays narrow
        self.checks: dict[str, QCheckBox] = {}
        form = QFormLayout(self)
        form.addRow("Booth", self.booth)
        form.addRow("Tubes", self.tubes)
        form.addRow("Samples/px", self.spp)
        form.addRow("Sampling", self.sampling)
        form.addRow("Terminator", self.terminator)
        self.booth.activated.connect(lambda _i: self.on_booth(self._chosen()))
        self.booth.setSizeAdjustPolicy(QComboBox.AdjustToMinimumContentsLengthWithIcon)
        self.spp.valueChanged.connect(lambda v: setattr(self.quality, "spp", int(v)))
        self.sampling.activated.connect(
            lambda i: setattr(self.quality, "sampling", self.sampling.itemText(i)))
        self.terminator.toggled.connect(lambda on: setattr(self.quality, "terminator", bool(on)))
        lights_model.events.sources.connect(self._rebuild)
        lights_model.events.group_scale.connect(self._sync)
        quality_model.events.spp.connect(self._sync)
        quality_model.events.sampling.connect(self._sync)
        quality_model.events.terminator.connect(self._sync)
        if auto_model is not None:
            auto_model.events.changes.connect(self._sync)
        self._rebuild()

    def choose(self, name: str | None) -> None:
        """What picking a booth in the combo does (None: no booth)."""
        self.booth.setCurrentText(name or NO_BOOTH)
        self.on_booth(self._chosen())

    def _chosen(self) -> str | None:
        text = self.booth.currentText()
        return None if text == NO_BOOTH else text

    def groups(self) -> list[str]:
        """The light groups of the lights other than environments (the tubes)."""
        return list(dict.fromkeys(g for spec in self.lights.sources if spec.kind != "environment"
                                  for g in spec.groups))

    def set_sampling(self, name: str) -> None:
        """What choosing ``name`` in the sampling combo does (tests, scripting)."""
        self.sampling.setCurrentText(name)
        self.sampling.activated.emit(self.sampling.currentIndex())

    def _rebuild(self, *_) -> None:
        for check in self.checks.values():
            self.tubes.removeWidget(check)
            check.deleteLater()
        self.checks = {}
        groups = self.groups()
        for k, group in enumerate(groups if len(groups) > 1 else []):
            check = QCheckBox(group)
            check.setToolTip(f"Switch the {group} tubes on or off (a relight)")
            check.toggled.connect(lambda on, g=group: self.set_group(g, on))
            self.tubes.addWidget(check, k // 2, k % 2)
            self.checks[group] = check
        self._sync()

    def set_group(self, group: str, on: bool) -> None:
        """What ticking a tube's box does: one model value."""
        self.lights.group_scale = {**self.lights.group_scale, group: 1.0 if on else 0.0}

    def _sync(self, *_) -> None:
        chosen = self.chosen_spp()
        with signals_blocked(self.spp, self.sampling, self.terminator, *self.checks.values()):
            self.terminator.setChecked(bool(self.quality.terminator))
            for group, check in self.checks.items():
                check.setChecked(self.lights.group_scale.get(group, 1.0) > 0)
            self.spp.setValue(min(int(chosen or self.quality.spp), GUI_MAX_SPP))
            self.sampling.setCurrentText(self.quality.sampling)
        self.spp.setEnabled(chosen is None)
        self.spp.setToolTip(SPP_TIP if chosen is None else AUTO_SPP_TIP)

    def chosen_spp(self) -> int | None:
        """The passes auto quality chose (None: the box's own value renders)."""
        return None if self.auto is None else self.auto.changes.get("spp")

    def disconnect_model(self) -> None:
        self.lights.events.sources.disconnect(self._rebuild)
        self.lights.events.group_scale.disconnect(self._sync)
        self.quality.events.spp.disconnect(self._sync)
        self.quality.events.sampling.disconnect(self._sync)
        self.quality.events.terminator.disconnect(self._sync)
        if self.auto is not None:
            self.auto.events.changes.disconnect(self._sync)
