"""Camera view: snap or live (a low, fixed rate), exposure control, saturation overlay.

Binds to :class:`app.core.rig_state.CameraModel`; ``snap_requested`` asks the tab for a
frame (live mode asks on a timer; the tab drops a request while one is in flight), and
the picture redraws from the model's snapshot through :func:`app.core.rig_session.frame_to_rgb`.
"""

from __future__ import annotations

from PySide6.QtCore import QSignalBlocker, Qt, QTimer, Signal
from PySide6.QtGui import QImage, QPixmap
from PySide6.QtWidgets import (
    QCheckBox,
    QDoubleSpinBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSizePolicy,
    QVBoxLayout,
    QWidget,
)

from app.core.rig_session import frame_to_rgb

#: live view period (ms): a preview, not a video (the serial rig is slow anyway)
LIVE_PERIOD_MS = 500


class QtCameraView(QWidget):
    """The last frame, scaled to the widget; ``image`` is the RGB array shown (or None)."""

    snap_requested = Signal()

    def __init__(self, model, parent=None):
        super().__init__(parent)
        self.model = model
        self.image = None
        self.picture = QLabel("no frame")
        self.picture.setAlignment(Qt.AlignCenter)
        self.picture.setMinimumSize(160, 120)
        self.picture.setSizePolicy(QSizePolicy.Expanding, QSizePolicy.Expanding)
        self.exposure = QDoubleSpinBox(decimals=3, minimum=0.01, maximum=60000.0, suffix=" ms")
        self.snap_button = QPushButton("Snap")
        self.live = QCheckBox("Live")
        self.overlay = QCheckBox("Saturation overlay")
        self.exposure.setToolTip("Camera exposure time")
        self.snap_button.setToolTip("Take one picture at this exposure")
        self.live.setToolTip("Show the camera picture continuously")
        self.overlay.setToolTip("Mark saturated pixels in red")
        self.overlay.setChecked(True)
        self.stats = QLabel("")
        self.timer = QTimer(self, interval=LIVE_PERIOD_MS)
        self._layout()
        self.exposure.valueChanged.connect(lambda ms: setattr(model, "exposure_s", ms / 1000.0))
        self.snap_button.clicked.connect(self.snap_requested)
        self.live.toggled.connect(lambda on: setattr(model, "live", on))
        self.overlay.toggled.connect(lambda _on: self._draw())
        self.timer.timeout.connect(self.snap_requested)
        model.events.connect(self._sync)
        self._sync()

    def _layout(self) -> None:
        row, checks = QHBoxLayout(), QHBoxLayout()  # two rows: one was wider than the column
        for w in (QLabel("Exposure"), self.exposure, self.snap_button):
            row.addWidget(w)
        row.addStretch()
        for w in (self.live, self.overlay):
            checks.addWidget(w)
        checks.addStretch()
        box = QVBoxLayout(self)
        box.addWidget(self.picture, 1)
        box.addLayout(row)
        box.addLayout(checks)
        box.addWidget(self.stats)

    def set_enabled(self, usable: bool) -> None:
        """Controls usable only when connected and no acquisition owns the camera."""
        for w in (self.snap_button, self.live):
            w.setEnabled(usable)
        if not usable and self.model.live:
            self.model.live = False

    def _sync(self, *_args) -> None:
        m = self.model
        with QSignalBlocker(self.exposure), QSignalBlocker(self.live):
            self.exposure.setValue(m.exposure_s * 1000.0)
            self.live.setChecked(m.live)
        if m.live and not self.timer.isActive():
            self.timer.start()
            self.snap_requested.emit()
        elif not m.live:
            self.timer.stop()
        self._draw()

    def _draw(self) -> None:
        snap = self.model.snapshot
        if snap is None:
            self.image = None
            self.picture.setText("no frame")
            self.stats.setText("")
            return
        self.image = frame_to_rgb(snap.frame, snap.saturation_adu, self.overlay.isChecked())
        h, w, _ = self.image.shape
        qimage = QImage(self.image.data, w, h, 3 * w, QImage.Format_RGB888).copy()
        self.picture.setPixmap(QPixmap.fromImage(qimage).scaled(
            self.picture.size(), Qt.KeepAspectRatio, Qt.FastTransformation))
        f = snap.frame
        self.stats.setText(f"{w}×{h}, exposure {snap.meta.get('exposure_s', 0) * 1000:g} ms, "
                           f"min {int(f.min())}, mean {float(f.mean()):.1f}, max {int(f.max())}, "
                           f"{snap.n_saturated} saturated")

    def close_view(self) -> None:
        self.timer.stop()
        self.model.events.disconnect(self._sync)
