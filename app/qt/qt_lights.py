"""Lights dock: azimuth/elevation sliders and intensity for each directional light.

Binds to :class:`app.core.state.LightModel`; a slider release sets the model's lights (one
value), the viewport draws them as arrows. Azimuth is measured in the xy plane from +x,
elevation above it; the light travels *from* that direction towards the part.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QDoubleSpinBox, QFormLayout, QGroupBox, QSlider, QVBoxLayout, QWidget


def light_angles(vector) -> tuple[float, float]:
    """(azimuth, elevation) in degrees of where a light travelling along ``vector`` comes from."""
    d = -np.asarray(vector, float) / np.linalg.norm(vector)
    return float(np.degrees(np.arctan2(d[1], d[0]))), float(np.degrees(np.arcsin(np.clip(d[2], -1, 1))))


def light_vector(azimuth_deg: float, elevation_deg: float) -> tuple[float, float, float]:
    """The travel direction of a light coming from (azimuth, elevation)."""
    a, e = np.radians(azimuth_deg), np.radians(elevation_deg)
    return tuple(float(-x) for x in (np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)))


class QtLights(QWidget):
    """One group box per light: azimuth, elevation, intensity."""

    def __init__(self, model, parent=None):
        super().__init__(parent)
        self.model = model
        self._box = QVBoxLayout(self)
        self._rows: list[tuple[QSlider, QSlider, QDoubleSpinBox]] = []
        self._groups: list[QGroupBox] = []
        self._built_for: tuple = ()
        model.events.sources.connect(self._on_sources)
        self._build()

    def light_count(self) -> int:
        """How many lights the dock shows controls for."""
        return len(self._rows)

    def controls(self, i: int) -> tuple[QSlider, QSlider, QDoubleSpinBox]:
        """The azimuth and elevation sliders and the intensity box of light ``i``."""
        return self._rows[i]

    def _on_sources(self, *_):
        """Rebuild the rows when lights come or go (a booth), else only update them."""
        if self._shape() != self._built_for:
            self._clear()
            self._build()
        else:
            self._sync()

    def _shape(self) -> tuple:
        return tuple((light.kind, light.group) for light in self.model.sources)

    def _clear(self):
        while self._box.count():
            item = self._box.takeAt(0)
            if item.widget() is not None:
                item.widget().deleteLater()
        self._rows, self._groups = [], []

    def _build(self):
        self._built_for = self._shape()
        for i, light in enumerate(self.model.sources):
            group = QGroupBox(f"Light {i + 1} ({light.kind}, group {light.group})")
            form = QFormLayout(group)
            az, el = QSlider(Qt.Horizontal, group), QSlider(Qt.Horizontal, group)  # owned by the box
            az.setRange(-180, 180)
            el.setRange(-89, 89)
            # area lights: radiance; directional and point lights: intensity at 1 m
            intensity = QDoubleSpinBox(minimum=0.0, maximum=1e4, singleStep=0.1, decimals=3)
            if light.kind == "directional":
                form.addRow("Azimuth", az)
                form.addRow("Elevation", el)
            else:
                az.hide()
                el.hide()
            form.addRow("Radiance" if light.kind in ("rect", "sphere") else "Intensity", intensity)
            for slider in (az, el):
                slider.sliderReleased.connect(lambda i=i: self._commit(i))
                slider.valueChanged.connect(lambda _v, i=i, s=slider: None if s.isSliderDown()
                                            else self._commit(i))
            intensity.valueChanged.connect(lambda _v, i=i: self._commit(i))
            self._rows.append((az, el, intensity))
            self._groups.append(group)
            self._box.addWidget(group)
        self._box.addStretch(1)
        self._sync()

    def _commit(self, i: int) -> None:
        az, el, intensity = self._rows[i]
        lights = list(self.model.sources)
        new = replace(lights[i], intensity=float(intensity.value()))
        if new.kind == "directional":
            new = replace(new, vector=light_vector(az.value(), el.value()))
        lights[i] = new
        self.model.sources = tuple(lights)

    def set_direction(self, i: int, azimuth: float, elevation: float) -> None:
        """What moving light i's sliders does (tests, scripting)."""
        az, el, _ = self._rows[i]
        az.blockSignals(True)
        az.setValue(int(round(azimuth)))
        az.blockSignals(False)
        el.setValue(int(round(elevation)))

    def _sync(self, *_):
        for (az, el, intensity), light in zip(self._rows, self.model.sources, strict=False):
            for w in (az, el, intensity):
                w.blockSignals(True)
            if light.kind == "directional":
                a, e = light_angles(light.vector)
                az.setValue(int(round(a)))
                el.setValue(int(round(e)))
            intensity.setValue(light.intensity)
            for w in (az, el, intensity):
                w.blockSignals(False)

    def disconnect_model(self):
        self.model.events.sources.disconnect(self._on_sources)
