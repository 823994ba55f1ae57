"""The acquisition journal: SQLite in WAL mode, one transaction per plan step.

A run directory holds ``journal.sqlite`` (this module) and the image store
(:mod:`rig.store`). A step counts as done exactly when its row is committed; its
samples, dark frames and image files are written *before* that commit (files by
atomic rename), so a crash, ``kill -9`` or power loss at any instant leaves either the
whole step or none of it: at most the step in progress is lost, and resume redoes it.
``synchronous=FULL`` makes the commit durable on power loss, not only on process death.

Tables
------
meta(key, value)                 JSON values: plan, config, run spec, seed, created
steps(step, pose, t_start, t_end, state)          one row per completed step
samples(step, band, pose, signal, var, exposures, n_saturated, timestamp, images)
darks(epoch, k, level, file)     dark frames (level: ROI mean, DN), epoch = white step
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from rig.errors import RigError

JOURNAL_NAME = "journal.sqlite"
SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS steps (
    step INTEGER PRIMARY KEY, pose INTEGER NOT NULL, t_start REAL, t_end REAL,
    state TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS samples (
    step INTEGER NOT NULL, band INTEGER NOT NULL, pose INTEGER NOT NULL, signal REAL,
    var REAL, exposures TEXT NOT NULL, n_saturated INTEGER NOT NULL, timestamp REAL,
    images TEXT, PRIMARY KEY (step, band));
CREATE TABLE IF NOT EXISTS darks (
    epoch INTEGER NOT NULL, k INTEGER NOT NULL, level REAL NOT NULL, file TEXT,
    PRIMARY KEY (epoch, k));
"""


@dataclass(frozen=True)
class Sample:
    """One band at one step: ROI signal rate (DN/s per unit exposure), its variance and
    the exposures (ladder indices) of the bracket."""

    step: int
    band: int
    pose: int
    signal: float
    var: float
    exposures: tuple[int, ...]
    n_saturated: int
    timestamp: float
    images: tuple[str, ...] = ()


@dataclass(frozen=True)
class Dark:
    epoch: int
    k: int
    level: float
    file: str | None


class Journal:
    """Open (or create) the journal of a run directory.

    Parameters
    ----------
    run_dir : directory of the run (created if missing)
    """

    def __init__(self, run_dir: str | Path):
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.path = self.run_dir / JOURNAL_NAME
        try:
            self.db = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=FULL")
            self.db.executescript(_SCHEMA)
        except sqlite3.DatabaseError as exc:
            raise RigError(f"cannot open journal {self.path}: {exc}") from exc

    def close(self) -> None:
        self.db.close()

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @contextlib.contextmanager
    def _writing(self):
        """A write transaction whose refusal by the disk (full, read-only, I/O error) is
        one :class:`rig.errors.StorageError`; SQLite has rolled the transaction back, so
        the journal holds what it held before."""
        from rig.storage import from_sqlite_error

        try:
            with self.db:
                yield
        except sqlite3.OperationalError as exc:
            fault = from_sqlite_error(exc, self.path)
            if fault is None:
                raise
            raise fault from exc

    # -- run description ---------------------------------------------------------------
    def set_meta(self, **items) -> None:
        with self._writing():
            self.db.execute("BEGIN")
            self.db.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                                [(k, json.dumps(v)) for k, v in items.items()])

    def bind(self, **items) -> None:
        """Replace the whole run description by ``items`` in one transaction (a new run, or
        one that died before its first step: nothing measured refers to the old one).

        Raises
        ------
        RigError
            The journal already holds a committed step.
        """
        with self._writing():
            self.db.execute("BEGIN IMMEDIATE")
            if self.db.execute("SELECT 1 FROM steps LIMIT 1").fetchone() is not None:
                raise RigError(f"{self.path} already holds measured steps: not re-bound")
            self.db.execute("DELETE FROM meta")
            self.db.executemany("INSERT INTO meta VALUES (?, ?)",
                                [(k, json.dumps(v)) for k, v in items.items()])

    def meta(self, key: str, default=None):
        row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return default if row is None else json.loads(row[0])

    # -- steps -------------------------------------------------------------------------
    def commit_step(self, step: int, pose: int, samples: Iterable[Sample],
                    darks: Iterable[Dark] = (), *, t_start: float, t_end: float,
                    state: dict) -> None:
        """Record a completed step atomically: its samples, the darks it took, its end state.

        Raises
        ------
        RigError
            The step is already recorded (a duplicate would mean the resume logic is wrong).
        StorageError
            The disk refused the write (full, read-only): nothing of the step is recorded.
        """
        try:
            with self._writing():
                self.db.execute("BEGIN IMMEDIATE")
                self.db.execute("INSERT INTO steps VALUES (?, ?, ?, ?, ?)",
                                (step, pose, t_start, t_end, json.dumps(state)))
                self.db.executemany(
                    "INSERT INTO samples VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    [(s.step, s.band, s.pose, s.signal, s.var, json.dumps(list(s.exposures)),
                      s.n_saturated, s.timestamp, json.dumps(list(s.images))) for s in samples])
                self.db.executemany("INSERT INTO darks VALUES (?, ?, ?, ?)",
                                    [(d.epoch, d.k, d.level, d.file) for d in darks])
        except sqlite3.IntegrityError as exc:
            raise RigError(f"step {step} is already in the journal {self.path}: {exc}") from exc

    def has_step(self, step: int) -> bool:
        """True when step ``step`` is committed (what is done is what the journal holds)."""
        return self.db.execute("SELECT 1 FROM steps WHERE step = ?", (step,)).fetchone() \
            is not None

    def done_steps(self) -> set[int]:
        return {r[0] for r in self.db.execute("SELECT step FROM steps")}

    def last_state(self) -> dict | None:
        """End state of the latest committed step (stages, filter, clock, exposure memory)."""
        row = self.db.execute("SELECT state FROM steps ORDER BY step DESC LIMIT 1").fetchone()
        return None if row is None else json.loads(row[0])

    def samples(self) -> list[Sample]:
        rows = self.db.execute("SELECT * FROM samples ORDER BY step, band").fetchall()
        return [Sample(r[0], r[1], r[2], r[3], r[4], tuple(json.loads(r[5])), r[6], r[7],
                       tuple(json.loads(r[8] or "[]"))) for r in rows]

    def steps(self) -> list[tuple[int, int, float, float]]:
        q = "SELECT step, pose, t_start, t_end FROM steps ORDER BY step"
        return self.db.execute(q).fetchall()

    def darks(self, epoch: int | None = None) -> list[Dark]:
        q, args = "SELECT * FROM darks", ()
        if epoch is not None:
            q, args = q + " WHERE epoch = ?", (epoch,)
        return [Dark(*r) for r in self.db.execute(q + " ORDER BY epoch, k", args)]


def find_journal(path: str | Path) -> Path:
    """The run directory of ``path`` (the directory itself or its ``journal.sqlite``)."""
    p = Path(path)
    run_dir = p.parent if p.name == JOURNAL_NAME else p
    if not (run_dir / JOURNAL_NAME).is_file():
        raise RigError(f"no acquisition journal at {p} (expected {run_dir / JOURNAL_NAME})")
    return run_dir
