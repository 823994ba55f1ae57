"""The result of one render: images, buffers and per-stage timings."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class Frame:
    """One rendered view.

    Attributes
    ----------
    srgb : (H, W, 3) uint8, what the user's monitor shows (the soft proof of the
        chosen display profile).
    XYZ : (H, W, 3) float32, 0–100 scale (a white diffuser facing a unit light: Y = 100).
    bands : dict group -> (H, W, N) float32 camera-signal images, one per light group.
    hit : (H, W) bool, pixels that show a part.
    signals : (H, W, P) float32 display drive signals in [0, 1] (P = 3 or 6), or None.
    gamut_mask : (H, W) bool, pixels the display could not reproduce, or None.
    timings : dict stage -> ms for this render (stages not re-run are absent).
    stats : triangle count, resolution, cache use.

    The relit images (``XYZ``, and ``srgb``/``gamut_mask`` of a monitor display) are
    read-only views of buffers the kernels reuse once no frame refers to them any more
    (:mod:`spectral.pixel_buffers`): keep the frame, or ``.copy()`` an array to edit it.
    """

    srgb: np.ndarray
    XYZ: np.ndarray
    bands: dict
    hit: np.ndarray
    signals: np.ndarray | None = None
    gamut_mask: np.ndarray | None = None
    timings: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return self.srgb.shape[1], self.srgb.shape[0]
