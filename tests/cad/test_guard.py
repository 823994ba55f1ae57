"""CAD reading in the guarded child with a time and a memory limit (issue 14)."""

from __future__ import annotations

import re
from functools import partial

import pytest
from OCP.TopAbs import TopAbs_FACE

import cad
from app.cli import main
from cad import step_xcaf
from cad.errors import CADLoadError
from cad.guard import (
    IN_PROCESS_ENV,
    IN_PROCESS_MAX_BYTES,
    MEMORY_ENV,
    TIMEOUT_ENV,
    memory_allowance,
    run_guarded,
    time_limit,
)
from cad.load import _read_brep_file, _read_damaged_ok
from cad.repair import subshapes

#: far below what forking and translating the 1.3 MB soap box takes on any machine
TINY_TIMEOUT_S = 0.02


def _overflowing_screw(data_dir, tmp_path):
    """screw.step with one coordinate of every CARTESIAN_POINT rewritten to 1.E+400 (the
    issue's case: OCCT's STEPControl_ActorRead::Transfer runs on for minutes)."""
    text = (data_dir / "cad" / "screw.step").read_text()

    def overflow(m):
        first = re.sub(r"-?\d+\.\d*(E[-+]?\d+)?", "1.E+400", m.group(2), count=1)
        return m.group(1) + first + m.group(3)

    path = tmp_path / "screw_overflow.step"
    path.write_text(re.sub(r"(CARTESIAN_POINT\('[^']*',\()([^)]*)(\))", overflow, text))
    return path


def test_time_limit_on_a_large_valid_step(data_dir, monkeypatch):
    monkeypatch.setenv(TIMEOUT_ENV, str(TINY_TIMEOUT_S))
    with pytest.raises(CADLoadError, match=r"within the time limit of 0\.02 s \(raise it with "
                                           + TIMEOUT_ENV):
        cad.load(data_dir / "cad" / "ec_soapbox-A.stp")


def test_overflowing_coordinates_are_refused_before_the_kernel(data_dir, tmp_path):
    with pytest.raises(CADLoadError, match=r"exponent E\+400 at byte \d+: beyond double range"):
        cad.load(_overflowing_screw(data_dir, tmp_path))


def test_overflowing_coordinates_in_the_kernel_end_at_the_time_limit(data_dir, tmp_path):
    """The issue's hang, past the pre-scan: the guarded child is stopped at the limit (a crash
    would be one line too)."""
    reader = partial(_read_damaged_ok, step_xcaf.read_step)
    with pytest.raises(CADLoadError) as info:
        run_guarded(reader, _overflowing_screw(data_dir, tmp_path), timeout_s=0.5)
    assert "\n" not in str(info.value)
    assert re.search(r"time limit of 0\.5 s|crashed|garbled", str(info.value))


def test_every_file_has_the_limits_unless_told(data_dir, monkeypatch):
    """A small sound file goes to the child too (its time limit applies); only
    SPECTRACAD_CAD_IN_PROCESS=1 keeps it in process, where no limit applies."""
    path = data_dir / "cad" / "red_cube_blue_cylinder.step"
    assert path.stat().st_size <= IN_PROCESS_MAX_BYTES
    monkeypatch.setenv(TIMEOUT_ENV, "1e-9")
    with pytest.raises(CADLoadError, match="time limit"):
        cad.load(path)
    monkeypatch.setenv(IN_PROCESS_ENV, "1")
    assert len(cad.load(path).parts) == 2


def _read_after_allocating(path):
    """A reader whose translation needs 2 GB (as a part with a huge B-spline table might)."""
    buffer = bytearray(2 << 30)
    return step_xcaf.read_step(path) if buffer else ([], [])


def test_memory_limit(data_dir):
    """The child's address space is limited: an allocation past the allowance is one line
    naming the limit and how to raise it (OCCT may instead crash on it: also one line)."""
    with pytest.raises(CADLoadError, match=f"memory limit of 0.5 GB \\(raise it with {MEMORY_ENV}"):
        run_guarded(_read_after_allocating, data_dir / "cad" / "screw.step",
                    memory_bytes=1 << 29)


def test_memory_allowance_from_the_environment(monkeypatch):
    monkeypatch.setenv(MEMORY_ENV, "0.25")
    assert memory_allowance() == 1 << 28


@pytest.mark.parametrize("name", ["red_cube_blue_cylinder.step", "as1-oc-214-mat.stp",
                                  "bottle.brep", "sunglasses_lens.igs"])
def test_child_hands_back_what_the_reader_read(data_dir, name):
    """Shapes, names, colours, materials and paths survive the BREP + JSON hand-back."""
    path = data_dir / "cad" / name
    read = {".step": step_xcaf.read_step, ".stp": step_xcaf.read_step,
            ".igs": step_xcaf.read_iges}.get(path.suffix)
    reader = _read_brep_file if read is None else partial(_read_damaged_ok, read)
    here, notes_here = reader(path)
    there, notes_there = run_guarded(reader, path)
    assert notes_there == notes_here
    assert [_summary(r) for r in there] == [_summary(r) for r in here]
    if name == "red_cube_blue_cylinder.step":
        assert len({p.color for p in cad.load(path).parts} - {None}) == 2  # red and blue


def _summary(raw) -> tuple:
    faces = len(subshapes(raw.shape, TopAbs_FACE))
    return (raw.name, raw.color, raw.material, raw.path, faces,
            [(n, c) for _, n, c in raw.sub_labels])


@pytest.mark.parametrize("text", ["0", "-1", "nan", "inf", "soon"])
def test_bad_limit_variables_are_one_line_errors(data_dir, monkeypatch, text):
    for env, read in ((TIMEOUT_ENV, time_limit), (MEMORY_ENV, memory_allowance)):
        monkeypatch.setenv(env, text)
        with pytest.raises(ValueError, match=f"{env}=.*expected a positive number"):
            read()
        with pytest.raises(CADLoadError, match=f"^ec_soapbox-A.stp: {env}="):
            cad.load(data_dir / "cad" / "ec_soapbox-A.stp")
        monkeypatch.delenv(env)


def test_defaults_are_stated(monkeypatch):
    monkeypatch.delenv(TIMEOUT_ENV, raising=False)
    monkeypatch.delenv(MEMORY_ENV, raising=False)
    assert time_limit() == 120.0
    assert 0 < memory_allowance() <= 16 << 30


def test_cli_render_time_limit_is_one_line_exit_2(data_dir, monkeypatch, capsys, tmp_path):
    monkeypatch.setenv(TIMEOUT_ENV, "120")  # restored after the test: the CLI sets it
    code = main(["render", str(data_dir / "cad" / "ec_soapbox-A.stp"), "--out",
                 str(tmp_path / "x.png"), "--cad-timeout", str(TINY_TIMEOUT_S)])
    lines = capsys.readouterr().err.splitlines()
    assert code == 2
    assert len(lines) == 1 and lines[0].startswith("error: ec_soapbox-A.stp:")
    assert "time limit" in lines[0]
