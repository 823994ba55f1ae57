"""Checking a journal before it is continued or reduced: a damaged or tampered run
directory is one line naming what is wrong, never a traceback in the middle of a run.

:func:`check_journal` reads the whole journal once (SQLite's own ``quick_check`` first)
and verifies what a resume and a reduction rely on:

- meta: ``plan`` and ``config`` present and buildable, ``instrument`` known, a
  simulated run's ``simulation`` settings complete;
- steps: indices of the plan, each end state a table with the run clock ``t``, the
  ``stage`` angles and (camera) the filter, exposure memory and dark epoch;
- samples: every committed step holds one row per band, signals and variances finite;
- files: every stored image the journal names, and (to continue) every dark frame, exists
  in the run directory.
"""

from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path

from rig.errors import RigError
from rig.instrument import INSTRUMENTS
from rig.journal import JOURNAL_NAME
from rig.kinematics import AXES

#: keys of a simulated run's ``simulation`` meta (rig.simulate._sim_spec)
SIMULATION_KEYS = ("sample", "seed", "sensor_shape", "lamp_drift", "acceleration")
#: end-state keys the camera instrument restores (rig.camera_acquire)
CAMERA_STATE = {"filter": int, "k": dict, "epoch": int}


class JournalDamaged(RigError):
    """A journal that cannot be continued or reduced as it stands."""


def _fail(path: Path, what: str) -> JournalDamaged:
    return JournalDamaged(f"journal {path}: {what}; the run cannot be continued as it stands "
                          "(restore the run directory from a copy, or start a new run)")


def _read(db, path: Path):
    try:
        verdict = db.execute("PRAGMA quick_check").fetchone()[0]
        if verdict != "ok":
            raise _fail(path, f"SQLite integrity check failed ({verdict})")
        meta = dict(db.execute("SELECT key, value FROM meta").fetchall())
        steps = db.execute("SELECT step, pose, state FROM steps ORDER BY step").fetchall()
        samples = db.execute("SELECT step, band, signal, var, images FROM samples").fetchall()
        darks = db.execute("SELECT epoch, k, file FROM darks").fetchall()
    except sqlite3.DatabaseError as exc:
        raise _fail(path, f"unreadable ({exc})") from None
    try:
        meta = {k: json.loads(v) for k, v in meta.items()}
    except (TypeError, ValueError) as exc:
        raise _fail(path, f"a meta value is not JSON ({exc})") from None
    return meta, steps, samples, darks


def _check_meta(meta: dict, path: Path):
    from rig.config import config_from_dict
    from rig.plan import Plan

    for key in ("plan", "config"):
        if not isinstance(meta.get(key), dict):
            raise _fail(path, f"meta '{key}' is missing or not a table")
    try:
        plan = Plan.from_dict(meta["plan"])
    except Exception as exc:  # noqa: BLE001 - any defect of the stored plan is one line
        raise _fail(path, f"meta 'plan' is damaged ({type(exc).__name__}: {exc})") from None
    try:
        config_from_dict(meta["config"])
    except Exception as exc:  # noqa: BLE001
        raise _fail(path, f"meta 'config' is damaged ({exc})") from None
    instrument = meta.get("instrument", "camera")
    if instrument not in INSTRUMENTS:
        raise _fail(path, f"meta 'instrument' is {instrument!r}, not one of {list(INSTRUMENTS)}")
    sim = meta.get("simulation")
    if sim is not None:
        missing = [k for k in SIMULATION_KEYS if not isinstance(sim, dict) or k not in sim]
        if missing:
            raise _fail(path, f"meta 'simulation' lacks {missing}")
    return plan, instrument


def _check_state(step: int, text, instrument: str, path: Path) -> None:
    try:
        state = json.loads(text) if isinstance(text, str) else None
    except ValueError:
        state = None
    if not isinstance(state, dict):
        raise _fail(path, f"step {step} has no end state (got {text!r})")
    stage = state.get("stage")
    if not isinstance(state.get("t"), int | float) or not isinstance(stage, dict) or \
            any(not isinstance(stage.get(a), int | float) for a in AXES):
        raise _fail(path, f"step {step}: end state lacks the run clock 't' or the stage angles")
    if instrument == "camera":
        bad = [k for k, kind in CAMERA_STATE.items() if not isinstance(state.get(k), kind)]
        if bad:
            raise _fail(path, f"step {step}: end state lacks {bad}")


def _finite(v) -> bool:
    return isinstance(v, int | float) and math.isfinite(v)


def _check_rows(plan, steps, samples, darks, instrument: str, path: Path) -> None:
    n = len(plan.steps)
    for step, _pose, state in steps:
        if not 0 <= step < n:
            raise _fail(path, f"step {step} is not a step of the run's plan (0..{n - 1})")
        _check_state(step, state, instrument, path)
    counts: dict[int, int] = {}
    for step, band, signal, var, _images in samples:
        if not (_finite(signal) and _finite(var)):
            raise _fail(path, f"step {step} band {band}: signal {signal!r}, variance {var!r} "
                              "(finite numbers expected)")
        counts[step] = counts.get(step, 0) + 1
    for step, _pose, _state in steps:
        want = len(plan.steps[step].bands)
        if counts.get(step, 0) != want:
            raise _fail(path, f"step {step} holds {counts.get(step, 0)} sample rows, "
                              f"its plan step {want}")
    root = path.parent
    continuing = {s[0] for s in steps} != set(range(n))       # a complete run needs no darks
    names = [f for _e, _k, f in darks if f] if continuing else []
    for *_, images in samples:
        try:
            names += list(json.loads(images or "[]"))
        except ValueError:
            raise _fail(path, f"an image list is not JSON ({images!r})") from None
    missing = [f for f in names if not (root / str(f)).is_file()]
    if missing:
        raise _fail(path, f"{len(missing)} file(s) it names are missing from the run "
                          f"directory, e.g. {missing[0]}")


def check_journal(run_dir: str | Path) -> None:
    """Raise :class:`JournalDamaged` (one line) unless ``run_dir``'s journal can be
    continued, or (a complete run) reduced: its dark frames are then not needed."""
    path = Path(run_dir) / JOURNAL_NAME
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    except sqlite3.DatabaseError as exc:
        raise _fail(path, f"unreadable ({exc})") from None
    try:
        meta, steps, samples, darks = _read(db, path)
    finally:
        db.close()
    plan, instrument = _check_meta(meta, path)
    _check_rows(plan, steps, samples, darks, instrument, path)
