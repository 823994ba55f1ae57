"""Exceptions and warnings of the ``cad`` package."""

from __future__ import annotations

from pathlib import Path


class CADError(Exception):
    """Base of every error raised by :mod:`cad`."""


class CADLoadError(CADError):
    """A CAD file could not be turned into a usable scene.

    Parameters
    ----------
    path : str or Path
        The file that failed.
    reason : str
        One line saying why (unsupported extension, truncated, no geometry, ...).
    """

    def __init__(self, path: str | Path, reason: str):
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{self.path.name}: {reason}")


class CADWarning(UserWarning):
    """Something was repaired or approximated; the scene is still usable."""
