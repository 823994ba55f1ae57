"""Exports: files appear at their target names only whole; the off-screen render at any size."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.core.export_job import (
    MAX_SIDE,
    ExportCancelled,
    Progress,
    check_size,
    render_at,
    temporary_name,
    write_atomically,
)


def _names(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_the_target_keeps_its_old_content_until_every_file_is_written(tmp_path):
    target, second = tmp_path / "view.png", tmp_path / "view_A.png"
    target.write_bytes(b"old")
    seen = []

    def write(files):
        for t in (target, second):
            temp = files.path(t)
            temp.write_bytes(b"new, half")  # a writer is half done here
            seen.append((temp.parent == tmp_path, temp.suffix, target.read_bytes(), second.exists()))
            temp.write_bytes(b"new")

    assert write_atomically(write) == [target, second]
    assert seen == [(True, ".png", b"old", False)] * 2
    assert target.read_bytes() == second.read_bytes() == b"new"
    assert _names(tmp_path) == ["view.png", "view_A.png"]  # no temporary left


@pytest.mark.parametrize("cancel", [False, True])
def test_a_failed_or_cancelled_write_removes_its_temporaries(tmp_path, cancel):
    target = tmp_path / "sub" / "view.exr"
    target.parent.mkdir()
    target.write_bytes(b"old")
    progress = Progress()

    def write(files):
        files.path(target).write_bytes(b"partial")
        files.path(tmp_path / "sub" / "more.exr").write_bytes(b"partial")
        if cancel:
            progress.cancel()  # the user cancels while the files are written
        else:
            raise OSError("disk full")

    with pytest.raises(ExportCancelled if cancel else OSError):
        write_atomically(write, progress)
    assert _names(target.parent) == ["view.exr"] and target.read_bytes() == b"old"


def test_a_writer_that_leaves_no_file_fails(tmp_path):
    with pytest.raises(OSError, match="left no file"):
        write_atomically(lambda files: files.path(tmp_path / "x.png"))
    assert _names(tmp_path) == []


@given(st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="/\\\0"),
               min_size=1, max_size=40).filter(lambda s: s not in (".", "..")),
       st.sampled_from([".png", ".exr", ".tif", ".json", ""]))
def test_temporary_names_are_hidden_siblings_with_the_suffix(stem, suffix):
    target = Path("/some/folder") / (stem + suffix)
    temp = temporary_name(target)
    assert temp.parent == target.parent and temp.name.startswith(".") and temp != target
    assert temp != temporary_name(target)
    if target.suffix:  # the writers choose the format by it
        assert temp.suffix == target.suffix


@pytest.mark.parametrize("size", [(0, 10), (10, -1), (MAX_SIDE + 1, 10)])
def test_sizes_outside_the_range_are_refused(size):
    with pytest.raises(ValueError, match=f"1–{MAX_SIDE} px"):
        check_size(*size)


def test_render_at_renders_the_view_at_the_size_and_leaves_the_pipeline(pipeline):
    pipeline.update(spp=3)
    shown = pipeline.render()
    before = pipeline.settings
    reports = []
    p, frame = render_at(pipeline, pipeline.settings, (150, 90), Progress(reports.append))
    assert frame.size == (150, 90) == (p.settings.width, p.settings.height)
    assert frame.stats["passes"] == 3 and frame.hit.any()
    assert reports == sorted(reports) and reports[-1] == pytest.approx(3 / 4)
    assert pipeline.settings == before and pipeline.render().srgb.tobytes() == shown.srgb.tobytes()
    # the same view at the same size renders the same frame (no upscale, no other camera)
    _, again = render_at(pipeline, pipeline.settings, shown.size)
    np.testing.assert_array_equal(again.srgb, shown.srgb)


def test_render_at_stops_when_cancelled(pipeline):
    progress = Progress()
    progress.cancel()
    with pytest.raises(ExportCancelled):
        render_at(pipeline, pipeline.settings, (64, 48), progress)


def test_the_spectral_image_in_rows_equals_the_whole(pipeline):
    from app.qt.exports import spectral_image_in_rows

    pipeline.render()
    np.testing.assert_array_equal(spectral_image_in_rows(pipeline, rows=7), pipeline.spectral_image())
