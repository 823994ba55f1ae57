"""Status bar: per-stage timings of the last frame, resolution and triangle count."""

from __future__ import annotations

from PySide6.QtWidgets import QLabel, QStatusBar

#: stages shown, in pipeline order (``Frame.timings`` keys)
STAGES = ("tessellate", "raycast", "shade", "relight", "display")


def timings_text(timings: dict) -> str:
    parts = [f"{k} {timings[k]:.0f} ms" for k in STAGES if k in timings]
    return " · ".join(parts) or "cached"


class QtStatus(QStatusBar):
    """Shows ``Frame.timings`` and ``Frame.stats`` of each frame the viewport shows."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.timings = QLabel("no render yet")
        self.size_label = QLabel("")
        self.triangles = QLabel("")
        self.addWidget(self.timings, 1)
        self.addPermanentWidget(self.size_label)
        self.addPermanentWidget(self.triangles)

    def show_frame(self, frame, latency_ms: float | None = None) -> None:
        text = timings_text(frame.timings)
        if latency_ms is not None:
            text += f"  (shown {latency_ms:.0f} ms after the change)"
        self.timings.setText(text)
        w, h = frame.size
        done, spp = frame.stats.get("passes", 1), frame.stats.get("spp", 1)
        self.size_label.setText(f"{w}×{h}" + (f" · pass {done}/{spp}" if spp > 1 else ""))
        self.triangles.setText(f"{frame.stats.get('triangles', 0):,} triangles")

    def show_busy(self, text: str) -> None:
        self.timings.setText(text)
