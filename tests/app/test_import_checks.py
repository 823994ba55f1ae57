"""Import checks: a file the user imports is read with the renderer's reader first; a bad one
is refused with one line naming the file and what is wrong, whatever its bytes."""

from __future__ import annotations

import shutil

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.core import import_checks
from app.core.import_checks import ImportRejected, check

#: name -> (content, what the one line must say)
BAD_SPDS = {
    "non_numeric.csv": ("380,1\n480,abc\n780,1\n", "not numeric"),
    "negative.csv": ("380,1\n580,-2\n780,1\n", "non-negative"),
    "too_few.csv": ("550,1\n", "at least 2"),
    "out_of_range.csv": ("1000,1\n1200,1\n1500,2\n", "380–780 nm"),
    "all_zero.csv": ("380,0\n580,0\n780,0\n", "no power"),
    "broken.json": ("{not json", "JSON"),
}


@pytest.mark.parametrize("name", sorted(BAD_SPDS))
def test_bad_spds_are_refused_in_one_line(tmp_path, name):
    content, said = BAD_SPDS[name]
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(ImportRejected) as info:
        check("illuminant", path)
    text = str(info.value)
    assert text.startswith(f"{name}: ") and said in text and "\n" not in text and str(tmp_path) not in text


def test_a_good_spd_and_the_bundled_names_pass(tmp_path):
    path = tmp_path / "warm.csv"
    path.write_text("380,0.2\n580,1\n780,1.5\n")
    assert check("illuminant", path) == str(path)
    assert check("illuminant", "D65", wavelength_step=10.0) == "D65"
    assert check("display profile", "sRGB") == "sRGB"


def test_bad_material_and_profile_files_are_refused(tmp_path):
    garbage = tmp_path / "garbage.h5"
    garbage.write_bytes(b"not an HDF5 file")
    profile = tmp_path / "monitor.json"
    profile.write_text('{"format": "something else"}')
    with pytest.raises(ImportRejected, match=r"^garbage\.h5: not a readable HDF5 material"):
        check("material", garbage)
    with pytest.raises(ImportRejected, match=r"^monitor\.json: not a display profile .*expected"):
        check("display profile", profile)
    with pytest.raises(ValueError, match="unknown import"):
        check("texture", garbage)


def test_a_material_file_passes_and_runs_in_the_worker_without_a_pipeline(tmp_path):
    from spectral.brdf.library import material_path

    path = tmp_path / "paint.h5"
    shutil.copy(material_path("matte-paint"), path)
    assert import_checks.check_in_worker(None, "material", str(path), "body") == str(path)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(content=st.binary(max_size=300), suffix=st.sampled_from([".csv", ".json", ".txt"]))
def test_any_bytes_as_an_spd_pass_or_are_refused_in_one_line(tmp_path, content, suffix):
    path = tmp_path / f"lamp{suffix}"
    path.write_bytes(content)
    try:
        assert check("illuminant", path) == str(path)
    except ImportRejected as exc:
        assert str(exc).startswith(f"lamp{suffix}: ") and "\n" not in str(exc)
