"""File ▸ Export: what each format writes (Qt-free; run in the render worker).

Each exporter takes the worker's pipeline, the frame the viewport shows and a path,
and returns the paths written. They reuse the writers of ``spectral.images`` and
``spectral.display`` that the CLI uses, so GUI and CLI files are the same format.
"""

from __future__ import annotations

from pathlib import Path

from app.core import stages


def _parent(path) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    return p


def export_png(pipe, frame, path) -> list[Path]:
    from spectral import images

    return [images.write_png(_parent(path), frame.srgb)]


def export_bands(pipe, frame, path) -> list[Path]:
    from spectral import images

    total = sum(frame.bands.values())
    return [images.write_band_tiff(_parent(path), total, pipe.band_model().band_centers_nm)]


def export_exr(pipe, frame, path) -> list[Path]:
    from spectral import images

    return [images.write_spectral_exr(_parent(path), pipe.spectral_image(), pipe.wavelengths)]


def export_signals(pipe, frame, path) -> list[Path]:
    """6-sample 16-bit TIFF, plus the two projectors' RGB PNGs when the profile is dual-RGB."""
    from spectral.display import write_signals_tiff
    from spectral.display.output import write_dual_rgb_pngs

    profile = stages.display_profile(pipe.settings.display.profile)
    if frame.signals is None or isinstance(profile, str) or frame.signals.shape[-1] != 6:
        raise ValueError(f"six-primary signals need a six-primary display profile, "
                         f"not {pipe.settings.display.profile!r} (Display ▸ profile)")
    p = _parent(path)
    written = [write_signals_tiff(p, frame.signals)]
    if profile.wiring.get("kind") == "dual-rgb":
        a, b = p.with_name(p.stem + "_A.png"), p.with_name(p.stem + "_B.png")
        written += list(write_dual_rgb_pngs(a, b, frame.signals, profile))
    return written


def export_settings(pipe, frame, path) -> list[Path]:
    """The view's settings: ``spectracad render --settings`` reproduces the frame."""
    p = _parent(path)
    pipe.settings.to_json(p)
    return [p]


#: kind -> (menu label, file filter, default suffix, exporter)
EXPORTERS = {
    "png": ("sRGB image (PNG)…", "PNG image (*.png)", ".png", export_png),
    "bands": ("Band images (TIFF)…", "Band TIFF (*.tif *.tiff)", ".tif", export_bands),
    "exr": ("Spectral image (EXR)…", "Spectral OpenEXR (*.exr)", ".exr", export_exr),
    "signals": ("Six-primary signals (TIFF + 2 PNG)…", "Signals TIFF (*.tif *.tiff)", ".tif",
                export_signals),
    "settings": ("View settings (JSON)…", "Settings JSON (*.json)", ".json", export_settings),
}


def export(kind: str, pipe, frame, path) -> list[Path]:
    if kind not in EXPORTERS:
        raise ValueError(f"unknown export {kind!r}; known: {', '.join(EXPORTERS)}")
    if pipe is None or frame is None:
        raise ValueError("nothing rendered yet: open a part first")
    return EXPORTERS[kind][3](pipe, frame, path)


def export_job(pipe, kind: str, frame, path) -> list[Path]:
    """Worker job (``fn(pipeline, *args)``, module-level: it runs in the render process too)."""
    return export(kind, pipe, frame, path)
