"""Storage faults of a run directory: a full disk, a read-only file system, an I/O error.

A measurement writes in two places: the journal commit (:mod:`rig.journal`, SQLite) and
the image store (:mod:`rig.store`, ``.npy`` by atomic rename). Both translate a refused
write into one :class:`rig.errors.StorageError` naming the file, the cause and the free
space, so the runner can stop cleanly instead of failing with a traceback. Nothing
committed is touched: SQLite rolls the failed transaction back, a half-written image
is only ever a ``.tmp`` file, and a resume redoes the step in progress.
"""

from __future__ import annotations

import errno
import shutil
import sqlite3
from pathlib import Path

from rig.errors import StorageError

#: errno values of a file system that refuses writes, by reason
_ERRNO_REASONS = {errno.ENOSPC: "full", errno.EDQUOT: "full", errno.EFBIG: "full",
                  errno.EROFS: "read-only", errno.EACCES: "read-only", errno.EPERM: "read-only",
                  errno.EIO: "io"}
#: SQLite primary result codes (``sqlite_errorcode & 0xFF``) of a refused write
_SQLITE_REASONS = {13: "full",        # SQLITE_FULL
                   8: "read-only",    # SQLITE_READONLY
                   10: "io",          # SQLITE_IOERR
                   14: "io"}          # SQLITE_CANTOPEN (no room for the -wal / -shm file)
_WORDS = {"full": "no space left on device", "read-only": "read-only file system",
          "io": "input/output error"}


def free_bytes(path: str | Path) -> int | None:
    """Free space (bytes) of the file system holding ``path`` (or its nearest existing
    parent); None when it cannot be read."""
    p = Path(path)
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        return int(shutil.disk_usage(p).free)
    except OSError:
        return None


def megabytes(n: int | None) -> str:
    """``n`` bytes as "1.2 MB" ("unknown" for None)."""
    return "unknown" if n is None else f"{n / 1e6:.1f} MB"


def storage_error(path: str | Path, reason: str) -> StorageError:
    """The :class:`StorageError` of a refused write of ``path`` (reason: full, read-only, io)."""
    free = free_bytes(path)
    return StorageError(f"cannot write {path}: {_WORDS.get(reason, reason)} "
                        f"({megabytes(free)} free)",
                        path=str(path), reason=reason, free_bytes=free)


def from_os_error(exc: OSError, path: str | Path) -> StorageError | None:
    """The StorageError of an OSError from a write, or None when it is not a storage fault."""
    reason = _ERRNO_REASONS.get(exc.errno)
    return None if reason is None else storage_error(path, reason)


def from_sqlite_error(exc: sqlite3.Error, path: str | Path) -> StorageError | None:
    """The StorageError of a failed SQLite write, or None when it is not a storage fault
    (a constraint, a damaged file: those keep their own messages)."""
    code = getattr(exc, "sqlite_errorcode", None)
    reason = None if code is None else _SQLITE_REASONS.get(code & 0xFF)
    return None if reason is None else storage_error(path, reason)


def stop_message(exc: StorageError, run_dir: str | Path, steps_done: int,
                 steps_total: int) -> str:
    """One line for the operator: what failed, the free space, what is kept, what to do."""
    fix = {"full": "free some space on that disk",
           "read-only": "make the file system writable again (remount it read-write)",
           "io": "check the disk"}.get(exc.reason, "fix the disk")
    return (f"storage fault in the run directory {run_dir}: {exc}; the {steps_done} of "
            f"{steps_total} steps journalled are kept: {fix}, then resume")
