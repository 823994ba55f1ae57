"""HDF5 storage and validation of :class:`spectral.MeasuredBRDF` (schema: docs/formats.md).

Only plain numeric datasets and scalar/string attributes are written or read: no
pickled objects, no object or opaque dtypes (h5py never unpickles anything).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from spectral.brdf.grid import AXES, AngleGrid
from spectral.core.errors import SpectralError

FORMAT_NAME = "spectracad-measured-brdf"
SUPPORTED_MAJOR = "1"
#: negative signals below −NEGATIVE_TOLERANCE × max(signal) are invalid (dark-noise floor)
NEGATIVE_TOLERANCE = 0.02
_REQUIRED_ROOT_ATTRS = ("format", "format_version", "calibration_scale", "isotropic",
                        "reciprocal")


def write_brdf(path, brdf) -> None:
    """Write ``brdf`` to ``path`` (overwrites)."""
    import h5py

    with h5py.File(path, "w") as f:
        f.attrs["format"] = FORMAT_NAME
        f.attrs["format_version"] = str(brdf.format_version)
        f.attrs["name"] = str(brdf.name)
        f.attrs["calibration_scale"] = float(brdf.calibration_scale)
        f.attrs["isotropic"] = bool(brdf.isotropic)
        f.attrs["reciprocal"] = bool(brdf.reciprocal)
        f.attrs["provenance"] = json.dumps(brdf.provenance, sort_keys=True, default=str)
        ds = f.create_dataset("signals", data=np.asarray(brdf.signals), compression="gzip",
                              shuffle=True)
        ds.attrs["axes"] = ",".join(brdf.grid.names + ("band",))
        g = f.create_group("grid")
        g.attrs["kind"] = brdf.grid.kind
        g.attrs["units"] = "rad"
        for name in brdf.grid.names:
            g.create_dataset(name, data=brdf.grid[name])
        b = f.create_group("bands")
        b.create_dataset("wavelengths", data=np.asarray(brdf.band_wavelengths, float))
        b.create_dataset("H", data=np.asarray(brdf.H, float))
        b.create_dataset("centers_nm", data=np.asarray(brdf.band_centers_nm, float))


def read_brdf(path) -> dict:
    """Fields of a MeasuredBRDF read from ``path``; SpectralError names file and reason."""
    import h5py

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such material file")
    try:
        with h5py.File(path, "r") as f:
            return _read_open(f, path)
    except OSError as exc:
        raise SpectralError(f"{path}: not a readable HDF5 material file ({exc})") from exc
    except KeyError as exc:
        raise SpectralError(f"{path}: missing field {exc}") from exc


def _read_open(f, path: Path) -> dict:
    missing = [a for a in _REQUIRED_ROOT_ATTRS if a not in f.attrs]
    if missing:
        raise SpectralError(f"{path}: missing attributes {missing}")
    if _text(f.attrs["format"]) != FORMAT_NAME:
        raise SpectralError(f"{path}: format is {_text(f.attrs['format'])!r}, "
                            f"expected {FORMAT_NAME!r}")
    version = _text(f.attrs["format_version"])
    if version.split(".")[0] != SUPPORTED_MAJOR:
        raise SpectralError(f"{path}: format version {version} not supported "
                            f"(this reader: {SUPPORTED_MAJOR}.x)")
    kind = _text(f["grid"].attrs["kind"])
    if kind not in AXES:
        raise SpectralError(f"{path}: unknown grid kind {kind!r}")
    grid = AngleGrid(kind, {n: _numeric(f["grid"][n], path) for n in AXES[kind]})
    return {
        "signals": _numeric(f["signals"], path),
        "grid": grid,
        "band_wavelengths": _numeric(f["bands"]["wavelengths"], path),
        "H": _numeric(f["bands"]["H"], path),
        "band_centers_nm": _numeric(f["bands"]["centers_nm"], path),
        "calibration_scale": float(f.attrs["calibration_scale"]),
        "isotropic": bool(f.attrs["isotropic"]),
        "reciprocal": bool(f.attrs["reciprocal"]),
        "provenance": _provenance(f.attrs.get("provenance", "{}"), path),
        "name": _text(f.attrs.get("name", path.stem)) or path.stem,
        "format_version": version,
    }


def _numeric(ds, path: Path) -> np.ndarray:
    if ds.dtype.kind not in "fiu":
        raise SpectralError(f"{path}: dataset {ds.name} has dtype {ds.dtype}, expected numbers")
    return ds[()]


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _provenance(raw, path: Path) -> dict:
    try:
        value = json.loads(_text(raw))
    except json.JSONDecodeError as exc:
        raise SpectralError(f"{path}: provenance is not valid JSON ({exc})") from exc
    if not isinstance(value, dict):
        raise SpectralError(f"{path}: provenance must be a JSON object")
    return value


def validate_fields(brdf, source: str) -> None:
    """All checks of :meth:`MeasuredBRDF.validate`; the first failure raises."""
    if not isinstance(brdf.grid, AngleGrid):
        raise SpectralError(f"{source}: grid must be an AngleGrid, got {type(brdf.grid).__name__}")
    s = np.asarray(brdf.signals)
    if s.dtype.kind != "f":
        raise SpectralError(f"{source}: signals must be float32/float64, got {s.dtype}")
    if s.shape[:-1] != brdf.grid.shape or s.ndim != len(brdf.grid.shape) + 1:
        raise SpectralError(f"{source}: signals shape {s.shape}, expected grid shape "
                            f"{brdf.grid.shape} + (N,)")
    _check_bands(brdf, s.shape[-1], source)
    if not np.all(np.isfinite(s)):
        raise SpectralError(f"{source}: signals contain {np.count_nonzero(~np.isfinite(s))} "
                            "NaN/inf values")
    _check_negative(s, source)
    if not (np.isfinite(brdf.calibration_scale) and brdf.calibration_scale > 0):
        raise SpectralError(f"{source}: calibration_scale must be > 0, "
                            f"got {brdf.calibration_scale}")
    if brdf.grid.kind == "isotropic3d" and not brdf.isotropic:
        raise SpectralError(f"{source}: an isotropic3d grid needs isotropic=True")
    if not isinstance(brdf.provenance, dict):
        raise SpectralError(f"{source}: provenance must be a dict")


def _check_bands(brdf, n: int, source: str) -> None:
    wl = np.asarray(brdf.band_wavelengths, float)
    H = np.asarray(brdf.H, float)
    centers = np.asarray(brdf.band_centers_nm, float)
    if wl.ndim != 1 or wl.size < 2 or np.any(np.diff(wl) <= 0):
        raise SpectralError(f"{source}: band_wavelengths must be 1-D strictly increasing")
    if H.shape != (n, wl.size):
        raise SpectralError(f"{source}: H shape {H.shape}, expected ({n}, {wl.size})")
    if centers.shape != (n,):
        raise SpectralError(f"{source}: band_centers_nm shape {centers.shape}, expected ({n},)")
    if not (np.all(np.isfinite(H)) and np.all(np.isfinite(centers))):
        raise SpectralError(f"{source}: H and band centres must be finite")


def _check_negative(s: np.ndarray, source: str) -> None:
    peak = float(np.max(np.abs(s))) if s.size else 0.0
    floor = -NEGATIVE_TOLERANCE * peak
    if s.size and s.min() < floor:
        raise SpectralError(f"{source}: signals go down to {s.min():g}, below the noise floor "
                            f"{floor:g} ({NEGATIVE_TOLERANCE:g} × peak {peak:g})")
