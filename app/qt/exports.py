"""File ▸ Export: what each format writes (Qt-free; run in the render worker).

Each exporter takes the worker's pipeline, the frame to write, a target path and the
export's :class:`~app.core.export_job.AtomicFiles` (it writes to ``files.path(target)``:
a temporary in the target's folder, renamed once every file is written), and returns
nothing. They reuse the writers of ``spectral.images`` and ``spectral.display`` that the
CLI uses, so GUI and CLI files are the same format. :func:`export` with a ``size``
renders the view again at that size first (:func:`app.core.export_job.render_at`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from app.core import stages
from app.core.export_job import Progress, render_at, write_atomically


def export_png(pipe, frame, path, files) -> None:
    from spectral import images

    images.write_png(files.path(path), frame.srgb)


def export_bands(pipe, frame, path, files) -> None:
    from spectral import images

    total = sum(frame.bands.values())
    images.write_band_tiff(files.path(path), total, pipe.band_model().band_centers_nm)


#: rows of the spectral image computed at once (a 3840-wide float64 band stays ~0.3 GB)
EXR_ROWS = 128


def spectral_image_in_rows(pipe, rows: int = EXR_ROWS) -> np.ndarray:
    """``pipe.spectral_image()``, (H, W, M) float32, computed ``rows`` image rows at a time:
    the float64 spectra of a large export never exist for every pixel at once."""
    hit, bands = pipe.coverage(), pipe.band_images()
    out = np.zeros(hit.shape + (pipe.wavelengths.size,), np.float32)
    for y0 in range(0, hit.shape[0], rows):
        mask = np.zeros_like(hit)
        mask[y0:y0 + rows] = hit[y0:y0 + rows]
        if mask.any():
            out[mask] = pipe.spectral_samples(mask, bands)
    return out


def export_exr(pipe, frame, path, files) -> None:
    from spectral import images

    images.write_spectral_exr(files.path(path), spectral_image_in_rows(pipe), pipe.wavelengths)


def export_signals(pipe, frame, path, files) -> None:
    """6-sample 16-bit TIFF, plus the two projectors' RGB PNGs when the profile is dual-RGB."""
    from spectral.display import write_signals_tiff
    from spectral.display.output import write_dual_rgb_pngs

    profile = stages.display_profile(pipe.settings.display.profile)
    if frame.signals is None or isinstance(profile, str) or frame.signals.shape[-1] != 6:
        raise ValueError(f"six-primary signals need a six-primary display profile, "
                         f"not {pipe.settings.display.profile!r} (Display ▸ profile)")
    p = Path(path)
    write_signals_tiff(files.path(p), frame.signals)
    if profile.wiring.get("kind") == "dual-rgb":
        a, b = p.with_name(p.stem + "_A.png"), p.with_name(p.stem + "_B.png")
        write_dual_rgb_pngs(files.path(a), files.path(b), frame.signals, profile)


def export_settings(pipe, frame, path, files) -> None:
    """The view's settings: ``spectracad render --settings`` reproduces the frame."""
    pipe.settings.to_json(files.path(path))


#: kind -> (menu label, file filter, default suffix, exporter)
EXPORTERS = {
    "png": ("sRGB image (PNG)…", "PNG image (*.png)", ".png", export_png),
    "bands": ("Band images (TIFF)…", "Band TIFF (*.tif *.tiff)", ".tif", export_bands),
    "exr": ("Spectral image (EXR)…", "Spectral OpenEXR (*.exr)", ".exr", export_exr),
    "signals": ("Six-primary signals (TIFF + 2 PNG)…", "Signals TIFF (*.tif *.tiff)", ".tif",
                export_signals),
    "settings": ("View settings (JSON)…", "Settings JSON (*.json)", ".json", export_settings),
}
#: the kinds the export-size dialog asks a size for (rendered again off screen at that size)
SIZED = ("png", "exr")


def export(kind: str, pipe, frame, path, *, settings=None, size=None,
           progress: Progress | None = None) -> list[Path]:
    """Write export ``kind`` of the shown ``frame`` (or, with ``size``, of ``settings`` (the
    frame's) rendered again at ``size = (width, height)``) atomically; returns the paths written.

    Raises :class:`~app.core.export_job.ExportCancelled` when ``progress`` was cancelled.
    """
    if kind not in EXPORTERS:
        raise ValueError(f"unknown export {kind!r}; known: {', '.join(EXPORTERS)}")
    if pipe is None or frame is None:
        raise ValueError("nothing rendered yet: open a part first")
    progress = progress or Progress()
    progress.check()  # cancelled while it waited for the renders queued before it
    # the worker's pipeline may have moved on to a newer view since the frame was shown: the
    # exports that read it (all but the PNG) then render the shown view again (shared caches)
    stale = kind != "png" and settings is not None and pipe.settings != settings
    if stale or (size is not None and tuple(size) != tuple(frame.size)):
        pipe, frame = render_at(pipe, settings or pipe.settings, size or frame.size, progress)
    return write_atomically(lambda files: EXPORTERS[kind][3](pipe, frame, path, files), progress)
