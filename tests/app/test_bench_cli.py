"""``spectracad bench`` finds the checkout's bench package without editing sys.path."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from app.cli import build_parser
from app.cli.commands import bench as bench_cmd

ROOT = Path(__file__).resolve().parents[2]


def test_bench_is_a_package_of_the_checkout():
    import bench

    assert Path(bench.__file__).resolve().parent == ROOT / "bench"


def test_without_bench_on_the_path_it_runs_the_module_from_the_root(monkeypatch, tmp_path):
    calls = []
    monkeypatch.setattr(bench_cmd.importlib.util, "find_spec", lambda name: None)
    monkeypatch.setattr(bench_cmd.subprocess, "run",
                        lambda cmd, cwd, check: calls.append((cmd, cwd)) or
                        subprocess.CompletedProcess(cmd, 0))
    monkeypatch.chdir(tmp_path)
    args = build_parser().parse_args(["bench", "--quick", "--out", "charts", "--only", "mesh"])
    assert args.func(args) == 0
    cmd, cwd = calls[0]
    assert cwd == ROOT
    assert cmd == [sys.executable, "-m", "app.cli", "bench", "--out", str(tmp_path / "charts"),
                   "--quick", "--only", "mesh"]
