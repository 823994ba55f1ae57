"""Reading spectral tables: multi-column CSV (illuminants, camera sensitivities,
training reflectances)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from spectral.core.errors import SpectralError
from spectral.core.wavelengths import validate_spectrum

_SEPARATORS = re.compile(r"\s*[,;\t]\s*|\s+")


def read_multicolumn_csv(path: str | Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Read ``wavelength, v1, v2, ...`` rows (header optional; ``#`` comments; separated by
    commas, semicolons, tabs or spaces).

    Returns
    -------
    (column names, wavelengths (K,), values (C, K)), validated (increasing, finite, ≥ 0).
    """
    path = Path(path)
    header, rows = None, []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        fields = [f for f in _SEPARATORS.split(line.split("#", 1)[0].strip()) if f]
        if not fields:
            continue
        try:
            rows.append([float(f) for f in fields])
        except ValueError as exc:
            if rows or header is not None:
                raise SpectralError(f"{path.name}: line {number} is not numeric: {line!r}") from exc
            header = fields
    if not rows or len({len(r) for r in rows}) != 1 or len(rows[0]) < 2:
        raise SpectralError(
            f"{path.name}: need rows of 'wavelength, value[, value ...]' of equal length"
        )
    arr = np.asarray(rows, dtype=float)
    names = (
        header[1:]
        if header is not None and len(header) == arr.shape[1]
        else [f"c{i}" for i in range(1, arr.shape[1])]
    )
    wl, values = validate_spectrum(arr[:, 0], arr[:, 1:].T, what=path.name)
    return names, wl, values
