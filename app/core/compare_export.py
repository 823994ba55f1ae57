"""Compare mode's images and files: the false-colour ΔE00 map, its colour bar, the export.

Qt-free; the GUI shows :func:`false_colour` and :func:`colour_bar` and runs
:func:`export_comparison` in the render worker.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from app.core.compare import Comparison

#: colour map of the ΔE00 map (perceptually ordered, dark = no difference)
COLOUR_MAP = "inferno"
#: the map's scale ends at the first of these at or above the largest ΔE (a stable scale
#: while the view changes a little)
SCALE_STEPS = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)
#: pixels that are not the part on both sides
BACKGROUND_RGB = (48, 48, 48)


def scale_max(stats: dict) -> float:
    """The top of the map's colour scale for ``stats`` (:data:`SCALE_STEPS`)."""
    top = stats.get("max") or 0.0
    return next((s for s in SCALE_STEPS if s >= top), float(np.ceil(top)))


def _lut(n: int = 256) -> np.ndarray:
    from matplotlib import colormaps

    return (colormaps[COLOUR_MAP](np.linspace(0.0, 1.0, n))[:, :3] * 255 + 0.5).astype(np.uint8)


def false_colour(delta_E: np.ndarray, vmax: float) -> np.ndarray:
    """(H, W) ΔE00 (NaN: not compared) -> (H, W, 3) uint8 through :data:`COLOUR_MAP` on [0, vmax]."""
    lut = _lut()
    out = np.empty(delta_E.shape + (3,), np.uint8)
    out[:] = BACKGROUND_RGB
    ok = np.isfinite(delta_E)
    idx = np.clip(delta_E[ok] / vmax, 0.0, 1.0) * (len(lut) - 1)
    out[ok] = lut[(idx + 0.5).astype(int)]
    return out


def colour_bar(width: int, height: int) -> np.ndarray:
    """(height, width, 3) uint8 horizontal bar of the colour map, 0 on the left, vmax on the right."""
    lut = _lut(max(width, 2))
    return np.ascontiguousarray(np.broadcast_to(lut[None, :width], (height, width, 3)))


def summary(cmp: Comparison) -> dict:
    """The JSON body of an export: statistics, basis, whites and both sides' settings."""
    return {"format": "spectracad-compare", "version": 1, "delta_E": "CIEDE2000",
            "statistics": cmp.stats, "basis": cmp.basis, "white": cmp.white,
            "white_XYZ": {"A": cmp.white_a.tolist(), "B": cmp.white_b.tolist()},
            "scale_max": scale_max(cmp.stats),
            "A": cmp.settings_a.to_dict(), "B": cmp.settings_b.to_dict()}


def _atomic(path: Path, write) -> Path:
    """``write(temporary path)`` then rename onto ``path``: a reader never sees half a file."""
    tmp = path.with_name(f".{path.stem}.part{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _write_exr(path: Path, delta_E: np.ndarray) -> None:
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"dE": np.ascontiguousarray(delta_E, np.float32)}) as f:
        f.write(str(path))


def export_comparison(cmp: Comparison, path) -> list[Path]:
    """Write ``<stem>_dE.png`` (false colour), ``<stem>_dE.exr`` and ``<stem>_dE.npy`` (float32
    ΔE00, NaN off the part), ``<stem>_A.png``, ``<stem>_B.png`` and ``<stem>.json``
    (:func:`summary`) beside ``path``; each through a temporary file renamed when complete."""
    from spectral import images

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    stem = p.with_suffix("")
    vmax = scale_max(cmp.stats)
    files = {
        f"{stem.name}_dE.png": lambda t: images.write_png(t, false_colour(cmp.delta_E, vmax)),
        f"{stem.name}_dE.exr": lambda t: _write_exr(t, cmp.delta_E),
        f"{stem.name}_dE.npy": lambda t: np.save(t, cmp.delta_E.astype(np.float32)),
        f"{stem.name}_A.png": lambda t: images.write_png(t, cmp.frame_a.srgb),
        f"{stem.name}_B.png": lambda t: images.write_png(t, cmp.frame_b.srgb),
        f"{stem.name}.json": lambda t: t.write_text(json.dumps(summary(cmp), indent=2) + "\n"),
    }
    return [_atomic(p.parent / name, write) for name, write in files.items()]
