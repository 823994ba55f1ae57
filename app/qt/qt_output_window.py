"""Output window: the shown frame full-screen on a chosen screen (projector or monitor).

Sources: the sRGB soft proof, or one of the two RGB outputs a dual-projector set-up
drives with the six-primary signals (``spectral.display.output.split_dual_rgb``). The
signals are shown 8-bit here; the 16-bit files come from File ▸ Export. A display
calibration (Display ▸ Calibrate…) puts uniform patches here instead of the frame
(:meth:`QtOutputWindow.show_patch`).
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt
from PySide6.QtGui import QGuiApplication, QImage, QPixmap
from PySide6.QtWidgets import QComboBox, QHBoxLayout, QLabel, QPushButton, QVBoxLayout, QWidget

SOURCES = ("sRGB image", "Projector A (signals)", "Projector B (signals)")


def output_image(frame, profile, source: str) -> np.ndarray:
    """(H, W, 3) uint8 of what the output shows for ``source``."""
    if source == SOURCES[0] or frame.signals is None or isinstance(profile, str):
        return frame.srgb
    from spectral.display.output import split_dual_rgb

    a, b = split_dual_rgb(frame.signals, profile)
    rgb = a if source == SOURCES[1] else b
    return np.round(np.clip(rgb, 0, 1) * 255).astype(np.uint8)


def to_qimage(rgb8: np.ndarray) -> QImage:
    rgb8 = np.ascontiguousarray(rgb8)
    h, w = rgb8.shape[:2]
    return QImage(rgb8.data, w, h, 3 * w, QImage.Format_RGB888).copy()


class QtOutputWindow(QWidget):
    """A top-level window: source and screen choice, full-screen toggle, the image."""

    def __init__(self, parent=None):
        super().__init__(parent, Qt.Window)
        self.setWindowTitle("SpectraCAD output")
        self.source = QComboBox()
        self.source.addItems(SOURCES)
        self.screen_choice = QComboBox()
        self.screen_choice.addItems([s.name() for s in QGuiApplication.screens()])
        self.full = QPushButton("Full screen")
        self.image = QLabel(alignment=Qt.AlignCenter)
        self.image.setStyleSheet("background: black")
        bar = QHBoxLayout()
        self._bar = (QLabel("Show"), self.source, QLabel("on"), self.screen_choice, self.full)
        for w in self._bar:
            bar.addWidget(w)
        box = QVBoxLayout(self)
        box.addLayout(bar)
        box.addWidget(self.image, 1)
        self.full.clicked.connect(self.toggle_full_screen)
        self.source.currentTextChanged.connect(lambda _t: self._redraw())
        self._frame = self._profile = self._patch = None
        self.resize(640, 480)

    def show_frame(self, frame, profile) -> None:
        self._frame, self._profile = frame, profile
        self._redraw()

    def show_patch(self, rgb8) -> None:
        """Fill the window with one uniform colour (3,) uint8, the controls hidden, until
        ``show_patch(None)`` brings the frame back; painted before this returns."""
        self._patch = None if rgb8 is None else np.asarray(rgb8, np.uint8).reshape(3)
        for w in self._bar:
            w.setVisible(self._patch is None)
        self._redraw()
        self.image.repaint()

    def _redraw(self):
        if self._patch is not None:
            # the label's background, not a pixmap: a pixmap's size would push the window's
            self.shown = np.broadcast_to(self._patch, (1, 1, 3))
            self.image.clear()
            self.image.setStyleSheet("background: rgb({}, {}, {})".format(*self._patch.tolist()))
            return
        self.image.setStyleSheet("background: black")
        if self._frame is None:
            return
        self.shown = output_image(self._frame, self._profile, self.source.currentText())
        self.image.setPixmap(QPixmap.fromImage(to_qimage(self.shown)))

    def toggle_full_screen(self):
        if self.isFullScreen():
            self.showNormal()
            return
        screens = QGuiApplication.screens()
        screen = screens[min(self.screen_choice.currentIndex(), len(screens) - 1)]
        self.setScreen(screen)
        # the screen's whole geometry first: a bare X server (a projector PC without a window
        # manager, Xvfb) ignores the full-screen request and would leave the window as it was
        self.setGeometry(screen.geometry())
        self.showFullScreen()
