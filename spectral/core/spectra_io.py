"""Reading spectral tables: multi-column CSV (illuminants, camera sensitivities,
training reflectances)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from spectral.core.errors import SpectralError
from spectral.core.text_io import read_small_text
from spectral.core.wavelengths import validate_spectrum

_SEPARATORS = re.compile(r"\s*[,;\t]\s*|\s+")
#: a semicolon- or tab-separated file may write decimals with a comma (``380;0,880``)
_DECIMAL_COMMA_SEPARATORS = {";": re.compile(r"\s*;\s*"), "\t": re.compile(r"\s*\t\s*")}
_DECIMAL_COMMA = re.compile(r"^[+-]?\d+,\d+(?:[eE][+-]?\d+)?$")
#: a numeric field holding commas (``1,5,2``): values run together
_NUMERIC_WITH_COMMAS = re.compile(r"^[+-]?[\d.]+(?:,[\d.eE+-]*)+$")


def _data_lines(text: str):
    for number, line in enumerate(text.splitlines(), start=1):
        body = line.split("#", 1)[0].strip()
        if body:
            yield number, line, body


def _splitter(text: str, name: str):
    """The field splitter of this file and whether its decimals are commas.

    A file separated by semicolons or tabs whose fields hold ``digits,digits`` uses decimal
    commas (the European spreadsheet export); reading them as separators would split each
    value in two. A file mixing that with commas between fields is ambiguous and refused.
    """
    bodies = [b for _, _, b in _data_lines(text)]
    for sep, splitter in _DECIMAL_COMMA_SEPARATORS.items():
        if not any(sep in b for b in bodies):
            continue
        fields = [f for b in bodies for f in splitter.split(b) if f]
        if any(_DECIMAL_COMMA.match(f) for f in fields):
            if any(_NUMERIC_WITH_COMMAS.match(f) and not _DECIMAL_COMMA.match(f) for f in fields):
                raise SpectralError(f"{name}: ambiguous: fields separated by {sep!r} mix decimal "
                                    "commas with commas between values")
            return splitter, True
    return _SEPARATORS, False


def read_multicolumn_csv(path: str | Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Read ``wavelength, v1, v2, ...`` rows (header optional; ``#`` comments; separated by
    commas, semicolons, tabs or spaces; decimal commas in semicolon/tab files; a BOM dropped).

    Returns
    -------
    (column names, wavelengths (K,), values (C, K)), validated (increasing, finite, ≥ 0).
    """
    path = Path(path)
    text = read_small_text(path, "spectrum file")
    splitter, decimal_comma = _splitter(text, path.name)
    header, rows = None, []
    for number, line, body in _data_lines(text):
        fields = [f for f in splitter.split(body) if f]
        if decimal_comma:
            fields = [f.replace(",", ".") if _DECIMAL_COMMA.match(f) else f for f in fields]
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
