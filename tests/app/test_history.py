"""The Qt-free undo history: steps, coalescing of bursts, labels, and undo-all returns to the start."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from app.core.history import COALESCE_S, History, snapshot
from app.core.settings import CameraSpec, LightSpec, RenderSettings


class Clock:
    """A clock the test moves by hand (seconds)."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


START = RenderSettings(part="x.step", material_map={"Part 2": "metal"})


def test_undo_and_redo_restore_the_snapshots():
    clock = Clock()
    h = History(snapshot(START), clock=clock)
    a = snapshot(START.with_(illuminant="A"))
    assert h.record(a) == "new" and h.undo_text == "illuminant"
    clock.t += 1
    b = snapshot(START.with_(illuminant="A", material_map={"Part 2": "red-satin"}))
    assert h.record(b) == "new" and h.undo_text == "material of Part 2"
    assert h.undo() == a and h.undo() == snapshot(START) and h.undo() is None
    assert h.redo_text == "illuminant"
    assert h.redo() == a and h.redo() == b and h.redo() is None


def test_a_burst_of_one_field_is_one_step_and_another_field_is_not():
    clock = Clock()
    h = History(snapshot(START), clock=clock)
    for i in range(10):  # a light dragged: a change every 0.1 s
        clock.t += 0.1
        light = LightSpec(vector=(0.1 * i, 0.5, -1.0))
        assert h.record(snapshot(START.with_(lights=(light,)))) == ("new" if i == 0 else "merged")
    assert h.undo_text == "light 1"
    clock.t += 0.1
    assert h.record(snapshot(START.with_(lights=(light,), exposure=2.0))) == "new"
    clock.t += COALESCE_S * 2  # after a pause the same field starts a new step
    assert h.record(snapshot(START.with_(lights=(light,), exposure=3.0))) == "new"
    assert h.undo().settings.exposure == 2.0
    assert h.undo().settings.lights.sources == (light,)
    assert h.undo() == snapshot(START)


def test_camera_and_image_size_are_not_steps():
    h = History(snapshot(START))
    moved = START.with_(camera=CameraSpec(view="top"), width=100)
    assert h.record(snapshot(moved)) is None and not h.can_undo


def test_a_change_after_undo_drops_the_redo_steps():
    clock = Clock()
    h = History(snapshot(START), clock=clock)
    h.record(snapshot(START.with_(illuminant="A")))
    h.undo()
    clock.t += 0.1  # within the coalescing time, but after an undo: a new step
    assert h.record(snapshot(START.with_(illuminant="FL2"))) == "new"
    assert not h.can_redo and h.undo() == snapshot(START)


def test_labels_of_lights_and_several_fields():
    h = History(snapshot(START), clock=Clock())
    two = (LightSpec(), LightSpec(vector=(1.0, 0.0, -1.0)))
    h.record(snapshot(START.with_(lights=two)))
    assert h.undo_text == "add light"
    h.record(snapshot(START.with_(lights=two, illuminant="A", display="P3", exposure=2.0)))
    assert h.undo_text == "3 settings"
    h.record(snapshot(START.with_(lights=two, illuminant="A", display="P3", exposure=2.0), "auto"))
    assert h.undo_text == "quality mode"


CHANGES = st.one_of(
    st.sampled_from(["A", "D50", "FL2", "D65"]).map(lambda v: {"illuminant": v}),
    st.sampled_from(["metal", "red-satin", "matte-grip"]).map(lambda v: {"material_map": {"Part 2": v}}),
    st.floats(0.1, 4.0).map(lambda v: {"exposure": v}),
    st.tuples(st.floats(-1, 1), st.floats(-1, 1)).map(
        lambda xy: {"lights": (LightSpec(vector=(xy[0], xy[1], -1.0)),)}),
    st.sampled_from(["sRGB", "P3"]).map(lambda v: {"display": v}),
)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(CHANGES, st.floats(0.0, 1.0)), max_size=25))
def test_any_changes_then_undo_all_returns_to_the_start_and_redo_all_to_the_end(changes):
    clock = Clock()
    h = History(snapshot(START), clock=clock)
    s = START
    for change, dt in changes:
        clock.t += dt
        s = s.with_(**change)
        h.record(snapshot(s))
    last = None
    while h.can_undo:
        last = h.undo()
    assert (last or h.current) == snapshot(START) == h.current
    while h.can_redo:
        last = h.redo()
    assert h.current == snapshot(s)


def test_bookmark_edits_are_steps_each_and_undo_restores_them():
    from app.core.bookmarks import added, removed

    clock = Clock()
    h = History(snapshot(START), clock=clock)
    one = added((), "front", CameraSpec(view="front"))
    two = added(one, "top", CameraSpec(view="top"))
    assert h.record(snapshot(START, bookmarks=one)) == "new" and h.undo_text == "add bookmark front"
    clock.t += 0.1  # quick edits of the bookmarks are still one step each
    assert h.record(snapshot(START, bookmarks=two)) == "new" and h.undo_text == "add bookmark top"
    assert h.record(snapshot(START, bookmarks=removed(two, 0))) == "new"
    assert h.undo_text == "delete bookmark front"
    assert h.undo().bookmarks == two and h.undo().bookmarks == one and h.undo().bookmarks == ()
