"""Compare mode's images and files: the false-colour ΔE00 map, its colour bar, the export.

Qt-free; the GUI shows :func:`false_colour` and :func:`colour_bar` and runs
:func:`export_comparison` in the render worker. The exported map PNG carries its legend
(:func:`map_with_legend`: the map pixel for pixel, a labelled colour bar under it); the
statistics go to a one-row CSV and, with both sides' settings, to JSON.
"""

from __future__ import annotations

import csv
import io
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


#: the line between the sides of a split view
DIVIDER_RGB = (255, 255, 255)


def split_image(rgb_a: np.ndarray, rgb_b: np.ndarray, split: float) -> np.ndarray:
    """(H, W, 3) uint8: ``rgb_a``'s columns left of ``split`` (0–1 of W), ``rgb_b``'s from there
    on, and a one-pixel divider at the boundary (unless it is an edge)."""
    w = rgb_a.shape[1]
    col = _split_column(w, split)
    out = np.concatenate([rgb_a[:, :col], rgb_b[:, col:]], axis=1)
    if 0 < col < w:
        out[:, col] = DIVIDER_RGB
    return out


def _split_column(width: int, split: float) -> int:
    return int(round(float(np.clip(split, 0.0, 1.0)) * width))


def _half_layout(h: int, w: int) -> tuple[int, int, int, int]:
    """Side by side: (top row, height, width) of each half-size image and B's first column."""
    hs, ws = (h + 1) // 2, w // 2
    return (h - hs) // 2, hs, ws, w - w // 2


def side_by_side(rgb_a: np.ndarray, rgb_b: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8: the whole of ``rgb_a`` at half size (every other pixel) in the left half,
    ``rgb_b`` in the right half, vertically centred on :data:`BACKGROUND_RGB`: one camera, two
    images. :func:`picked_pixel` maps a click back to a side's pixel."""
    h, w = rgb_a.shape[:2]
    top, hs, ws, b0 = _half_layout(h, w)
    out = np.empty_like(rgb_a)
    out[:] = BACKGROUND_RGB
    out[top:top + hs, :ws] = rgb_a[::2, ::2][:, :ws]
    out[top:top + hs, b0:b0 + ws] = rgb_b[::2, ::2][:, :ws]
    return out


def picked_pixel(show: str, split: float, shape: tuple, x: int, y: int):
    """The image pixel under viewport pixel (x, y) for view ``show``: ``(side, x, y)``, side "A",
    "B" or None (the ΔE map: both), or None where no image is (side by side's margins).

    ``shape``: the images' (H, W); ``split``: as for :func:`split_image`.
    """
    h, w = shape[:2]
    if show == "split":
        return ("A" if x < _split_column(w, split) else "B"), x, y
    if show == "side":
        top, hs, ws, b0 = _half_layout(h, w)
        side, col = ("A", x) if x < ws else ("B", x - b0)
        if not (0 <= col < ws and top <= y < top + hs):
            return None
        return side, 2 * col, 2 * (y - top)
    return (show if show in ("A", "B") else None), x, y


def shown_image(cmp: Comparison, show: str, split: float = 0.5) -> np.ndarray:
    """What the viewport shows for ``show`` (:data:`app.core.compare.SHOW`), (H, W, 3) uint8."""
    if show == "split":
        return split_image(cmp.frame_a.srgb, cmp.frame_b.srgb, split)
    if show == "side":
        return side_by_side(cmp.frame_a.srgb, cmp.frame_b.srgb)
    if show in ("A", "B"):
        return (cmp.frame_a if show == "A" else cmp.frame_b).srgb
    if show == "dE":
        return false_colour(cmp.delta_E, scale_max(cmp.stats))
    raise ValueError(f"compare view {show!r}: expected split, side, A, B or dE")


#: height (px) of the legend strip under the exported map, and its least width (the labels
#: must stay readable under a small map)
LEGEND_HEIGHT, LEGEND_MIN_WIDTH = 56, 320
LEGEND_DPI = 100


def map_with_legend(delta_E: np.ndarray, vmax: float) -> np.ndarray:
    """The false-colour map with a labelled colour bar under it, as one RGB image.

    Parameters
    ----------
    delta_E : (H, W) ΔE00, NaN where not compared; vmax : top of the scale.

    Returns
    -------
    (H + LEGEND_HEIGHT, max(W, LEGEND_MIN_WIDTH), 3) uint8: rows ``[:H]``, columns ``[:W]``
    are :func:`false_colour` exactly (placed with ``figimage``: no resampling); below them
    the colour bar from 0 to ``vmax`` with ticks and the label "ΔE00 (CIEDE2000)".
    """
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colorbar import ColorbarBase
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    h, w = delta_E.shape
    width, height = max(w, LEGEND_MIN_WIDTH), h + LEGEND_HEIGHT
    fig = Figure(figsize=(width / LEGEND_DPI, height / LEGEND_DPI), dpi=LEGEND_DPI, facecolor="white")
    canvas = FigureCanvasAgg(fig)
    fig.figimage(false_colour(delta_E, vmax), xo=0, yo=LEGEND_HEIGHT, origin="upper")
    # the bar in the legend strip, in figure fractions: room for tick labels and the label
    bar = fig.add_axes((0.06, 0.62 * LEGEND_HEIGHT / height, 0.88, 0.22 * LEGEND_HEIGHT / height))
    cb = ColorbarBase(bar, cmap=colormaps[COLOUR_MAP], norm=Normalize(0.0, vmax), orientation="horizontal")
    cb.ax.tick_params(labelsize=7, length=2, pad=1)
    cb.set_label("ΔE00 (CIEDE2000)", fontsize=7, labelpad=1)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def summary(cmp: Comparison, probes=()) -> dict:
    """The JSON body of an export: statistics, basis, whites, both sides' settings and the
    pixel probes made (``probes``: dicts of :func:`app.core.compare.pixel_probe`)."""
    return {"format": "spectracad-compare", "version": 1, "delta_E": "CIEDE2000",
            "statistics": cmp.stats, "basis": cmp.basis, "white": cmp.white,
            "white_XYZ": {"A": cmp.white_a.tolist(), "B": cmp.white_b.tolist()},
            "scale_max": scale_max(cmp.stats), "probes": list(probes),
            "A": cmp.settings_a.to_dict(), "B": cmp.settings_b.to_dict()}


#: columns of the statistics CSV (one row per comparison)
CSV_FIELDS = ("mean_dE00", "p95_dE00", "max_dE00", "pixels", "basis", "white",
              "illuminant_A", "illuminant_B", "display_A", "display_B")


def stats_csv(cmp: Comparison) -> str:
    """The statistics as CSV text: a header (:data:`CSV_FIELDS`) and one row (empty: no pixel)."""
    st, a, b = cmp.stats, cmp.settings_a, cmp.settings_b
    row = ["" if st[k] is None else f"{st[k]:.6g}" for k in ("mean", "p95", "max")]
    row += [st["pixels"], cmp.basis, cmp.white, str(a.illuminant), str(b.illuminant),
            a.display.profile, b.display.profile]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerows([CSV_FIELDS, row])
    return out.getvalue()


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


def export_comparison(cmp: Comparison, path, probes=()) -> list[Path]:
    """Write ``<stem>_dE.png`` (false colour with its legend, :func:`map_with_legend`),
    ``<stem>_dE.exr`` and ``<stem>_dE.npy`` (float32 ΔE00, NaN off the part), ``<stem>_A.png``,
    ``<stem>_B.png``, ``<stem>_stats.csv`` (:func:`stats_csv`) and ``<stem>.json``
    (:func:`summary` with ``probes``) beside ``path``; each through a temporary file renamed
    when complete."""
    from spectral import images

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    stem = p.with_suffix("")
    vmax = scale_max(cmp.stats)
    files = {
        f"{stem.name}_dE.png": lambda t: images.write_png(t, map_with_legend(cmp.delta_E, vmax)),
        f"{stem.name}_dE.exr": lambda t: _write_exr(t, cmp.delta_E),
        f"{stem.name}_dE.npy": lambda t: np.save(t, cmp.delta_E.astype(np.float32)),
        f"{stem.name}_A.png": lambda t: images.write_png(t, cmp.frame_a.srgb),
        f"{stem.name}_B.png": lambda t: images.write_png(t, cmp.frame_b.srgb),
        f"{stem.name}_stats.csv": lambda t: t.write_text(stats_csv(cmp)),
        f"{stem.name}.json": lambda t: t.write_text(json.dumps(summary(cmp, probes), indent=2) + "\n"),
    }
    return [_atomic(p.parent / name, write) for name, write in files.items()]
