"""Camera bookmarks' pure edits: names, replacing by name, removing by index."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.core.bookmarks import BookmarkModel, added, free_name, removed
from app.core.settings import CameraSpec

FRONT, TOP = CameraSpec(view="front"), CameraSpec(view="top")


def test_add_replaces_a_bookmark_of_the_same_name_in_place():
    marks = added(added((), "a", FRONT), "b", FRONT)
    again = added(marks, "a", TOP)
    assert [m.name for m in again] == ["a", "b"] and again[0].camera == TOP


def test_remove_and_its_range_error():
    marks = added(added((), "a", FRONT), "b", TOP)
    assert [m.name for m in removed(marks, 0)] == ["b"]
    with pytest.raises(IndexError, match="bookmark 2: expected 0..1"):
        removed(marks, 2)


def test_model_emits_one_event_per_edit():
    model, seen = BookmarkModel(), []
    model.events.marks.connect(seen.append)
    model.marks = added(model.marks, "a", FRONT)
    assert len(seen) == 1 and seen[0][0].name == "a"


@given(st.lists(st.sampled_from(["View 1", "View 2", "View 4", "front"]), max_size=6))
def test_free_name_is_never_taken(names):
    marks = ()
    for n in names:
        marks = added(marks, n, FRONT)
    name = free_name(marks)
    assert name not in {m.name for m in marks} and name.startswith("View ")
