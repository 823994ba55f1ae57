"""Bounded reading of the small text files users give us (spectra, band sets).

A path given as an illuminant or a spectrum may be anything: ``/dev/zero`` (endless), a
FIFO (blocks), a directory, a multi-gigabyte file. Only regular files up to
:data:`MAX_TEXT_BYTES` are read; a UTF-8 byte-order mark is dropped (spreadsheet exports
start with one, and it would make the first row unreadable).
"""

from __future__ import annotations

import json
from pathlib import Path

from spectral.core.errors import SpectralError

#: the largest spectrum/band text file read (a 1 nm table of 100 columns is ~1 MB)
MAX_TEXT_BYTES = 16 * 2**20


def read_small_text(path: str | Path, what: str = "file") -> str:
    """The text of ``path`` (UTF-8, BOM dropped) after checking it is a regular, small file.

    Raises
    ------
    SpectralError naming the file, for special files, oversize files, unreadable bytes.
    FileNotFoundError when the path does not exist.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such {what}")
    if not path.is_file():
        raise SpectralError(f"{path}: not a regular file (a directory, FIFO or device is refused)")
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_TEXT_BYTES + 1)
    except OSError as exc:
        raise SpectralError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    if len(raw) > MAX_TEXT_BYTES:
        raise SpectralError(f"{path}: larger than {MAX_TEXT_BYTES // 2**20} MiB: not a {what}")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SpectralError(f"{path}: not UTF-8 text (byte {exc.start})") from exc


def read_small_json(path: str | Path, what: str = "file"):
    """The parsed JSON of ``path`` (bounded as :func:`read_small_text`; deep nesting refused)."""
    text = read_small_text(path, what)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise SpectralError(f"{Path(path).name}: not valid JSON: {exc}") from exc
    except RecursionError as exc:
        raise SpectralError(f"{Path(path).name}: JSON nested too deeply") from exc
