"""Storage faults of a rig run (issue 14), classed per case for a given code tree.

Each case runs ``spectracad measure`` (simulated rig) in a fresh process against real
file systems (2 MB tmpfs mounts, needs root) and is classed ``clean`` (exit 2, one
``error:`` line), ``traceback``, ``crash`` (a signal), or ``other`` (exit code shown):

- ``full-mid-run``: the run directory's tmpfs is filled after step 3 of 38
- ``resume-full``: ``--resume`` while it is still full
- ``resume-after-free``: ``--resume`` once the filler is removed (exit 0 expected)
- ``resume-read-only``: ``--resume`` with the tmpfs remounted read-only
- ``material-full``: ``--resume COMPLETE --out`` on a full tmpfs
- ``hdf5-full``: the HDF5 library alone (h5py, 16 MB gzip dataset) writing to an empty
  2 MB tmpfs (full mid-write): what a material write met before it was built in memory
- ``material-full-in-memory``: :func:`spectral.brdf.io.write_brdf` writing the same
  dataset (its ``extra`` writer) to the same disk with its free-space check switched off
  (as when another process fills the disk after the check; trees that have it)
- ``journal-truncated`` / ``journal-garbage`` / ``journal-zero``: a damaged journal

Usage: python -m bench.storage_faults [--tree /work/main] [--label before]   (the code
tree to measure, default this one). About 100 s. Writes
bench/results/storage_faults_<label>.json.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import select
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUN = ["measure", "--simulate", "--sample", "red-satin", "--step", "45", "--seed", "1"]

HDF5_ALONE = """
import sys, numpy as np, h5py
data = np.random.default_rng(0).random((20, 40, 20, 40, 16)).astype(np.float32)
try:
    with h5py.File(sys.argv[1], "w") as f:
        f.create_dataset("signals", data=data, compression="gzip", shuffle=True)
except OSError as exc:
    print("error:", str(exc).splitlines()[0], file=sys.stderr)
    sys.exit(2)
"""
IN_MEMORY = """
import sys, numpy as np
sys.path.insert(0, "tests/spectral")
from brdf_testing import sampled
from spectral import AngleGrid
import spectral.brdf.io as brdf_io
from spectral.brdf.io import write_brdf
from spectral.core.errors import SpectralError
# the free-space check beaten, as by another process filling the disk after it: the
# write itself meets the full disk (what HDF5 met in hdf5-full)
brdf_io._check_free_space = lambda path, nbytes: None
data = np.random.default_rng(0).random((20, 40, 20, 40, 16)).astype(np.float32)
big = lambda f: f.create_dataset("big", data=data, compression="gzip", shuffle=True)
try:
    write_brdf(sys.argv[1], sampled(AngleGrid.isotropic3d(30.0)), extra=big)
except SpectralError as exc:
    print("error:", exc, file=sys.stderr)
    sys.exit(2)
"""


def classify(rc: int, err: str) -> str:
    """The verdict, then `` | `` and the last message line (what the operator reads)."""
    lines = [x for x in err.split("\n") if x.strip() and not x.startswith("\r")]
    last = f" | {lines[-1][:200]}" if lines else ""
    if rc < 0:
        return f"crash (signal {-rc}){last}"
    if "Traceback" in err:
        return f"traceback (exit {rc}){last}"
    if rc == 2 and len(lines) == 1 and lines[0].startswith("error:"):
        return f"clean{last}"
    return f"exit {rc}, {len(lines)} lines{last}"


def mount(d: Path, opts: str = "size=2m") -> Path:
    d.mkdir(parents=True, exist_ok=True)
    subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(d)], check=True)
    return d


def fill(disk: Path) -> Path:
    path = disk / "filler"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT)
    try:
        while True:
            os.write(fd, b"\0" * 4096)
    except OSError:
        pass
    finally:
        os.close(fd)
    return path


class Tree:
    def __init__(self, tree: Path):
        # the tree's own modules: run from it (``-m`` puts the working directory first)
        self.env, self.cwd = dict(os.environ, PYTHONPATH=str(tree)), str(tree)

    def cli(self, *args) -> tuple[int, str]:
        r = subprocess.run([sys.executable, "-m", "app.cli", *map(str, args)], env=self.env,
                           cwd=self.cwd, capture_output=True, text=True, timeout=300)
        return r.returncode, r.stderr

    def python(self, code: str, *args) -> tuple[int, str]:
        r = subprocess.run([sys.executable, "-c", code, *map(str, args)], env=self.env,
                           cwd=self.cwd, capture_output=True, text=True, timeout=300)
        return r.returncode, r.stderr

    def run_and_fill(self, out: Path, disk: Path, after: int = 3) -> tuple[int, str]:
        p = subprocess.Popen([sys.executable, "-m", "app.cli", *RUN, "--accel", "120",
                              "--out", str(out)], env=self.env, cwd=self.cwd, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE)
        seen = b""
        while True:
            steps = re.findall(rb"step (\d+)/", seen)
            if steps and int(steps[-1]) >= after:
                break
            ready, _, _ = select.select([p.stderr], [], [], 120)
            chunk = os.read(p.stderr.fileno(), 4096) if ready else b""
            if not chunk:
                break
            seen += chunk
        fill(disk)
        _, rest = p.communicate(timeout=300)
        return p.returncode, (seen + rest).decode()


def measure(tree: Path, work: Path) -> dict[str, str]:
    t, out = Tree(tree), {}
    disk = mount(work / "run")
    try:
        out["full-mid-run"] = classify(*t.run_and_fill(disk / "a.h5", disk))
        out["resume-full"] = classify(*t.cli("measure", "--resume", disk / "a.h5.run"))
        (disk / "filler").unlink()
        subprocess.run(["mount", "-o", "remount,ro", str(disk)], check=True)
        out["resume-read-only"] = classify(*t.cli("measure", "--resume", disk / "a.h5.run"))
        subprocess.run(["mount", "-o", "remount,rw", str(disk)], check=True)
        rc, err = t.cli("measure", "--resume", disk / "a.h5.run")
        out["resume-after-free"] = "ok" if rc == 0 else classify(rc, err)
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)
    complete = work / "done" / "a.h5"
    complete.parent.mkdir()
    assert t.cli(*RUN, "--out", complete)[0] == 0
    full = mount(work / "out")
    try:      # 16 MB of gzip-compressed noise onto an empty 2 MB disk: full mid-write
        out["hdf5-full"] = classify(*t.python(HDF5_ALONE, full / "h.h5"))
        if (ROOT / "tests/spectral/brdf_testing.py").is_file() and "extra" in \
                (Path(tree) / "spectral/brdf/io.py").read_text():
            out["material-full-in-memory"] = classify(*t.python(IN_MEMORY, full / "m.h5"))
        for p in full.iterdir():
            p.unlink()
        fill(full)
        out["material-full"] = classify(*t.cli("measure", "--resume", f"{complete}.run",
                                               "--out", full / "x.h5"))
    finally:
        subprocess.run(["umount", "-l", str(full)], check=False)
    for damage in ("truncated", "garbage", "zero"):
        d = work / f"j-{damage}"
        shutil.copytree(f"{complete}.run", d)
        j = d / "journal.sqlite"
        j.write_bytes({"truncated": j.read_bytes()[:j.stat().st_size // 3],
                       "garbage": os.urandom(j.stat().st_size), "zero": b""}[damage])
        out[f"journal-{damage}"] = classify(*t.cli("measure", "--resume", d))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tree", type=Path, default=ROOT, help="code tree to measure")
    ap.add_argument("--label", default=None, help="results file suffix (default: tree name)")
    args = ap.parse_args()
    if os.geteuid() != 0:
        sys.exit("mounting tmpfs needs root")
    with tempfile.TemporaryDirectory(prefix="spectracad-storage-") as work:
        result = measure(args.tree.resolve(), Path(work))
    for case, verdict in result.items():
        print(f"{case:26s} {verdict.split(' | ')[0]}")
    label = args.label or args.tree.resolve().name
    dest = ROOT / "bench" / "results" / f"storage_faults_{label}.json"
    dest.write_text(json.dumps({"tree": str(args.tree), "cases": result}, indent=1) + "\n")


if __name__ == "__main__":
    main()
