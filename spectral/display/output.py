"""Signal outputs: the 6-sample TIFF, and two RGB PNGs for a dual-projector set-up.

The writers themselves live in :mod:`spectral.images` (16-bit, clipped to [0, 1],
rounded to 1/65535; the TIFF is contiguous (H, W, 6) uint16, zlib compressed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from spectral.core.errors import SpectralError
from spectral.io.images import write_rgb16_png, write_signals_tiff

__all__ = ["write_signals_tiff", "write_dual_rgb_pngs", "split_dual_rgb"]


def split_dual_rgb(signals: np.ndarray, profile) -> tuple[np.ndarray, np.ndarray]:
    """Split (..., P) signals into the two projectors' RGB (..., 3) by the wiring map."""
    if profile.wiring.get("kind") != "dual-rgb":
        raise SpectralError(
            f"{profile.name!r} is wired {profile.wiring.get('kind')!r}, "
            "not 'dual-rgb': no projector map"
        )
    s = np.asarray(signals)
    if s.shape[-1:] != (profile.n_primaries,):
        raise SpectralError(f"signals must have shape (..., {profile.n_primaries}), got {s.shape}")
    a, b = profile.wiring["map"]
    return s[..., list(a)], s[..., list(b)]


def write_dual_rgb_pngs(path_a, path_b, signals: np.ndarray, profile) -> tuple[Path, Path]:
    """Write the two projectors' 16-bit RGB PNGs of (H, W, P) signals."""
    rgb_a, rgb_b = split_dual_rgb(signals, profile)
    return write_rgb16_png(path_a, rgb_a), write_rgb16_png(path_b, rgb_b)
