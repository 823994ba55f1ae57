"""Reading band data: RGB camera sensitivities (bundled in ``data/``) and band-model JSON.

Kept apart from :mod:`spectral.estimation.bands` so that the model stays small; the JSON
format is documented in docs/formats.md, section "Band model (JSON)".
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from spectral.core.errors import SpectralError
from spectral.core.spectra_io import read_multicolumn_csv
from spectral.core.text_io import read_small_json
from spectral.core.wavelengths import validate_spectrum
from spectral.estimation.noise import CameraNoise

#: the bundled band data (package data: sensor QE, RGB camera sensitivities, licences)
DATA_DIR = Path(__file__).resolve().parent / "data"
QE_FILE = "ML8300M_QE.csv"
#: bundled RGB camera sensitivity files (gfxdisp/multispectral_color_correction, MIT)
RGB_CAMERA_FILES = {
    "Sony A7R3": "sony_a7r3_ssf.csv",
    "IDS U3-3800CP": "ids_u3-3800cp-c-hq_ssf.csv",
}
JSON_FORMAT = "spectracad.band-model"
JSON_VERSION = 1


def rgb_camera_sensitivities(name_or_csv: str | Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Channel names, wavelengths (K,) and sensitivities (C, K) of an RGB camera.

    ``name_or_csv``: a key of :data:`colour.MSDS_CAMERA_SENSITIVITIES`, a key of
    :data:`RGB_CAMERA_FILES`, or a CSV path (wavelength then one column
    per channel; an optional header row names the channels; ``#`` starts a comment).
    """
    import colour

    key = str(name_or_csv)
    if key in colour.MSDS_CAMERA_SENSITIVITIES:
        msds = colour.MSDS_CAMERA_SENSITIVITIES[key]
        return (
            list(msds.labels),
            np.asarray(msds.wavelengths, float),
            np.asarray(msds.values, float).T,
        )
    if key in RGB_CAMERA_FILES:
        return read_multicolumn_csv(DATA_DIR / RGB_CAMERA_FILES[key])
    path = Path(key)
    if not path.is_file():
        known = [*colour.MSDS_CAMERA_SENSITIVITIES, *RGB_CAMERA_FILES]
        raise SpectralError(
            f"unknown RGB camera {key!r}: not a file, and not one of {', '.join(known)}"
        )
    return read_multicolumn_csv(path)


def parse_band_json(path: str | Path) -> dict:
    """Keyword arguments of :class:`spectral.BandModel` from a band-model JSON file."""
    path = Path(path)
    doc = read_small_json(path, "band model")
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
