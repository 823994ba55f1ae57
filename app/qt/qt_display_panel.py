"""Display dock: profile and conversion method, gamut warning, chromaticity diagram.

Binds to :class:`app.core.state.DisplayModel`; the lists come from
``spectral.display_profile_names()`` and ``spectral.DISPLAY_METHODS``. The diagram
(colour-science's CIE 1931 plot) shows every display's gamut and a sample of the
shown frame's pixels, both computed by :mod:`app.core.chromaticity`; the diagram background
is drawn once and only the overlays change with each frame. "Load profile file…" takes a
profile JSON once it has been read (``check_import``: the session's, in its worker); a bad
file leaves the previous profile.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtWidgets import QCheckBox, QComboBox, QFileDialog, QFormLayout, QVBoxLayout, QWidget

import spectral
from app.core import import_checks
from app.core.chromaticity import MONITOR_SPACES, gamut_xy, pixel_xy
from app.qt.qt_plots import QtPlot, no_pyplot_figures

LOAD_PROFILE = "Load profile file…"


class QtDisplayPanel(QWidget):
    """Profile, method and gamut-warning controls over :class:`DisplayModel`, plus the diagram."""

    def __init__(self, model, parent=None, *, pick_file=None):
        super().__init__(parent)
        self.model = model
        self.pick_file = pick_file or self._dialog
        #: check_import(kind, value, apply, rejected=): the session's (in its worker) replaces this
        self.check_import = self._check_now
        self.rejection = ""  # the default check's last refusal (the session's goes to the notifier)
        self.profile = QComboBox()
        self.profile.addItems(spectral.display_profile_names() + [LOAD_PROFILE])
        self.method = QComboBox()
        self.method.addItems(list(spectral.DISPLAY_METHODS))
        self.gamut_warning = QCheckBox("Gamut warning overlay")
        self.diagram = QtPlot(self, size=(3.4, 3.4))
        self._overlays: list = []
        self._gamuts: dict[str, np.ndarray] = {}  # profile name -> gamut polygon (read once)
        self._diagram_drawn = self._pending = False
        self._frame = self._background = None
        self.blits = 0
        form = QFormLayout()
        form.addRow("Profile", self.profile)
        form.addRow("Method", self.method)
        form.addRow("", self.gamut_warning)
        box = QVBoxLayout(self)
        box.addLayout(form)
        box.addWidget(self.diagram)
        box.addStretch(1)
        self.profile.activated.connect(lambda _i: self._profile_chosen(self.profile.currentText()))
        self.method.activated.connect(lambda _i: setattr(model, "method", self.method.currentText()))
        self.gamut_warning.toggled.connect(lambda on: setattr(model, "gamut_warning", bool(on)))
        for name in ("profile", "method", "gamut_warning"):
            getattr(model.events, name).connect(self._sync)
        self._sync()

    def _profile_chosen(self, text: str) -> None:
        if text != LOAD_PROFILE:
            self.model.profile = text
            return
        path = self.pick_file()
        if path:
            self.check_import("display profile", str(path), self._profile_loaded, rejected=self._sync)
        else:
            self._sync()

    def _profile_loaded(self, path: str) -> None:
        self.model.profile = path
        self._sync()

    def _check_now(self, kind: str, value, apply, *, rejected=None, **_context) -> None:
        refuse = lambda text: setattr(self, "rejection", text)  # noqa: E731
        if not import_checks.apply_if_valid(kind, value, apply, refuse):
            (rejected or self._sync)()

    def _dialog(self) -> str | None:
        path, _ = QFileDialog.getOpenFileName(self, "Load display profile", "", "Display profile (*.json)")
        return path or None

    def _sync(self, *_):
        for w in (self.profile, self.method, self.gamut_warning):
            w.blockSignals(True)
        if self.profile.findText(self.model.profile) < 0:  # a profile file: listed once chosen
            self.profile.insertItem(self.profile.count() - 1, self.model.profile)
        self.profile.setCurrentText(self.model.profile)
        self.method.setCurrentText(self.model.method)
        self.gamut_warning.setChecked(self.model.gamut_warning)
        for w in (self.profile, self.method, self.gamut_warning):
            w.blockSignals(False)
        self.method.setEnabled(self.model.profile.lower() not in MONITOR_SPACES)

    def _draw_background(self):
        """The CIE 1931 diagram, drawn once; overlays are blitted over a copy of it."""
        import colour.plotting

        ax = self.diagram.begin()
        with no_pyplot_figures():
            colour.plotting.plot_chromaticity_diagram_CIE1931(axes=ax, show=False, title=False,
                                                              show_diagram_colours=True)
        ax.set_xlim(-0.05, 0.8)
        ax.set_ylim(-0.05, 0.9)
        self._diagram_drawn = True
        self.diagram.mpl_connect("draw_event", self._on_full_draw)
        self.diagram.draw()

    def _on_full_draw(self, _event):
        canvas = self.diagram
        self._background = canvas.copy_from_bbox(canvas.figure.bbox)
        self._blit()

    def _blit(self):
        """Overlays over the cached diagram: milliseconds, where a full draw takes ~0.5 s."""
        canvas = self.diagram
        if self._background is None:
            return
        canvas.restore_region(self._background)
        for artist in self._overlays:
            canvas.axes.draw_artist(artist)
        canvas.blit(canvas.figure.bbox)
        self.blits += 1

    def show_frame(self, frame) -> None:
        """Gamut polygons of every profile (chosen one bold) and the frame's pixels."""
        self._frame = frame
        # drawn when shown; visibleRegion, not isVisible: a tabified dock behind another tab
        # stays "visible" (moved off-screen), and redrawing it cost the GUI thread per frame
        if not self.isVisible() or self.visibleRegion().isEmpty():
            self._pending = True
            return
        self._pending = False
        if not self._diagram_drawn:
            self._draw_background()
        for artist in self._overlays:
            artist.remove()
        ax, self._overlays = self.diagram.axes, []
        for i, name in enumerate(spectral.display_profile_names()):
            xy = self._gamut(name)
            closed = np.vstack([xy, xy[:1]])
            chosen = name == self.model.profile
            (line,) = ax.plot(*closed.T, lw=2.0 if chosen else 0.8, color=f"C{i}", label=name,
                              alpha=1.0 if chosen else 0.7, animated=True)
            self._overlays.append(line)
        xy = pixel_xy(frame.XYZ, frame.hit)
        if len(xy):
            self._overlays.append(ax.scatter(*xy.T, s=2, c="k", alpha=0.5, label="image pixels",
                                             animated=True))
        legend = ax.legend(fontsize=6, loc="upper right")
        legend.set_animated(True)
        self._overlays.append(legend)
        self._blit()

    @property
    def overlays(self) -> tuple:
        """The artists drawn over the diagram: gamut polygons, pixel sample, legend."""
        return tuple(self._overlays)

    def _gamut(self, name: str) -> np.ndarray:
        if name not in self._gamuts:
            self._gamuts[name] = gamut_xy(name)
        return self._gamuts[name]

    def showEvent(self, event):
        super().showEvent(event)
        if self._pending and self._frame is not None:
            self.show_frame(self._frame)

    def disconnect_model(self):
        for name in ("profile", "method", "gamut_warning"):
            getattr(self.model.events, name).disconnect(self._sync)
