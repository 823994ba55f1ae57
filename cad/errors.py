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
    partial : bool
        The file looks truncated or damaged but what it holds can be read on request
        (``cad.load(..., allow_partial=True)``; the GUI offers it, the CLI has
        ``--allow-partial``).
    """

    def __init__(self, path: str | Path, reason: str, partial: bool = False):
        self.path = Path(path)
        self.reason = reason
        self.partial = partial
        super().__init__(f"{self.path.name}: {reason}")

    def __reduce__(self):  # pickles whole (the render process sends it to the GUI)
        return type(self), (self.path, self.reason, self.partial)


class CADWarning(UserWarning):
    """Something was repaired or approximated; the scene is still usable."""
