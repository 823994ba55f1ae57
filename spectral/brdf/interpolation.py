"""The registry of BRDF table interpolation methods, ``INTERPOLATORS``, and its dispatcher.

Grid methods (nearest, multilinear) live in :mod:`spectral.brdf.interp_grid`; the
Rusinkiewicz half/difference method in :mod:`spectral.brdf.interp_halfdiff` (imported on
first use: it needs scipy).
"""

from __future__ import annotations

import numpy as np

from spectral.brdf.grid import AngleGrid
from spectral.brdf.interp_grid import Multilinear, Nearest
from spectral.core.errors import SpectralError


def _rusinkiewicz(table: np.ndarray, grid: AngleGrid):
    """Resampled into half/difference angles, unless the table already is in them."""
    if grid.kind == "halfdiff3d":
        return Multilinear(table, grid)
    from spectral.brdf.interp_halfdiff import HalfDiff

    return HalfDiff(table, grid)


#: name -> factory(table (grid shape + (N,)), grid) -> callable(θi, φi, θo, φo, scale) -> (P, N)
INTERPOLATORS = {
    "nearest": Nearest,
    "multilinear": Multilinear,
    "rusinkiewicz": _rusinkiewicz,
}


def make_interpolator(method: str, table: np.ndarray, grid: AngleGrid):
    """Build the interpolator ``method`` (a key of :data:`INTERPOLATORS`) for a table."""
    factory = INTERPOLATORS.get(method)
    if factory is None:
        raise SpectralError(f"unknown interpolation method {method!r}; "
                            f"expected one of {sorted(INTERPOLATORS)}")
    return factory(table, grid)
