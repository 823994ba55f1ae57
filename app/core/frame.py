"""The result of one render: images, buffers and per-stage timings."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np


@dataclass(frozen=True, eq=False)
class Frame:
    """One rendered view.

    Attributes
    ----------
    srgb : (H, W, 3) uint8, what the user's monitor shows (the soft proof of the
        chosen display profile).
    XYZ_hits : (K, 3) float32, XYZ of the pixels that show a part, in ``index`` order,
        0–100 scale (a white diffuser facing a unit light: Y = 100).
    index : (K,) int64, their flat (row-major) pixel indices.
    XYZ : (H, W, 3) float32, the same scattered into the image (zero background; made
        on first use).
    bands : dict group -> (H, W, N) float32 camera-signal images, one per light group.
    hit : (H, W) bool, pixels that show a part.
    signals : (H, W, P) float32 display drive signals in [0, 1] (P = 3 or 6), or None.
    gamut_mask : (H, W) bool, pixels the display could not reproduce, or None.
    timings : dict stage -> ms for this render (stages not re-run are absent).
    stats : triangle count, resolution, cache use.

    The frame owns its arrays: nothing is reused behind it by later renders.
    """

    srgb: np.ndarray
    XYZ_hits: np.ndarray
    index: np.ndarray
    bands: dict
    hit: np.ndarray
    signals: np.ndarray | None = None
    gamut_mask: np.ndarray | None = None
    timings: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)

    @cached_property
    def XYZ(self) -> np.ndarray:
        """(H, W, 3) float32 XYZ image, zero where no part is seen."""
        out = np.zeros((self.hit.size, 3), np.float32)
        out[self.index] = self.XYZ_hits
        return out.reshape(self.hit.shape + (3,))

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return self.srgb.shape[1], self.srgb.shape[0]
