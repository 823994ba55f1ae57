"""A run directory's integrity: what binds it to one run, who may write it, and its state.

A run directory holds one acquisition: one plan, one instrument, one sample and one rig
configuration (its digest). They are recorded in the journal's ``meta`` table in one
transaction (:meth:`rig.runner.Runner` at creation, before the first move), and every
start and resume compares them with what it is about to measure (:func:`check_binding`):
steps of two set-ups never share a journal.

Two processes never drive one run: :class:`RunLock` holds an exclusive ``flock`` on
``<run dir>/lock`` for as long as a process works on the run; the OS releases it when the
process dies (``kill -9`` included), so a stale lock cannot trap the operator.

A run that died before its first committed step (killed between the journal's creation
and the binding, an empty journal, a garbage WAL) holds nothing measured:
:func:`run_state` says ``"unstarted"``, a new start replaces it and
:func:`discard_run` (``spectracad measure --discard R``) removes it.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import shutil
import sqlite3
import threading
from pathlib import Path

from rig.errors import OperatorError, ResumeMismatch, RigError

LOCK_NAME = "lock"
JOURNAL_NAME = "journal.sqlite"

_held: dict[str, list] = {}              # realpath -> [file descriptor, count]
_held_guard = threading.Lock()


class RunInUse(OperatorError):
    """Another process holds the run directory's lock."""


class RunLock:
    """Exclusive OS-level lock of a run directory (``fcntl.flock`` on ``<run dir>/lock``).

    Re-entrant within one process (the command line takes it before its checks, the
    runner again around the run); a second process is refused at once with
    :class:`RunInUse`. Released by :meth:`release` or by the death of the process.
    """

    def __init__(self, run_dir: str | Path):
        self.run_dir = Path(run_dir)
        self._key: str | None = None

    def acquire(self) -> RunLock:
        try:
            self.run_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            reason = (exc.strerror or str(exc)).lower()
            raise OperatorError(f"the run directory {self.run_dir} cannot be created "
                                f"({reason}): choose another --out or --run-dir (nothing was "
                                "moved)") from None
        key = os.path.realpath(self.run_dir)
        with _held_guard:
            if key in _held:
                _held[key][1] += 1
                self._key = key
                return self
            fd = self._open_lock_file()
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                holder = _read_pid(fd)
                os.close(fd)
                if exc.errno in (errno.EWOULDBLOCK, errno.EACCES):
                    raise RunInUse(
                        f"{self.run_dir} is in use by another process{holder}: wait for it "
                        "to finish or stop it, then resume") from exc
                raise
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            _held[key] = [fd, 1]
            self._key = key
        return self

    def _open_lock_file(self) -> int:
        """The lock file's descriptor; a run directory that cannot be written (read-only
        file system, no permission) is one line saying its data are intact and how to go on."""
        try:
            return os.open(self.run_dir / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            if exc.errno not in (errno.EROFS, errno.EACCES, errno.EPERM):
                raise
            reason = (exc.strerror or str(exc)).lower()
            raise OperatorError(
                f"the run directory {self.run_dir} cannot be written ({reason}); what it "
                "holds is untouched: make it writable again (remount the file system "
                "read-write), or copy it to a writable disk (cp -a RUN_DIR NEW) and resume "
                "the copy (spectracad measure --resume NEW)") from None

    def release(self) -> None:
        if self._key is None:
            return
        with _held_guard:
            entry = _held.get(self._key)
            if entry is not None:
                entry[1] -= 1
                if entry[1] == 0:
                    del _held[self._key]
                    os.close(entry[0])            # closing the descriptor drops the flock
        self._key = None

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _read_pid(fd: int) -> str:
    try:
        pid = os.pread(fd, 32, 0).decode().strip()
    except OSError:
        return ""
    return f" (pid {pid})" if pid.isdigit() else ""


# -- binding ------------------------------------------------------------------------------------
def measurement_config(config: dict) -> dict:
    """The part of a ``RigConfig.to_dict()`` that changes what is measured: everything but
    the serial ports (a re-plugged USB adapter gets another name, measures the same)."""
    def strip(d):
        if isinstance(d, dict):
            return {k: strip(v) for k, v in d.items() if k != "port"}
        return d
    return strip(json.loads(json.dumps(config)))


def config_digest(config: dict) -> str:
    """SHA-256 (hex) of :func:`measurement_config` in canonical JSON."""
    text = json.dumps(measurement_config(config), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def binding_meta(*, plan: dict, instrument: str, sample: str, config: dict) -> dict:
    """The ``meta`` items that bind a run directory (written in one transaction)."""
    return {"plan": plan, "instrument": instrument, "sample": sample, "config": config,
            "config_digest": config_digest(config)}


def config_differences(recorded: dict, current: dict) -> list[str]:
    """The ``[sections]`` in which two configurations differ (ports not counted)."""
    a, b = measurement_config(recorded or {}), measurement_config(current)
    return [f"[{k}]" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]


def check_binding(journal, *, plan, instrument: str, sample: str | None,
                  config: dict) -> None:
    """Refuse (:class:`ResumeMismatch`, one line) a start or resume whose plan, instrument,
    sample (None: not checked) or configuration differs from the journal's binding."""
    from rig.resume import check_resume

    check_resume(journal, plan=plan, sample=sample, instrument=instrument)
    recorded = journal.meta("config_digest") or config_digest(journal.meta("config") or {})
    if recorded != config_digest(config):
        differs = config_differences(journal.meta("config") or {}, config)
        raise ResumeMismatch(
            f"This run was measured with another rig configuration "
            f"({', '.join(differs) or 'digest'} differ{'s' if len(differs) == 1 else ''}). "
            "Continue with the run's own configuration or start a new run.",
            field="config", recorded=recorded, current=config_digest(config))


# -- state ---------------------------------------------------------------------------------------
def run_state(run_dir: str | Path) -> tuple[str, int]:
    """(state, committed steps) of ``run_dir``.

    state: ``"none"`` (no journal), ``"unbound"`` (a journal without binding nor step: the
    run died between the journal's creation and its binding, or the file is empty),
    ``"bound"`` (a run that can be resumed; with 0 steps it measured nothing yet).

    Raises
    ------
    RigError
        The journal cannot be read (truncated, overwritten): one line naming the file.
    """
    path = Path(run_dir) / JOURNAL_NAME
    if not path.is_file():
        return "none", 0
    if path.stat().st_size == 0:
        return _unbound(run_dir), 0
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master")}
            plan = (db.execute("SELECT 1 FROM meta WHERE key = 'plan'").fetchone()
                    if "meta" in tables else None)
            n = db.execute("SELECT COUNT(*) FROM steps").fetchone()[0] if "steps" in tables else 0
        finally:
            db.close()
    except sqlite3.DatabaseError as exc:
        raise RigError(f"journal {path} is damaged ({exc}): its steps cannot be read; move "
                       f"{Path(run_dir)} aside and start a new run") from None
    return ("bound" if plan is not None or n else _unbound(run_dir)), int(n)


def _unbound(run_dir) -> str:
    """``"unbound"`` for a journal without binding or step, unless the directory holds
    measured files: the binding is written before the first move, so frames or darks beside
    an unbound journal mean the journal was wiped or damaged, and nothing may be cleared."""
    measured = [p for sub in ("images", "darks") for p in (Path(run_dir) / sub).glob("*.npy")]
    if measured:
        raise RigError(f"journal {Path(run_dir) / JOURNAL_NAME} records no run, but {run_dir} "
                       f"holds {len(measured)} measured image files: the journal was wiped or "
                       f"damaged. Nothing was removed; move {run_dir} aside (its images are "
                       "kept) and start a new run")
    return "unbound"


def clear_unstarted(run_dir: str | Path) -> None:
    """Empty a run directory that measured nothing (the caller holds its lock, which
    stays: removing the lock file would let a second process lock a new one)."""
    for p in Path(run_dir).iterdir():
        if p.name == LOCK_NAME:
            continue
        shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()


def unstarted_message(run_dir) -> str:
    return (f"{run_dir} holds a run that stopped before its first step (nothing was "
            "measured): start it again with its original command, or remove it with "
            f"spectracad measure --discard {run_dir}")


def discard_run(run_dir: str | Path) -> str:
    """Remove a run directory that holds nothing measured; returns a one-line report.

    Raises
    ------
    OperatorError
        The directory holds committed steps (never deleted by a command), or another
        process uses it.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise OperatorError(f"{run_dir}: no such run directory")
    with RunLock(run_dir):
        state, n = run_state(run_dir)
        if n:
            raise OperatorError(f"{run_dir} holds {n} measured step(s): continue it with "
                                f"spectracad measure --resume {run_dir} (a run with data is "
                                "never discarded by a command)")
        shutil.rmtree(run_dir)
    return f"removed {run_dir} (a run that had measured nothing)"
