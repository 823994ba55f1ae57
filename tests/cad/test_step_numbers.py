"""Pre-scan of STEP numbers (issue 14): out of double range or absurdly long, refused early."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cad.errors import CADLoadError
from cad.step_numbers import MAX_DIGITS, check_numbers

HEAD = "ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n"
TAIL = "ENDSEC;\nEND-ISO-10303-21;\n"


def _step(tmp_path, body: str):
    path = tmp_path / "p.step"
    path.write_text(HEAD + body + TAIL)
    return path


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=3, max_size=3),
       st.sampled_from(["{:.12E}", "{!r}", "{:.15g}", "{:.6E}"]))
def test_every_double_a_writer_can_write_passes(tmp_path_factory, xyz, fmt):
    coords = ",".join(fmt.format(v) for v in xyz)
    path = _step(tmp_path_factory.mktemp("n"), f"#1 = CARTESIAN_POINT('',({coords}));\n")
    check_numbers(path)


@pytest.mark.parametrize("number", ["1.E+400", "-2.5e309", "7E-400", "1E-325", "1.0E+0000000400",
                                    "1" * (MAX_DIGITS + 1) + ".", "0." + "3" * 400])
def test_numbers_out_of_range_are_refused_with_the_line(tmp_path, number):
    path = _step(tmp_path, f"#1 = CARTESIAN_POINT('',(0.,{number},1.));\n")
    with pytest.raises(CADLoadError, match=r"at line 5"):
        check_numbers(path)


@pytest.mark.parametrize("text", ["'PART 1E400'", "'" + "9" * 200 + "'", "'it''s 2E999'"])
def test_quoted_strings_are_not_numbers(tmp_path, text):
    check_numbers(_step(tmp_path, f"#1 = PRODUCT({text},'',$,());\n"))


def test_three_digit_exponents_in_range_pass(tmp_path):
    check_numbers(_step(tmp_path, "#1 = CARTESIAN_POINT('',(1.0E+000,2.5E-003,3.E+308));\n"))
