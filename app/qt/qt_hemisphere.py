"""Hemisphere coverage: the plan's viewing directions on a polar plot (radius θo, angle
φo − φi, i.e. in the light's azimuthal frame), measured ones coloured by their mean
band signal (log scale), pending ones hollow. A matplotlib polar plot rather than a VTK
view: a second OpenGL view next to the main viewport is fragile under Xvfb (NOTES.md)
and a polar chart reads the coverage just as well.

Binds to :class:`app.core.rig_state.RunModel` (``coverage``).
"""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_qtagg import FigureCanvasQTAgg
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure


def polar_points(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(azimuth φo − φi in radians, θo in degrees) of poses (P, 4)."""
    a = np.asarray(angles, float).reshape(-1, 4)
    return np.mod(a[:, 3] - a[:, 1], 2 * np.pi), np.degrees(a[:, 2])


class QtHemisphere(FigureCanvasQTAgg):
    """``n_measured`` / ``n_planned``: the points of the current coverage."""

    def __init__(self, model, parent=None, *, size=(3.4, 3.0), dpi=80):
        self.figure = Figure(figsize=size, dpi=dpi, layout=None)
        self.figure.subplots_adjust(left=0.08, right=0.86, top=0.88, bottom=0.06)
        super().__init__(self.figure)
        self.setParent(parent)
        self.model = model
        self.n_measured = self.n_planned = 0
        self._dirty = True
        model.events.coverage.connect(self._sync)
        self._sync()

    def _sync(self, *_args) -> None:
        cov = self.model.coverage
        self.n_planned = 0 if cov is None else len(cov.planned)
        self.n_measured = 0 if cov is None else len(cov.measured)
        self._dirty = True
        if self.isVisible():      # a hidden plot costs nothing (the dock starts hidden)
            self._draw()

    def showEvent(self, event):
        super().showEvent(event)
        if self._dirty:
            self._draw()

    def _draw(self) -> None:
        cov = self.model.coverage
        self._dirty = False
        self.figure.clear()
        ax = self.figure.add_subplot(projection="polar")
        ax.set_rlim(0, 90)
        ax.set_rticks([30, 60, 90])
        ax.tick_params(labelsize=7)
        ax.set_title("viewing directions (θo, φo − φi)", fontsize=8)
        if cov is not None and len(cov.planned):
            phi, theta = polar_points(cov.planned)
            ax.scatter(phi, theta, s=18, facecolors="none", edgecolors="0.6", linewidths=0.6)
            if len(cov.measured):
                signal = np.maximum(cov.signal, 1e-9)
                norm = LogNorm(signal.min(), max(signal.max(), signal.min() * 1.01))
                points = ax.scatter(phi[cov.measured], theta[cov.measured], c=signal, s=22,
                                    cmap="viridis", norm=norm)
                self.figure.colorbar(points, ax=ax, shrink=0.6, pad=0.12, label="signal (DN/s)")
        self.draw_idle()

    def disconnect_model(self) -> None:
        self.model.events.coverage.disconnect(self._sync)
