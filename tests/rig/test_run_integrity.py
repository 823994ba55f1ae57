"""Run-directory integrity on the hardware code path (`measure --config rig.toml`), against
the pty simulators standing in for the devices on the configured ports: one run directory
holds one plan, instrument, sample and configuration; a run that died before its first step
is recognised and can be discarded; one process at a time; pre-flight before any motion."""

from __future__ import annotations

import pytest

from app.cli import main
from rig.journal import Journal
from tests.rig.conftest import spectro_rig


class Stop(Exception):
    """The operator stops the run (stands in for kill -9 between two steps)."""


@pytest.fixture
def rig(tmp_path, monkeypatch):
    """(rig.toml path, operator) with the pty simulators on the configured ports;
    ``operator.stop_after = n`` makes the n+1-th target prompt stop the process."""
    yield from spectro_rig(tmp_path, monkeypatch, stop=Stop)


def hw(cfg, run_dir, out, step="45", *extra):
    return ["measure", "--config", str(cfg), "--instrument", "spectroradiometer",
            "--symmetry", "isotropic", "--white-every", "3", "--run-dir", str(run_dir),
            "--step", step, "--out", str(out), *extra]


def stopped_after(cfg, operator, run_dir, out, n=3):
    operator.stop_after = n
    assert main(hw(cfg, run_dir, out)) != 0
    operator.stop_after, operator.prompts = None, 0
    with Journal(run_dir) as j:
        assert j.done_steps() == set(range(n))


def test_another_plan_in_the_run_directory_is_refused(rig, tmp_path, capsys):
    cfg, operator = rig
    run_dir = tmp_path / "R"
    stopped_after(cfg, operator, run_dir, tmp_path / "a.h5")
    capsys.readouterr()
    assert main(hw(cfg, run_dir, tmp_path / "b.h5", "30")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "plan differs" in err[0] and "New run directory" in err[0]
    with Journal(run_dir) as j:
        assert j.done_steps() == {0, 1, 2}
    assert operator.prompts == 0                       # refused before any motion
    assert main(hw(cfg, run_dir, tmp_path / "a.h5")) == 0        # plan A, unchanged, completes
    with Journal(run_dir) as j:
        steps = j.steps()
    assert [s[0] for s in steps] == list(range(len(steps)))


@pytest.mark.parametrize("change, differs", [
    (["--instrument", "camera"], "instrument"),
    (["--sample", "B"], "sample"),
    ("[camera]\ngain_e_per_dn = 5.0\n", "[camera]"),
])
def test_another_instrument_sample_or_configuration_is_refused(rig, tmp_path, capsys,
                                                               change, differs):
    cfg, operator = rig
    run_dir = tmp_path / "R"
    operator.stop_after = 3
    assert main(hw(cfg, run_dir, tmp_path / "a.h5") + ["--sample", "A"]) != 0
    operator.stop_after, operator.prompts = None, 0
    capsys.readouterr()
    argv = hw(cfg, run_dir, tmp_path / "a.h5") + ["--sample", "A"]
    if isinstance(change, str):
        cfg.write_text(cfg.read_text() + change)
    else:
        argv += change
    if "--instrument" in change:
        argv.remove("spectroradiometer")
        argv.remove("--instrument")
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and differs in err[0] and f"--resume {run_dir}" in err[0]
    assert "--run-dir" in err[0] and operator.prompts == 0


def test_hardware_run_resumes_from_its_directory_alone(rig, tmp_path):
    cfg, operator = rig
    run_dir = tmp_path / "R"
    stopped_after(cfg, operator, run_dir, tmp_path / "a.h5")
    assert main(["measure", "--resume", str(run_dir)]) == 0
    assert (tmp_path / "a.h5").is_file()
    assert main(["measure", "--resume", str(run_dir), "--out", str(tmp_path / "c.h5")]) == 0
    assert operator.prompts > 0 and (tmp_path / "c.h5").is_file()


def unstarted(run_dir, how):
    """A run directory as a kill in the start-up window leaves it."""
    run_dir.mkdir()
    if how == "empty":
        (run_dir / "journal.sqlite").write_bytes(b"")
        return
    Journal(run_dir).close()                          # created, killed before the binding
    if how == "garbage-wal":
        (run_dir / "journal.sqlite-wal").write_bytes(b"\x13garbage" * 100)


@pytest.mark.parametrize("how", ["created", "empty", "garbage-wal"])
def test_a_run_that_died_before_its_first_step_is_recognised_and_discarded(
        tmp_path, capsys, how):
    run_dir = tmp_path / "R"
    unstarted(run_dir, how)
    assert main(["measure", "--resume", str(run_dir)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "before its first step" in err[0] and "--discard" in err[0]
    assert main(["measure", "--discard", str(run_dir)]) == 0
    assert not run_dir.exists()


def test_a_start_replaces_a_run_that_measured_nothing(rig, tmp_path, capsys):
    cfg, _ = rig
    run_dir = tmp_path / "R"
    unstarted(run_dir, "garbage-wal")
    assert main(hw(cfg, run_dir, tmp_path / "a.h5")) == 0
    assert "started afresh" in capsys.readouterr().err
    unstarted(tmp_path / "S", "created")
    assert main(["measure", "--simulate", "--step", "45", "--bands", "1", "--run-dir",
                 str(tmp_path / "S"), "--out", str(tmp_path / "s.h5")]) == 0


def test_discard_never_removes_measured_steps(rig, tmp_path, capsys):
    cfg, operator = rig
    run_dir = tmp_path / "R"
    stopped_after(cfg, operator, run_dir, tmp_path / "a.h5")
    capsys.readouterr()
    assert main(["measure", "--discard", str(run_dir)]) == 2
    assert "3 measured step(s)" in capsys.readouterr().err
    assert (run_dir / "journal.sqlite").is_file()


LOCK_HOLDER = """
import sys, time
from rig.rundir import RunLock
RunLock(sys.argv[1]).acquire()
print("locked", flush=True)
time.sleep(600)
"""


def test_a_second_process_on_the_run_directory_is_refused(rig, tmp_path, capsys):
    import os
    import subprocess
    import sys

    cfg, operator = rig
    run_dir = tmp_path / "R"
    stopped_after(cfg, operator, run_dir, tmp_path / "a.h5")
    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    other = subprocess.Popen([sys.executable, "-c", LOCK_HOLDER, str(run_dir)], env=env,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout.readline().strip() == "locked"
        capsys.readouterr()
        for argv in (["measure", "--resume", str(run_dir)], hw(cfg, run_dir, tmp_path / "a.h5")):
            assert main(argv) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and "in use by another process" in err[0]
            assert f"pid {other.pid}" in err[0]
        assert operator.prompts == 0
    finally:
        other.kill()                                   # kill -9: the OS drops the lock
        other.wait()
    assert main(["measure", "--resume", str(run_dir)]) == 0


def read_only_dir(tmp_path):
    """A folder this process cannot write (root writes through permission bits: /sys)."""
    import os

    if os.geteuid() != 0:
        d = tmp_path / "ro"
        d.mkdir(mode=0o555)
        return d
    return __import__("pathlib").Path("/sys/kernel")


def test_a_read_only_out_folder_is_refused_before_any_motion(rig, tmp_path, capsys):
    cfg, operator = rig
    out = read_only_dir(tmp_path) / "x.h5"
    assert main(hw(cfg, tmp_path / "R", out)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out folder" in err[0] and "cannot be written" in err[0]
    assert operator.prompts == 0 and not (tmp_path / "R" / "journal.sqlite").exists()
    argv = hw(cfg, tmp_path / "R", out)                      # default run dir: <out>.run
    del argv[argv.index("--run-dir"):argv.index("--run-dir") + 2]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot be created" in err[0] and "--out" in err[0]
    assert operator.prompts == 0


def test_an_out_folder_lost_during_the_run_says_how_to_recover(rig, tmp_path, capsys):
    import shutil

    cfg, operator = rig
    folder, run_dir = tmp_path / "out", tmp_path / "R"
    folder.mkdir()
    original = type(operator).__call__

    def lose_folder(self, prompt):
        if folder.is_dir():
            shutil.rmtree(folder)
            folder.write_text("a file now")            # the folder is gone at save time
        return original(self, prompt)

    type(operator).__call__ = lose_folder
    assert main(hw(cfg, run_dir, folder / "a.h5")) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert f"--resume {run_dir} --out" in err and "kept" in err
    type(operator).__call__ = original
    assert main(["measure", "--resume", str(run_dir), "--out", str(tmp_path / "b.h5")]) == 0
    assert (tmp_path / "b.h5").is_file()


def test_a_plan_outside_the_stage_limits_is_refused():
    from rig.errors import OperatorError
    from rig.kinematics import RigGeometry
    from rig.ordering import order_plan
    from rig.plan import build_plan, make_grid
    from rig.preflight import check_limits

    plan = order_plan(build_plan(make_grid(45.0, isotropic=True), (0,), white_every=3))
    check_limits(plan, RigGeometry())
    narrow = RigGeometry({**RigGeometry().limits_deg, "arm": (10.0, 60.0)})
    with pytest.raises(OperatorError, match="outside the stage limits"):
        check_limits(plan, narrow)


def test_two_measure_processes_on_one_run_the_second_refuses(tmp_path, capsys):
    """A real second process: `measure --simulate` running in a child (slowed so it is
    still measuring), `measure --resume` of the same directory here."""
    import os
    import signal
    import subprocess
    import sys
    import time

    run_dir = tmp_path / "R"
    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    child = subprocess.Popen([sys.executable, "-m", "app.cli", "measure", "--simulate",
                              "--step", "45", "--bands", "1", "--accel", "2", "--run-dir",
                              str(run_dir), "--out", str(tmp_path / "x.h5")], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(6000):              # until the child holds the lock and is bound
            lock = run_dir / "lock"
            if lock.is_file() and lock.read_text().strip() == str(child.pid) and \
                    (run_dir / "journal.sqlite").is_file():
                with Journal(run_dir) as j:
                    if j.meta("plan") is not None:
                        break
            assert child.poll() is None, "the child finished before the check"
            time.sleep(0.01)
        capsys.readouterr()
        assert main(["measure", "--resume", str(run_dir)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"in use by another process (pid {child.pid})" in err[0]
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    from rig.rundir import RunLock

    RunLock(run_dir).acquire().release()                         # the lock died with it


def test_too_little_free_space_is_refused_before_any_motion(rig, tmp_path, capsys,
                                                             monkeypatch):
    import shutil
    from collections import namedtuple

    cfg, operator = rig
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage(10**6, 10**6 - 1000, 1000))
    assert main(hw(cfg, tmp_path / "R", tmp_path / "a.h5")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not enough free space" in err[0] and "MB" in err[0]
    assert "0.0 MB free" in err[0] and operator.prompts == 0


def test_a_silent_stage_controller_is_refused_before_any_motion(rig, tmp_path, capsys):
    import os
    import re

    cfg, operator = rig
    master, slave = os.openpty()                       # a port with nothing behind it
    try:
        silent = os.ttyname(slave)
        cfg.write_text(re.sub(r'(\[stages.light\]\nport = )"[^"]*"', rf'\1"{silent}"',
                              cfg.read_text()))
        assert main(hw(cfg, tmp_path / "R", tmp_path / "a.h5")) == 2
    finally:
        os.close(master)
        os.close(slave)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"light stage controller on {silent} does not answer" in err[0]
    assert operator.prompts == 0 and not (tmp_path / "R" / "journal.sqlite").exists()


def test_a_wiped_journal_beside_measured_files_is_never_cleared(tmp_path, capsys):
    """An empty journal reads as 'stopped before its first step' only when the directory holds
    nothing measured: beside frames or darks it was wiped, and no command removes them."""
    out = tmp_path / "a.h5"
    assert main(["measure", "--simulate", "--sample", "red-satin", "--step", "45", "--seed", "1",
                 "--out", str(out)]) == 0
    run_dir = tmp_path / "a.h5.run"
    measured = sorted(p.name for p in (run_dir / "darks").glob("*.npy"))
    assert measured
    for extra in ("journal.sqlite-wal", "journal.sqlite-shm"):
        (run_dir / extra).unlink(missing_ok=True)
    (run_dir / "journal.sqlite").write_bytes(b"")
    capsys.readouterr()
    for argv in (["--resume", str(run_dir)], ["--discard", str(run_dir)],
                 ["--simulate", "--sample", "red-satin", "--step", "45", "--run-dir", str(run_dir),
                  "--out", str(tmp_path / "b.h5")]):
        assert main(["measure", *argv]) == 2
        err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("error:")]
        assert len(err) == 1 and "wiped or damaged" in err[0] and "Nothing was removed" in err[0]
        assert sorted(p.name for p in (run_dir / "darks").glob("*.npy")) == measured
