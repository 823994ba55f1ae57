"""Reader of Mitsuba's tensor file format (``.bsdf`` files of the RGL material database).

Layout (little endian): 12-byte magic ``"tensor_file\\0"``, 2-byte version, uint32 field
count, then per field: uint16 name length, name, uint16 ndim, uint8 dtype, uint64 byte
offset, ndim × uint64 shape. Mitsuba: src/core/tensor.cpp.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from spectral.core.errors import SpectralError

MAGIC = b"tensor_file\x00"
#: Mitsuba Struct::Type codes -> numpy dtypes
DTYPES = {1: "<u1", 2: "<i1", 3: "<u2", 4: "<i2", 5: "<u4", 6: "<i4", 7: "<u8", 8: "<i8",
          9: "<f2", 10: "<f4", 11: "<f8"}


def read_tensor_file(path) -> dict[str, np.ndarray]:
    """Fields of a tensor file as read-only arrays; SpectralError names file and reason."""
    path = Path(path)
    data = path.read_bytes()
    if len(data) < 18:
        raise SpectralError(f"{path}: not a tensor file: {len(data)} bytes, truncated?")
    if data[:12] != MAGIC:
        raise SpectralError(f"{path}: not a tensor file: bad magic {data[:12]!r}")
    (n_fields,) = struct.unpack_from("<I", data, 14)
    fields, pos = {}, 18
    try:
        for _ in range(n_fields):
            name, pos = _field(data, pos, fields, path)
    except struct.error as exc:
        raise SpectralError(f"{path}: tensor file header truncated ({exc})") from exc
    return fields


def _field(data: bytes, pos: int, fields: dict, path: Path):
    (n,) = struct.unpack_from("<H", data, pos)
    name = data[pos + 2:pos + 2 + n].decode("utf-8", "replace")
    pos += 2 + n
    ndim, dtype, offset = struct.unpack_from("<HBQ", data, pos)
    pos += 11
    shape = struct.unpack_from(f"<{ndim}Q", data, pos)
    pos += 8 * ndim
    if dtype not in DTYPES:
        raise SpectralError(f"{path}: field {name!r} has unknown dtype code {dtype}")
    count = int(np.prod(shape)) if ndim else 1
    dt = np.dtype(DTYPES[dtype])
    if offset + count * dt.itemsize > len(data):
        raise SpectralError(f"{path}: field {name!r} runs past the end of the file (truncated)")
    fields[name] = np.frombuffer(data, dt, count, offset).reshape(shape)
    return name, pos
