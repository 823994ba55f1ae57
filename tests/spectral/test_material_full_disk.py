"""Saving a material file on a real full file system (a tmpfs): it either writes a file
that reads back equal or refuses with one SpectralWriteError naming the file and the free
space; nothing is ever left half-written, an older file under the name is kept, and the
process never crashes (HDF5 writing straight to a full disk segfaulted on close; the file
is now built in memory and written with plain writes). Mounting needs root."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from brdf_testing import sampled
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from spectral import AngleGrid, MeasuredBRDF
from spectral.core.errors import SpectralWriteError

pytestmark = pytest.mark.skipif(os.geteuid() != 0,
                                reason="mounting a tmpfs (mount -t tmpfs) needs root")

DISK_BYTES = 2 << 20


@pytest.fixture(scope="module")
def disk(tmp_path_factory):
    """A 2 MiB tmpfs, emptied by each example, unmounted at teardown."""
    d = tmp_path_factory.mktemp("disk")
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(d)], check=True)
    yield d
    subprocess.run(["umount", "-l", str(d)], check=False)


@pytest.fixture(scope="module")
def material():
    return sampled(AngleGrid.isotropic3d(30.0))


def _empty(folder: Path) -> None:
    for p in folder.iterdir():
        p.unlink()


def _fill(folder: Path, leave: int) -> None:
    """Leave about ``leave`` bytes free (the OS's page accounting decides the rest)."""
    fd = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT)
    try:
        while (free := shutil.disk_usage(folder).free) > leave:
            os.write(fd, b"\0" * min(1 << 16, free - leave))
    except OSError:
        pass
    finally:
        os.close(fd)


def _noise(nbytes: int):
    """An ``extra`` writer adding ``nbytes`` of incompressible data to the file."""
    data = np.random.default_rng(nbytes).integers(0, 255, nbytes, dtype=np.uint8)
    return lambda f: f.create_dataset("noise", data=data)


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(leave=st.integers(0, DISK_BYTES), extra=st.integers(0, 3 << 19),
       older=st.booleans())
def test_a_save_on_a_filling_disk_writes_a_whole_file_or_refuses_in_one_line(
        disk, material, leave, extra, older):
    from spectral.brdf.io import write_brdf

    _empty(disk)
    out = disk / "m.h5"
    if older:
        out.write_bytes(b"older material")
    _fill(disk, leave)
    try:
        write_brdf(out, material, extra=_noise(extra))
    except SpectralWriteError as exc:
        event("refused")
        line = str(exc)
        assert "\n" not in line and str(out) in line and "MiB" in line
        assert out.exists() == older and (not older or out.read_bytes() == b"older material")
    else:
        event("written")
        back = MeasuredBRDF.load(out)
        np.testing.assert_array_equal(back.signals, material.signals)
    assert sorted(p.name for p in disk.iterdir()) in (["filler", "m.h5"], ["filler"])


def test_a_disk_without_a_free_inode_refuses_the_temporary_file(tmp_path, material):
    """Free blocks but no inode: the free-space check passes and the write itself fails
    (the path a disk that fills between the check and the write takes)."""
    d = tmp_path / "inodes"
    d.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m,nr_inodes=8", "tmpfs", str(d)],
                   check=True)
    try:
        n = 0
        while True:
            try:
                (d / f"f{n}").touch()
            except OSError:
                break
            n += 1
        with pytest.raises(SpectralWriteError, match="cannot write the material file"):
            material.save(d / "m.h5")
        assert not (d / "m.h5").exists() and not list(d.glob(".m.h5.*"))
    finally:
        subprocess.run(["umount", "-l", str(d)], check=False)


def test_saving_on_a_full_disk_never_crashes_the_process(disk):
    """A separate process: a crash in HDF5 would be a signal, not an exception."""
    _empty(disk)
    _fill(disk, 0)
    code = ("import sys; from brdf_testing import sampled; from spectral import AngleGrid\n"
            "from spectral.core.errors import SpectralWriteError\n"
            "try:\n"
            f"    sampled(AngleGrid.isotropic3d(30.0)).save({str(disk / 'm.h5')!r})\n"
            "except SpectralWriteError as exc:\n"
            "    print(exc); sys.exit(3)\n")
    root = Path(__file__).resolve().parents[2]
    env = dict(os.environ, PYTHONPATH=f"{root}:{Path(__file__).parent}")
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 3, (r.returncode, r.stderr)
    assert "not enough free disk space" in r.stdout
    _empty(disk)
