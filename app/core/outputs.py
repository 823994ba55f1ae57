"""Render a pipeline and write the files a run asked for; shared by CLI commands."""

from __future__ import annotations

import resource
import sys
from pathlib import Path

import numpy as np


def _mkparent(path) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    return p


def _rounded(timings: dict) -> dict:
    return {k: round(float(v), 2) for k, v in timings.items()}


def run_report(pipe, frame) -> dict:
    """The ``--json`` report of a render: settings, timings (ms), counts, memory."""
    return {
        "settings": json_safe(pipe.settings),
        "timings_ms": _rounded(frame.timings),
        "triangles": int(frame.stats.get("triangles", 0)),
        "rays": int(frame.stats.get("rays", 0)),
        "size": list(frame.size),
        "hit_pixels": int(frame.hit.sum()),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }


def json_safe(settings) -> dict:
    import json

    return json.loads(settings.to_json())


def render_and_write(pipe, args) -> dict:
    """Render and write --out and the optional band/spectral/signal files."""
    from spectral import images

    with_groups = getattr(args, "spectral_groups", False)
    if with_groups and not getattr(args, "spectral_out", None):
        raise ValueError("--spectral-groups adds to the spectral EXR: give --spectral-out FILE.exr")
    frame = pipe.render()
    images.write_png(_mkparent(args.out), frame.srgb)
    written = {"png": str(args.out)}
    if getattr(args, "bands_out", None):
        group = next(iter(frame.bands))
        total = sum(frame.bands.values()) if len(frame.bands) > 1 else frame.bands[group]
        images.write_band_tiff(_mkparent(args.bands_out), total, pipe.band_model().band_centers_nm)
        written["bands"] = args.bands_out
    if getattr(args, "spectral_out", None):
        groups = pipe.spectral_groups() if with_groups else None
        images.write_spectral_exr(_mkparent(args.spectral_out), pipe.spectral_image(), pipe.wavelengths,
                                  groups=groups)
        written["spectral"] = args.spectral_out
        if groups is not None:
            written["spectral_groups"] = [g.name for g in groups.groups]
    if getattr(args, "signals_out", None):
        written.update(write_signals(pipe, frame, args.signals_out))
    report = run_report(pipe, frame)
    report["written"] = written
    return report


def write_signals(pipe, frame, path) -> dict:
    """Six-primary signals as a 16-bit 6-sample TIFF, plus two 16-bit RGB PNGs
    (``<stem>_A.png``, ``<stem>_B.png``) when the display is wired as two RGB outputs."""
    from app.core import stages
    from spectral.display import write_dual_rgb_pngs, write_signals_tiff

    profile = stages.display_profile(pipe.settings.display.profile)
    if isinstance(profile, str) or frame.signals is None or frame.signals.shape[-1] != 6:
        raise ValueError("--signals-out needs a six-primary display (--display six-primary)")
    path = _mkparent(path)
    write_signals_tiff(path, frame.signals)
    written = {"signals": str(path)}
    if profile.wiring.get("kind") == "dual-rgb":
        a, b = path.with_name(path.stem + "_A.png"), path.with_name(path.stem + "_B.png")
        write_dual_rgb_pngs(a, b, frame.signals, profile)
        written["dual_rgb"] = [str(a), str(b)]
    return written


def render_lambert(pipe, out) -> dict:
    """Geometry check: grey Lambert of the shading normal with shadows, no materials."""
    from spectral import images

    timings: dict = {}
    gb = pipe.gbuffer(timings)
    cos = np.cos(gb.theta_i) * gb.visibility * gb.light_scale
    shade = np.clip(0.08 + 0.85 * cos.sum(axis=0), 0, 1) * gb.hit
    rgb = np.round(np.repeat(shade[..., None], 3, axis=2) ** (1 / 2.2) * 255).astype(np.uint8)
    rgb[~gb.hit] = (40, 40, 48)
    images.write_png(_mkparent(out), rgb)
    return {"timings_ms": _rounded(timings), "triangles": int(pipe._last_mesh.n_triangles),
            "rays": int(gb.stats.get("n_primary_rays", 0) + gb.stats.get("n_shadow_rays", 0)),
            "size": [gb.shape[1], gb.shape[0]], "hit_pixels": int(gb.hit.sum())}


def print_report(report: dict, out) -> None:
    t = report["timings_ms"]
    stages = ", ".join(f"{k} {v:.1f} ms" for k, v in t.items() if "." not in k)
    print(f"wrote {out} ({report['size'][0]}×{report['size'][1]}, "
          f"{report['triangles']} triangles): {stages}", file=sys.stdout)
