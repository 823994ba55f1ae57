"""Guarded access to the objects of an HDF5 material file.

A material file is untrusted input: every dataset is checked to be a plain, contiguous or
chunked numeric dataset stored in the file itself (external storage and virtual datasets
could read any local file, a FIFO or ``/dev/zero``), of an expected dtype and of a declared
size below a limit *before* anything is read; every attribute is checked to be a scalar of
the expected kind. Each rejection names the file, the field and the expectation
(docs/formats.md, "Limits").
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from spectral.core.errors import SpectralError

#: default limit of one dataset's declared size; ``SPECTRACAD_MAX_MATERIAL_GB`` raises it
DEFAULT_MAX_GB = 4.0
#: longest text attribute read (provenance JSON, names), characters
MAX_TEXT_CHARS = 1_000_000
#: dtypes of measured values: float16 cannot hold a calibrated HDR signal (overflow to inf)
FLOAT_KINDS = ("float32", "float64")
NUMBER_KINDS = "fiu"


def max_bytes() -> int:
    """The dataset size limit in bytes (environment ``SPECTRACAD_MAX_MATERIAL_GB``)."""
    raw = os.environ.get("SPECTRACAD_MAX_MATERIAL_GB", "")
    try:
        gb = float(raw) if raw else DEFAULT_MAX_GB
    except ValueError:
        gb = DEFAULT_MAX_GB
    return int(max(gb, 0.0) * 2**30)


def dataset(group, name: str, path: Path, *, floats_only: bool = False) -> np.ndarray:
    """Read ``group[name]`` after checking kind, storage, dtype and declared size.

    Parameters
    ----------
    group : h5py.Group or File.
    name : the member's name.
    path : the file, for messages.
    floats_only : accept only float32/float64 (measured signals), else any real number type.

    Returns
    -------
    ndarray, the dataset's values (float64 for integer datasets).
    """
    import h5py

    field = f"{group.name.rstrip('/')}/{name}"
    if name not in group:
        raise SpectralError(f"{path}: missing dataset {field}")
    link = group.get(name, getlink=True)
    if not isinstance(link, h5py.HardLink):
        raise SpectralError(f"{path}: {field} is a {type(link).__name__}, expected a dataset "
                            "stored in this file (links are not followed)")
    ds = group[name]
    if not isinstance(ds, h5py.Dataset):
        raise SpectralError(f"{path}: {field} is a {type(ds).__name__}, expected a dataset")
    if ds.external or ds.is_virtual:
        raise SpectralError(f"{path}: {field} uses external or virtual storage, which is "
                            "refused (it could read other files)")
    _check_dtype(ds, field, path, floats_only)
    declared = int(np.prod(ds.shape, dtype=np.float64)) * ds.dtype.itemsize if ds.shape else 0
    if declared > max_bytes():
        raise SpectralError(f"{path}: {field} declares {ds.shape} = {declared / 2**30:.1f} GiB, "
                            f"over the limit of {max_bytes() / 2**30:.1f} GiB "
                            "(raise it with SPECTRACAD_MAX_MATERIAL_GB)")
    values = ds[()]
    return values if values.dtype.kind == "f" else values.astype(np.float64)


def _check_dtype(ds, field: str, path: Path, floats_only: bool) -> None:
    dt = ds.dtype
    if floats_only and dt.name not in FLOAT_KINDS:
        raise SpectralError(f"{path}: {field} has dtype {dt}, expected float32 or float64")
    if dt.kind not in NUMBER_KINDS or dt.fields is not None or dt.subdtype is not None:
        raise SpectralError(f"{path}: {field} has dtype {dt}, expected real numbers")


def attr_text(attrs, name: str, path: Path, default: str | None = None) -> str:
    """A scalar string attribute (bytes decoded), at most :data:`MAX_TEXT_CHARS` long."""
    if name not in attrs:
        if default is None:
            raise SpectralError(f"{path}: missing attribute {name}")
        return default
    value = _scalar(attrs, name, path)
    if isinstance(value, bytes):
        try:
            value = value.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise SpectralError(f"{path}: attribute {name} is not UTF-8 text") from exc
    if not isinstance(value, str):
        raise SpectralError(f"{path}: attribute {name} is {type(value).__name__}, expected text")
    if len(value) > MAX_TEXT_CHARS:
        raise SpectralError(f"{path}: attribute {name} is {len(value)} characters long, "
                            f"expected at most {MAX_TEXT_CHARS}")
    return value


def attr_number(attrs, name: str, path: Path) -> float:
    """A finite real scalar attribute (not an array, not a string, not a boolean)."""
    value = _scalar(attrs, name, path)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise SpectralError(f"{path}: attribute {name} is {type(value).__name__}, "
                            "expected a number")
    number = float(value)
    if not np.isfinite(number):
        raise SpectralError(f"{path}: attribute {name} is {number}, expected a finite number")
    return number


def attr_bool(attrs, name: str, path: Path) -> bool:
    """A boolean attribute, parsed strictly: HDF5 booleans or the integers 0 and 1.

    Strings are refused: ``bool("False")`` is True, which made a corrupted flag silently
    read as set.
    """
    value = _scalar(attrs, name, path)
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and int(value) in (0, 1):
        return bool(value)
    raise SpectralError(f"{path}: attribute {name} is {value!r}, expected a boolean "
                        "(True/False or 0/1)")


def attr_json_object(attrs, name: str, path: Path) -> dict:
    """A JSON-object text attribute (``{}`` when absent); deep nesting is refused."""
    text = attr_text(attrs, name, path, default="{}")
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SpectralError(f"{path}: attribute {name} is not valid JSON ({exc})") from exc
    except RecursionError as exc:
        raise SpectralError(f"{path}: attribute {name} is JSON nested too deeply") from exc
    if not isinstance(value, dict):
        raise SpectralError(f"{path}: attribute {name} must be a JSON object")
    return value


def _scalar(attrs, name: str, path: Path):
    if name not in attrs:
        raise SpectralError(f"{path}: missing attribute {name}")
    try:
        value = attrs[name]
    except (OSError, TypeError, ValueError) as exc:  # an unreadable or unsupported type
        raise SpectralError(f"{path}: attribute {name} cannot be read ({exc})") from exc
    if isinstance(value, np.ndarray):
        if value.shape not in ((), (1,)):
            raise SpectralError(f"{path}: attribute {name} is an array of shape "
                                f"{value.shape}, expected a single value")
        value = value.reshape(()).item() if value.dtype.kind != "O" else value.ravel()[0]
    if isinstance(value, np.generic):
        value = value.item() if not isinstance(value, np.bool_) else value
    return value
