"""Bundled data: demo parts, materials, band models, display profiles.

Files are found through :func:`path` so they work from a source checkout and an
installed wheel alike.
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent


def path(*parts: str) -> Path:
    """Absolute path of a bundled resource, e.g. ``path("materials", "red-satin.h5")``."""
    p = ROOT.joinpath(*parts)
    if not p.exists():
        raise FileNotFoundError(f"bundled resource not found: {'/'.join(parts)} (looked in {ROOT})")
    return p
