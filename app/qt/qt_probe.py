"""Pixel probe dock: click a pixel of the viewport, see what the pipeline knows about it.

Binds to :class:`app.core.state.ProbeModel` (the session fills it with
:meth:`app.core.pipeline.Pipeline.probe`): part, material, local angles per light, band
signals c, the estimated spectral radiance v = W G c as a plot, XYZ and Lab.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtWidgets import QLabel, QVBoxLayout, QWidget

from app.qt.qt_plots import QtPlot


def probe_text(r: dict) -> str:
    if not r.get("hit"):
        return f"pixel ({r['x']}, {r['y']}): background"
    ti = ", ".join(f"{v:.1f}°" for v in np.atleast_1d(r["theta_i_deg"]))
    pi = ", ".join(f"{v:.1f}°" for v in np.atleast_1d(r["phi_i_deg"]))
    X, Y, Z = r["XYZ"]
    L, a, b = r["Lab"]
    return (f"pixel ({r['x']}, {r['y']}) · part <b>{r['part']}</b> · {r['material']}<br>"
            f"θi {ti}  φi {pi}  θo {r['theta_o_deg']:.1f}°  φo {r['phi_o_deg']:.1f}°<br>"
            f"XYZ {X:.2f} {Y:.2f} {Z:.2f} · Lab {L:.1f} {a:.1f} {b:.1f}")


class QtProbe(QWidget):
    """Text summary, band-signal bar plot and spectrum plot of the probed pixel."""

    def __init__(self, model, parent=None):
        super().__init__(parent)
        self.model = model
        self.label = QLabel("Click a pixel of the viewport to probe it.")
        self.label.setWordWrap(True)
        self.bands_plot = QtPlot(self, size=(3.2, 1.6))
        self.spectrum_plot = QtPlot(self, size=(3.2, 2.0))
        box = QVBoxLayout(self)
        box.addWidget(self.label)
        box.addWidget(self.bands_plot)
        box.addWidget(self.spectrum_plot)
        box.addStretch(1)
        model.events.result.connect(self._sync)

    def _sync(self, *_):
        r = self.model.result
        if r is None:
            return
        self.label.setText(probe_text(r))
        if not r.get("hit"):
            return
        ax = self.bands_plot.begin("Band signals c")
        for i, (group, c) in enumerate(r["bands"].items()):
            ax.bar(np.arange(len(c)) + 1 + 0.35 * i, c, width=0.35, label=group)
        ax.set_xlabel("band", fontsize=7)
        self.bands_plot.end()
        ax = self.spectrum_plot.begin("Estimated spectral radiance v = W G c")
        ax.plot(r["wavelengths"], r["spectrum"], color="C3", lw=1.2)
        ax.set_xlabel("nm", fontsize=7)
        self.spectrum_plot.end()

    def spectrum(self) -> np.ndarray | None:
        """The plotted spectrum (what the user sees), or None."""
        r = self.model.result
        if r is None or not r.get("hit"):
            return None
        return np.asarray(self.spectrum_plot.axes.lines[0].get_ydata())

    def disconnect_model(self):
        self.model.events.result.disconnect(self._sync)
