"""A small matplotlib canvas for the docks (plots only draw data they are given).

Drawing a figure costs the GUI thread tens to hundreds of milliseconds, so a plot
that is not visible (a dock behind another tab) only remembers that it is stale and
draws when it is shown.
"""

from __future__ import annotations

import contextlib

from matplotlib.backends.backend_qtagg import FigureCanvasQTAgg
from matplotlib.figure import Figure


@contextlib.contextmanager
def no_pyplot_figures():
    """Close the pyplot figures made inside the block.

    colour-science's plotting functions evaluate ``plt.gcf()`` even when given ``axes``:
    each call makes a pyplot figure, a hidden top-level Qt window that lives for the rest
    of the process (``plt.close`` only hides it: its own signal connections keep it).
    Our canvases are plain :class:`Figure` objects and never use pyplot.
    """
    import matplotlib.pyplot as plt

    before = set(plt.get_fignums())
    try:
        yield
    finally:
        for num in set(plt.get_fignums()) - before:
            window = getattr(plt.figure(num).canvas.manager, "window", None)
            plt.close(num)
            if window is not None:
                window.deleteLater()


class QtPlot(FigureCanvasQTAgg):
    """One figure with one axes; ``axes`` is cleared by :meth:`begin`, shown by :meth:`end`."""

    def __init__(self, parent=None, *, size=(3.2, 2.0), dpi=90):
        self.figure = Figure(figsize=size, dpi=dpi, layout="constrained")
        super().__init__(self.figure)
        self.setParent(parent)
        self.axes = self.figure.add_subplot()
        self.setMinimumHeight(int(size[1] * dpi * 0.8))
        self.setMinimumWidth(160)  # shrink with a narrow dock instead of scrolling sideways
        self.stale = False
        self.draws = 0

    def begin(self, title: str = ""):
        self.figure.clear()
        self.axes = self.figure.add_subplot()
        self.axes.set_title(title, fontsize=8)
        self.axes.tick_params(labelsize=7)
        return self.axes

    def end(self) -> None:
        if self.isVisible():
            self.draws += 1
            self.draw_idle()
        else:
            self.stale = True

    def showEvent(self, event):
        super().showEvent(event)
        if self.stale:
            self.stale = False
            self.draws += 1
            self.draw_idle()
