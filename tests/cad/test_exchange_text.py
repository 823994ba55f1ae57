"""STEP and IGES text checks: comments before the header, truncation with an appended end
marker, out-of-range numbers; refusals are one CADLoadError naming the file."""

from __future__ import annotations

import re
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cad
from cad.errors import CADLoadError
from cad.exchange_text import check_iges_text, check_step_text

RED_CUBE = "cad/red_cube_blue_cylinder.step"
IGES = "cad/sunglasses_lens.igs"


@pytest.fixture()
def step_bytes(data_dir):
    return (data_dir / RED_CUBE).read_bytes()


def _write(tmp_path, name, raw):
    path = tmp_path / name
    path.write_bytes(raw)
    return path


def test_a_comment_before_the_header_is_legal(tmp_path, step_bytes):
    path = _write(tmp_path, "commented.step", b"/* exported by hand\n   2026 */\n" + step_bytes)
    assert len(cad.load(path).parts) == len(cad.load(_write(tmp_path, "plain.step",
                                                            step_bytes)).parts)


def test_a_truncated_file_with_an_appended_end_marker_is_refused(tmp_path, step_bytes):
    cut = step_bytes[:len(step_bytes) // 2].rsplit(b"\n", 1)[0]
    path = _write(tmp_path, "half.step", cut + b"\nENDSEC;\nEND-ISO-10303-21;\n")
    with pytest.raises(CADLoadError, match="half.step: truncated or damaged.*--allow-partial"):
        cad.load(path)


@pytest.mark.parametrize("number, reason", [(b"1.E+400", "beyond double range"),
                                            (b"-2.5E-999", "beyond double range"),
                                            (b"1" * 400 + b".", "400 digits")])
def test_numbers_out_of_range_are_refused_before_the_kernel(tmp_path, step_bytes, number, reason):
    point = re.search(rb"CARTESIAN_POINT\(\s*'[^']*'\s*,\s*\(\s*", step_bytes)
    at, end = point.end(), step_bytes.index(b",", point.end())
    path = _write(tmp_path, "overflow.step", step_bytes[:at] + number + step_bytes[end:])
    with pytest.raises(CADLoadError, match=reason):
        check_step_text(path)
    with pytest.raises(CADLoadError, match=reason):
        check_step_text(path, allow_partial=True)  # never partial: the kernel would hang


def test_a_truncated_iges_is_refused_and_can_be_read_partially(tmp_path, data_dir):
    lines = (data_dir / IGES).read_bytes().splitlines(keepends=True)
    params = [i for i, ln in enumerate(lines) if ln[72:73] == b"P"]
    cut = lines[:params[len(params) // 2]] + lines[-1:]  # the Terminate record kept
    path = _write(tmp_path, "half.igs", b"".join(cut))
    with pytest.raises(CADLoadError, match="the P section has .* lines, the Terminate record"):
        check_iges_text(path)
    check_iges_text(path, allow_partial=True)  # the text check lets the kernel try


def test_real_files_pass(data_dir):
    for path in sorted((data_dir / "cad").iterdir()):
        if path.suffix.lower() in (".step", ".stp"):
            check_step_text(path)
        elif path.suffix.lower() in (".igs", ".iges"):
            check_iges_text(path)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_damaged_text_is_passed_or_refused_never_an_other_error(tmp_path, step_bytes, data):
    raw = bytearray(step_bytes)
    for _ in range(data.draw(st.integers(1, 6))):
        at = data.draw(st.integers(0, len(raw) - 1))
        raw[at:at + 1] = data.draw(st.sampled_from([b"", b"#", b"'", b"/*", b"E+999", b"9" * 50,
                                                     b"\x00", b";"]))
    path = _write(tmp_path, "fuzz.step", bytes(raw))
    try:
        check_step_text(path)
    except CADLoadError as exc:
        assert "fuzz.step" in str(exc)


@pytest.mark.parametrize("name", ["step_truncated_end_appended.step", "iges_section_short.igs"])
def test_a_partial_read_is_offered_said_and_pickles(name):
    """A damaged file is refused with ``partial`` set (the GUI offers a partial read; the
    error crosses the render process whole), and read on request with a note saying so."""
    import pickle

    import cad
    from cad.errors import CADLoadError
    from tests.conftest import DATA

    path = DATA / "fuzz" / name
    with pytest.raises(CADLoadError) as info:
        cad.load(path)
    back = pickle.loads(pickle.dumps(info.value))
    assert info.value.partial and back.partial and str(back) == str(info.value)
    with warnings.catch_warnings(record=True) as caught:  # the reader's own skips warn too
        warnings.simplefilter("always")
        scene = cad.load(path, allow_partial=True)
    assert any("read partially at your request" in str(w.message) for w in caught)
    assert scene.parts and scene.warnings[0].startswith("read partially at your request: truncated")
    assert "--allow-partial" not in scene.warnings[0]


def test_bad_numbers_are_refused_even_for_a_partial_read():
    import cad
    from cad.errors import CADLoadError
    from tests.conftest import DATA

    with pytest.raises(CADLoadError, match="E\\+400") as info:
        cad.load(DATA / "fuzz" / "step_overflow.step", allow_partial=True)
    assert not info.value.partial
