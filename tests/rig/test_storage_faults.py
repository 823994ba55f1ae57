"""Storage faults of a run (issue 14) on real file systems: a run directory on a 2 MB tmpfs
that fills during the run, a resume while it is still full, a read-only run directory, a
material file on a full disk, a corrupted journal. Each ends in one line (exit 2), keeps
what was journalled, and the run completes once the disk is fixed. The simulated rig runs
as a real ``spectracad measure`` process; the hardware code path runs in process against
the pty simulators. Mounting needs root."""

from __future__ import annotations

import os
import re
import select
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from app.cli import main
from rig.journal_check import check_journal
from tests.rig.conftest import spectro_rig

pytestmark = pytest.mark.skipif(os.geteuid() != 0,
                                reason="mounting a tmpfs (mount -t tmpfs) needs root")

ROOT = Path(__file__).resolve().parents[2]
#: the simulated run of these tests: 38 steps, about 5 s of wall time at --accel 120
RUN = ["measure", "--simulate", "--sample", "red-satin", "--step", "45", "--seed", "1"]
#: simulated seconds per wall second: slow enough that the disk fills during the run
ACCEL = "120"
#: the step after which the test fills the disk
FILL_AFTER = 3


@pytest.fixture
def mount(tmp_path):
    """``mount(name, size="2m")``: a fresh tmpfs under tmp_path, unmounted at teardown."""
    mounted = []

    def make(name: str, size: str = "2m") -> Path:
        d = tmp_path / name
        d.mkdir()
        subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(d)],
                       check=True)
        mounted.append(d)
        return d

    yield make
    for d in mounted:                   # lazy: also when read-only or still in use
        subprocess.run(["umount", "-l", str(d)], check=False)


def fill(disk: Path, leave: int = 0) -> Path:
    """Fill ``disk`` until the OS refuses (or ``leave`` bytes stay free); returns the file."""
    path = disk / "filler"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT)
    try:
        while shutil.disk_usage(disk).free > leave:
            os.write(fd, b"\0" * min(4096, max(1, shutil.disk_usage(disk).free - leave)))
    except OSError:
        pass
    finally:
        os.close(fd)
    return path


def cli(*args, timeout=300) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "app.cli", *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=timeout)


def messages(stderr: str) -> list[str]:
    """stderr without the progress line (``\\r``-separated updates)."""
    return [line for line in stderr.split("\n") if line and not line.startswith("\r")]


def run_and_fill(out: Path, disk: Path) -> tuple[int, str]:
    """Start a simulated run writing under ``disk``; fill the disk after FILL_AFTER steps."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", *RUN, "--accel", ACCEL,
                             "--out", str(out)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    seen = b""
    while not re.search(rb"step (\d+)/", seen) or \
            int(re.findall(rb"step (\d+)/", seen)[-1]) < FILL_AFTER:
        ready, _, _ = select.select([proc.stderr], [], [], 120)
        chunk = os.read(proc.stderr.fileno(), 4096) if ready else b""
        if not chunk:
            proc.kill()
            pytest.fail(f"the run ended before step {FILL_AFTER}: {seen.decode()[-500:]}")
        seen += chunk
    fill(disk)
    _, rest = proc.communicate(timeout=300)
    return proc.returncode, (seen + rest).decode()


def journal_rows(run_dir: Path) -> list[tuple]:
    db = sqlite3.connect(f"file:{run_dir / 'journal.sqlite'}?mode=ro", uri=True)
    try:
        return db.execute("SELECT step, band, pose, signal, var, exposures, n_saturated "
                          "FROM samples ORDER BY step, band").fetchall()
    finally:
        db.close()


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The uninterrupted run (its run directory), to compare a resumed run with."""
    out = tmp_path_factory.mktemp("reference") / "ref.h5"
    r = cli(*RUN, "--out", out)
    assert r.returncode == 0, r.stderr
    return Path(f"{out}.run")


def test_a_disk_full_during_the_run_is_one_line_and_the_run_resumes_once_freed(
        mount, reference):
    disk = mount("run")
    out, run_dir = disk / "a.h5", disk / "a.h5.run"
    rc, err = run_and_fill(out, disk)
    lines = messages(err)
    assert rc == 2 and "Traceback" not in err, err
    assert len(lines) == 1, lines
    assert f"run directory {run_dir}" in lines[0] and "no space left on device" in lines[0]
    assert "MB free" in lines[0] and f"spectracad measure --resume {run_dir}" in lines[0]
    check_journal(run_dir)                       # the journal is intact after the refusal
    kept = journal_rows(run_dir)
    assert len(kept) >= FILL_AFTER * 16 and not out.exists()
    assert not list((run_dir / "darks").glob("*.tmp"))     # a failed write gives its space back

    still_full = cli("measure", "--resume", run_dir)
    lines = messages(still_full.stderr)
    assert still_full.returncode == 2 and "Traceback" not in still_full.stderr
    assert len(lines) == 1 and "not enough free space" in lines[0] and "MB free" in lines[0]
    assert journal_rows(run_dir) == kept          # nothing journalled was lost

    (disk / "filler").unlink()
    done = cli("measure", "--resume", run_dir)
    assert done.returncode == 0, done.stderr
    assert journal_rows(run_dir) == journal_rows(reference)    # as if never interrupted
    assert out.is_file()


def test_a_read_only_run_directory_is_one_line_saying_how_to_proceed(mount, tmp_path):
    disk = mount("run")
    run_dir = disk / "a.h5.run"
    rc, _ = run_and_fill(disk / "a.h5", disk)
    assert rc == 2
    (disk / "filler").unlink()
    kept = journal_rows(run_dir)
    subprocess.run(["mount", "-o", "remount,ro", str(disk)], check=True)
    r = cli("measure", "--resume", run_dir)
    lines = messages(r.stderr)
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(lines) == 1, r.stderr
    assert str(run_dir) in lines[0] and "read-only file system" in lines[0]
    assert "remount" in lines[0] and "cp -a" in lines[0]
    assert journal_rows(run_dir) == kept
    # the way out the line names: a copy on a writable disk, resumed with its own --out
    copy = tmp_path / "copy.run"
    shutil.copytree(run_dir, copy)
    r = cli("measure", "--resume", copy, "--out", tmp_path / "copy.h5")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "copy.h5").is_file()


def test_a_material_file_on_a_full_disk_is_one_line_and_the_run_stays_resumable(
        mount, reference, tmp_path):
    disk = mount("out")
    fill(disk, leave=20_000)                       # less than the material file needs
    r = cli("measure", "--resume", reference, "--out", disk / "x.h5")
    lines = messages(r.stderr)
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(lines) == 1, r.stderr
    assert "not enough free space for the material file" in lines[0] and str(disk) in lines[0]
    assert sorted(p.name for p in disk.iterdir()) == ["filler"]   # nothing half-written
    r = cli("measure", "--resume", reference, "--out", tmp_path / "elsewhere.h5")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "elsewhere.h5").is_file()


@pytest.mark.parametrize("damage", ["truncated", "garbage", "zero-length"])
def test_a_corrupted_journal_is_one_line(reference, tmp_path, damage):
    run_dir = tmp_path / "R"
    shutil.copytree(reference, run_dir)
    path = run_dir / "journal.sqlite"
    if damage == "truncated":
        os.truncate(path, path.stat().st_size // 3)
    elif damage == "garbage":
        path.write_bytes(os.urandom(path.stat().st_size))
    else:
        path.write_bytes(b"")
    r = cli("measure", "--resume", run_dir)
    lines = messages(r.stderr)
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(lines) == 1, r.stderr
    assert str(run_dir) in lines[0]


# -- the hardware code path (measure --config rig.toml, pty simulators) ------------------------
@pytest.fixture
def hardware(tmp_path, monkeypatch):
    """(rig.toml, operator): pty simulators on the configured ports; the operator's
    target prompts call ``operator.at_prompt(n)`` before answering."""
    yield from spectro_rig(tmp_path, monkeypatch)


def test_hardware_run_on_a_disk_that_fills_stops_with_one_line_and_resumes(
        hardware, mount, capsys):
    cfg, operator = hardware
    disk = mount("run")
    run_dir = disk / "R"
    operator.at_prompt = lambda n: fill(disk) if n == FILL_AFTER else None
    argv = ["measure", "--config", str(cfg), "--instrument", "spectroradiometer",
            "--symmetry", "isotropic", "--white-every", "3", "--run-dir", str(run_dir),
            "--step", "45", "--out", str(disk / "a.h5")]
    assert main(argv) == 2
    lines = messages(capsys.readouterr().err)
    assert len(lines) == 1 and "storage fault" in lines[0] and "MB free" in lines[0], lines
    check_journal(run_dir)
    kept = journal_rows(run_dir)
    assert len(kept) == FILL_AFTER                  # one spectrum per step, all kept
    (disk / "filler").unlink()
    operator.at_prompt = lambda n: None
    assert main(["measure", "--resume", str(run_dir)]) == 0
    assert journal_rows(run_dir)[:FILL_AFTER] == kept and (disk / "a.h5").is_file()


# -- the runner without stop_on_fault (the GUI's): the fault pause waits for the operator ----
def _small_plan():
    from rig.ordering import order_plan
    from rig.plan import build_plan, make_grid

    return order_plan(build_plan(make_grid(45.0, theta_max_deg=80.0, isotropic=True),
                                 (0, 7, 15), white_every=5))


def test_the_runner_pauses_on_a_full_disk_and_continues_after_space_is_freed(
        mount, tmp_path):
    import threading

    from rig.errors import StorageError
    from rig.runner import RunState
    from rig.simulate import run_simulated

    plan, disk = _small_plan(), mount("run")
    reference = run_simulated(plan, tmp_path / "ref", seed=2, stop_on_fault=True)
    assert reference.state == RunState.DONE
    paused, holder = threading.Event(), {}

    def progress(p):
        if p.steps_done == FILL_AFTER and "filler" not in holder:
            holder["filler"] = fill(disk)
        if p.state == RunState.PAUSED:
            paused.set()

    worker = threading.Thread(target=lambda: holder.update(final=run_simulated(
        plan, disk / "R", seed=2, on_progress=progress,
        runner_hook=lambda r: holder.update(runner=r))))
    worker.start()
    assert paused.wait(120), "the runner did not pause on the full disk"
    runner = holder["runner"]
    assert isinstance(runner.fault_error, StorageError)
    assert runner.fault_error.reason == "full" and runner.fault_error.free_bytes is not None
    assert f"step {FILL_AFTER}" in runner.fault and "no space left on device" in runner.fault
    holder["filler"].unlink()
    runner.resume()                                  # the operator freed space: retry
    worker.join(120)
    assert holder["final"].state == RunState.DONE and runner.fault_error is None
    assert journal_rows(disk / "R") == journal_rows(tmp_path / "ref")


def test_a_spectroradiometer_material_on_a_full_disk_keeps_the_older_file(mount, tmp_path):
    """The material and its spectral samples are one atomic file: a save that does not
    fit leaves the older file whole (the samples used to be appended in place, after the
    material had replaced it)."""
    from rig.plan import make_grid
    from rig.spectro_acquire import run_simulated_spectro, spectro_plan
    from rig.spectro_reduce import read_spectral_samples, save_spectro_material
    from spectral.core.errors import SpectralWriteError

    run_dir = tmp_path / "R"
    plan = spectro_plan(make_grid(30.0, isotropic=True), white_every=10)
    assert run_simulated_spectro(plan, run_dir, sample="plastic", seed=3).state == "done"
    save_spectro_material(run_dir, tmp_path / "whole.h5")
    size = (tmp_path / "whole.h5").stat().st_size
    disk = mount("out")
    out = disk / "m.h5"
    shutil.copy(tmp_path / "whole.h5", out)             # the older material
    older = out.read_bytes()
    fill(disk, leave=size // 2)
    with pytest.raises(SpectralWriteError, match="not enough free disk space"):
        save_spectro_material(run_dir, out)
    assert out.read_bytes() == older and read_spectral_samples(out).brdf.size
    assert sorted(p.name for p in disk.iterdir()) == ["filler", "m.h5"]
