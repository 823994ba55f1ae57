"""A tampered or damaged journal (deleted darks, missing plan or simulation keys, an empty
step state, a NULL signal, a truncated or overwritten SQLite file) stops `measure --resume`
with one line, never a traceback: a stopped run and a complete one (save only)."""

from __future__ import annotations

import json
import shutil
import sqlite3

import pytest

from app.cli import main
from rig.ordering import order_plan
from rig.plan import build_plan, make_grid
from rig.simulate import run_simulated
from tests.rig.conftest import stop_after


def _plan():
    return order_plan(build_plan(make_grid(45.0, isotropic=True), (0, 8), white_every=2))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """(stopped, complete) simulated runs of 'plastic' (pty simulators, real drivers)."""
    base = tmp_path_factory.mktemp("runs")
    stopped, complete = base / "stopped.run", base / "complete.run"
    assert run_simulated(_plan(), stopped, sample="plastic",
                         runner_hook=stop_after(3)).state == "aborted"
    assert run_simulated(_plan(), complete, sample="plastic").state == "done"
    return stopped, complete


def _sql(run_dir, statement):
    db = sqlite3.connect(run_dir / "journal.sqlite")
    with db:
        db.execute(statement)
    db.close()


def _simulation_without_seed(run_dir):
    db = sqlite3.connect(run_dir / "journal.sqlite")
    spec = json.loads(db.execute("SELECT value FROM meta WHERE key = 'simulation'").fetchone()[0])
    del spec["seed"]
    with db:
        db.execute("UPDATE meta SET value = ? WHERE key = 'simulation'", (json.dumps(spec),))
    db.close()


def _truncate(run_dir):
    path = run_dir / "journal.sqlite"
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 3])


def _overwrite(run_dir):
    path = run_dir / "journal.sqlite"
    path.write_bytes(b"\x5a" * path.stat().st_size)


TAMPERING = {
    "deleted dark files": lambda d: shutil.rmtree(d / "darks"),
    "missing plan": lambda d: _sql(d, "DELETE FROM meta WHERE key = 'plan'"),
    "missing config": lambda d: _sql(d, "DELETE FROM meta WHERE key = 'config'"),
    "plan not a plan": lambda d: _sql(d, "UPDATE meta SET value = '{\"grid\": 3}' "
                                         "WHERE key = 'plan'"),
    "simulation key missing": _simulation_without_seed,
    "empty step state": lambda d: _sql(d, "UPDATE steps SET state = '{}'"),
    "blank step state": lambda d: _sql(d, "UPDATE steps SET state = ''"),
    "NULL signal": lambda d: _sql(d, "UPDATE samples SET signal = NULL WHERE step = 1"),
    "deleted samples": lambda d: _sql(d, "DELETE FROM samples WHERE step = 2"),
    "truncated file": _truncate,
    "overwritten file": _overwrite,
}


@pytest.mark.parametrize("which", ["stopped", "complete"])
@pytest.mark.parametrize("how", sorted(TAMPERING))
def test_a_tampered_journal_is_one_line(runs, tmp_path, capsys, which, how):
    source = runs[0] if which == "stopped" else runs[1]
    run_dir = tmp_path / "R"
    shutil.copytree(source, run_dir)
    TAMPERING[how](run_dir)
    capsys.readouterr()
    code = main(["measure", "--resume", str(run_dir), "--out", str(tmp_path / "x.h5")])
    err = capsys.readouterr().err
    if which == "complete" and how == "deleted dark files":
        assert code == 0 and (tmp_path / "x.h5").is_file()     # darks only serve a resume
        return
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err
    assert "nothing was measured" not in err          # steps are there: never "discard it"
    assert not (tmp_path / "x.h5").exists()


def test_an_untouched_copy_resumes(runs, tmp_path):
    run_dir = tmp_path / "R"
    shutil.copytree(runs[0], run_dir)
    assert main(["measure", "--resume", str(run_dir), "--out", str(tmp_path / "x.h5")]) == 0
