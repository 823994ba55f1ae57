"""Image store of a run: one ``.npy`` file per frame-set, written atomically.

Why files and not one HDF5 file: a process killed in the middle of an HDF5 write can
leave the whole file unreadable; an ``.npy`` written to a temporary name, fsynced and
renamed is either absent or complete, and the journal (:mod:`rig.journal`) only ever
names files that were complete before its commit. Memory stays bounded: each frame set
is written as soon as it is taken and never kept.

Layout: ``<run>/images/s<step:06d>_b<band:02d>_k<k:+03d>.npy`` (raw uint16 frame of a
bracket) and ``<run>/darks/e<epoch:06d>_k<k:+03d>.npy``. Files of a step that was never
committed are orphans: :meth:`ImageStore.discard_uncommitted` removes them on resume.
"""

from __future__ import annotations

import contextlib
import os
import re
from pathlib import Path

import numpy as np

_STEP_FILE = re.compile(r"^s(\d{6})_")


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, array: np.ndarray) -> Path:
    """Write ``array`` as ``.npy`` at ``path`` so that it is never seen half-written.

    Raises
    ------
    StorageError
        The disk refused the write (full, read-only, I/O error); the temporary file is
        removed (its space is given back) and ``path`` is untouched.
    """
    from rig.storage import from_os_error

    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as f:
            np.save(f, np.asarray(array), allow_pickle=False)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        fault = from_os_error(exc, path)
        if fault is None:
            raise
        raise fault from exc
    return path


class ImageStore:
    """Frames and darks of a run directory (see module docstring)."""

    def __init__(self, run_dir: str | Path):
        self.root = Path(run_dir)
        self.images = self.root / "images"
        self.dark_dir = self.root / "darks"
        self.images.mkdir(parents=True, exist_ok=True)
        self.dark_dir.mkdir(parents=True, exist_ok=True)

    def frame_name(self, step: int, band: int, k: int) -> str:
        return f"images/s{step:06d}_b{band:02d}_k{k:+03d}.npy"

    def dark_name(self, epoch: int, k: int) -> str:
        return f"darks/e{epoch:06d}_k{k:+03d}.npy"

    def put(self, name: str, array: np.ndarray) -> str:
        """Store ``array`` under ``name`` (relative to the run directory); returns the name."""
        write_atomic(self.root / name, array)
        return name

    def get(self, name: str, mmap: bool = True) -> np.ndarray:
        """Load a stored array (memory-mapped by default: reading a BTF stays bounded)."""
        return np.load(self.root / name, mmap_mode="r" if mmap else None, allow_pickle=False)

    def discard_uncommitted(self, done_steps: set[int], dark_files: set[str]) -> int:
        """Remove temporary files, frames of steps not in ``done_steps`` and darks not in
        ``dark_files`` (names relative to the run directory); returns how many were removed."""
        removed = 0
        for p in list(self.images.iterdir()) + list(self.dark_dir.iterdir()):
            rel = f"{p.parent.name}/{p.name}"
            m = _STEP_FILE.match(p.name)
            orphan = p.name.endswith(".tmp") or (
                (int(m.group(1)) not in done_steps) if m else rel not in dark_files)
            if orphan:
                p.unlink()
                removed += 1
        return removed
