"""Reading spectral tables: multi-column CSV (illuminants, camera sensitivities,
training reflectances) and band-model JSON.

Kept apart from :mod:`spectral.bands` so that the model stays small; the JSON
format is documented in docs/formats.md, section "Band model (JSON)".
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import colour
import numpy as np

from spectral.errors import SpectralError
from spectral.wavelengths import validate_spectrum


def rgb_camera_sensitivities(name_or_csv: str | Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Channel names, wavelengths (K,) and sensitivities (C, K) of an RGB camera.

    ``name_or_csv``: a key of :data:`colour.MSDS_CAMERA_SENSITIVITIES`, a key of
    :data:`spectral.bands.RGB_CAMERA_FILES`, or a CSV path (wavelength then one column
    per channel; an optional header row names the channels; ``#`` starts a comment).
    """
    from spectral.bands import RGB_CAMERA_FILES

    key = str(name_or_csv)
    if key in colour.MSDS_CAMERA_SENSITIVITIES:
        msds = colour.MSDS_CAMERA_SENSITIVITIES[key]
        return (
            list(msds.labels),
            np.asarray(msds.wavelengths, float),
            np.asarray(msds.values, float).T,
        )
    if key in RGB_CAMERA_FILES:
        import resources

        return read_multicolumn_csv(resources.path("bands", RGB_CAMERA_FILES[key]))
    path = Path(key)
    if not path.is_file():
        known = [*colour.MSDS_CAMERA_SENSITIVITIES, *RGB_CAMERA_FILES]
        raise SpectralError(
            f"unknown RGB camera {key!r}: not a file, and not one of {', '.join(known)}"
        )
    return read_multicolumn_csv(path)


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


def parse_band_json(path: str | Path) -> dict:
    """Keyword arguments of :class:`spectral.BandModel` from a band-model JSON file."""
    from spectral.bands import JSON_FORMAT, CameraNoise

    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise SpectralError(f"{path.name}: not valid JSON: {exc}") from exc
    if not isinstance(doc, dict) or doc.get("format") != JSON_FORMAT:
        raise SpectralError(f"{path.name}: not a band model (expected format {JSON_FORMAT!r})")
    bands = doc.get("bands")
    if not isinstance(bands, list) or not bands:
        raise SpectralError(f"{path.name}: 'bands' must be a non-empty list")
    grid, rows = None, []
    for i, band in enumerate(bands):
        try:
            arr = np.asarray(band["sensitivity"], dtype=float)
        except (KeyError, TypeError, ValueError) as exc:
            raise SpectralError(
                f"{path.name}: band {i} needs 'sensitivity' [[nm, value], ...]"
            ) from exc
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise SpectralError(
                f"{path.name}: band {i} sensitivity has shape {arr.shape}, expected (K, 2)"
            )
        wl, v = validate_spectrum(arr[:, 0], arr[:, 1], what=f"{path.name} band {i}")
        if grid is not None and (wl.shape != grid.shape or not np.allclose(wl, grid)):
            raise SpectralError(
                f"{path.name}: band {i} is on a different wavelength grid than band 0"
            )
        grid = wl
        rows.append(v)
    noise = doc.get("noise")
    return {
        "H": np.stack(rows),
        "wavelengths": grid,
        "centers_nm": [float(b.get("center_nm", np.nan)) for b in bands],
        "fwhm_nm": [float(b.get("fwhm_nm", np.nan)) for b in bands],
        "names": [str(b.get("name", f"band{i}")) for i, b in enumerate(bands)],
        "noise": None if noise is None else CameraNoise(**noise),
        "description": str(doc.get("description", "")),
    }
