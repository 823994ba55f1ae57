"""The render service in a child process: same frames, jobs by reference, crash and leak safety."""

from __future__ import annotations

import os
import signal
import threading

import numpy as np
import pytest

from app.core import frame_shm, render_jobs
from app.core.export_job import ExportCancelled, Progress
from app.core.pipeline import Pipeline
from app.core.render_process import RenderProcess, RenderProcessError
from app.core.settings import CameraSpec, RenderSettings
from tests.app.conftest import process_alive
from tests.conftest import SMALL

GUI_MODULES = ("PySide6", "shiboken6", "vtk", "vtkmodules", "pyvista", "pyvistaqt")
WAIT_S = 300  # a first render in a fresh process imports and loads everything: generous


class Inbox:
    """Collects the service's callbacks; ``wait_final`` blocks until a request's last frame."""

    def __init__(self):
        self.frames, self.errors = [], []
        self._cv = threading.Condition()

    def on_result(self, request, frame):
        with self._cv:
            self.frames.append((request, frame))
            self._cv.notify_all()

    def on_error(self, what, exc):
        with self._cv:
            self.errors.append((what, exc))
            self._cv.notify_all()

    def wait(self, predicate) -> None:
        with self._cv:
            assert self._cv.wait_for(predicate, WAIT_S), "timed out"

    def wait_final(self, serial: int):
        self.wait(lambda: any(r.serial == serial and r.final for r, _ in self.frames))
        return next(f for r, f in self.frames if r.serial == serial and r.final)


@pytest.fixture
def settings(demo_path):
    return RenderSettings(part=str(demo_path), width=SMALL[0], height=SMALL[1])


@pytest.fixture
def service():
    inbox = Inbox()
    svc = RenderProcess(inbox.on_result, inbox.on_error)
    svc.inbox = inbox
    yield svc
    svc.close()


def test_a_frame_from_the_process_equals_the_same_render_in_process(service, settings):
    outline, mesh, notes = service.load(settings.part, False)
    assert outline.part_names and mesh.n_triangles > 0
    assert all(p.shape is None for p in outline.parts)  # an outline: the shapes stay in the child
    frame = service.inbox.wait_final(service.submit(settings, progressive=True))
    expected = Pipeline.from_settings(settings).render()
    np.testing.assert_array_equal(frame.srgb, expected.srgb)
    np.testing.assert_array_equal(frame.XYZ_hits, expected.XYZ_hits)
    np.testing.assert_array_equal(frame.hit, expected.hit)
    assert frame.bands == {}  # the band images stay in the child
    assert [r.scale for r, _ in service.inbox.frames] == [0.25, 1.0]
    assert not service.inbox.errors


def test_a_part_read_in_the_guarded_child_loads_in_the_render_process(settings, monkeypatch):
    """CAD files are translated in a forked child with limits (cad.guard): the render process
    may start it (it is no daemon to its own children)."""
    from cad.guard import IN_PROCESS_ENV

    monkeypatch.delenv(IN_PROCESS_ENV, raising=False)  # every file goes to the child
    inbox = Inbox()
    svc = RenderProcess(inbox.on_result, inbox.on_error)
    try:
        outline, mesh, _notes = svc.load(settings.part, False)
        assert outline.part_names and mesh.n_triangles > 0
        assert inbox.wait_final(svc.submit(settings)).size == SMALL
    finally:
        svc.close()


def test_the_renderer_never_imports_qt_or_vtk(service, settings):
    service.inbox.wait_final(service.submit(settings))
    assert service.call(render_jobs.loaded_modules, GUI_MODULES) == []


def test_jobs_run_by_reference_and_closures_are_refused(service, settings, tmp_path):
    from app.qt import exports

    frame = service.inbox.wait_final(service.submit(settings))
    assert service.call(render_jobs.counters)["raycast"] == 1
    assert service.call(render_jobs.settings) == settings
    with pytest.raises(TypeError, match="cannot run in the render process"):
        service.call(lambda pipe: pipe.counters)
    here = Pipeline.from_settings(settings)
    here.render()
    probed, expected = service.call(render_jobs.probe, 48, 36), here.probe(48, 36)
    assert probed.keys() == expected.keys() and probed["part"] == expected["part"]
    # the shown frame stands for the child's copy: its band images are exported there
    bands = service.call(render_jobs.frame_bands, frame)
    assert bands.keys() == here.render().bands.keys()
    written = service.call(exports.export_job, "bands", frame, tmp_path / "bands.tif")
    assert [p.name for p in written] == ["bands.tif"] and (tmp_path / "bands.tif").stat().st_size > 0
    assert service.call(render_jobs.loaded_modules, GUI_MODULES) == []  # the jobs' modules neither


def test_a_jobs_progress_reports_back_and_a_cancel_reaches_it_while_it_runs(service, settings, tmp_path):
    from app.qt import exports
    from spectral import images

    reports = []
    progress = Progress(lambda f: (reports.append(f), progress.cancel()))  # cancel on the first
    with pytest.raises(ExportCancelled):  # the job waits for the cancel: it came over the pipe
        service.call(render_jobs.report_until_cancelled, progress)
    assert reports == [0.0]
    frame = service.inbox.wait_final(service.submit(settings))
    seen = []
    target = tmp_path / "big.png"
    written = service.call(exports.export_job, "png", frame, target, settings, (160, 120),
                           Progress(seen.append))
    assert written == [target] and images.read_png(target).shape == (120, 160, 3)
    assert seen and seen == sorted(seen)  # the passes' progress, in order
    cancelled = Progress()
    cancelled.cancel()
    with pytest.raises(ExportCancelled):
        service.call(exports.export_job, "png", frame, tmp_path / "no.png", settings, (160, 120),
                     cancelled)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.png"]  # nothing else written


def test_a_failure_in_the_child_reaches_the_caller_with_its_message(service, settings, tmp_path):
    with pytest.raises(ValueError, match="a message from the renderer") as caught:
        service.call(render_jobs.fail, "a message from the renderer")
    assert "in the render process" in "".join(getattr(caught.value, "__notes__", []))
    service.inbox.wait_final(service.submit(settings))
    with pytest.raises(ValueError, match="outside the"):  # a pipeline's own error, its words
        service.call(render_jobs.probe, 10**6, 10**6)
    missing = tmp_path / "no_such_part.step"
    serial = service.submit(settings.with_(part=str(missing)))
    service.inbox.wait(lambda: service.inbox.errors)
    (request, exc), = service.inbox.errors
    assert request.serial == serial and "no_such_part.step" in str(exc)
    # the renderer keeps working after a failed render
    assert service.inbox.wait_final(service.submit(settings)).size == SMALL


def test_superseded_camera_renders_are_dropped_unstarted(service, settings):
    service.inbox.wait_final(service.submit(settings))
    before = service.call(render_jobs.counters)["raycast"]
    # five camera changes in a row, as an orbit makes them: only the newest view matters
    serials = [service.submit(settings.with_(camera=CameraSpec(fov_deg=30.0 + i))) for i in range(1, 6)]
    frame = service.inbox.wait_final(serials[-1])
    assert service.call(render_jobs.settings).camera.fov_deg == 35.0
    # the render that had started when the others came may finish; the three between never run
    assert service.call(render_jobs.counters)["raycast"] - before <= 2
    shown = {r.serial for r, _ in service.inbox.frames}
    assert not shown & set(serials[1:-1])  # and no stale frame was handed over
    assert frame.size == SMALL


def test_a_killed_render_process_is_reported_and_the_next_render_works(service, settings):
    service.inbox.wait_final(service.submit(settings))
    old = service.pid
    os.kill(old, signal.SIGKILL)
    service.inbox.wait(lambda: service.inbox.errors)
    what, exc = service.inbox.errors[0]
    assert what == "render process" and isinstance(exc, RenderProcessError)
    assert "restarted" in str(exc)
    frame = service.inbox.wait_final(service.submit(settings.with_(illuminant="A")))
    assert service.pid != old and service.restarts == 1
    assert frame.size == SMALL
    assert not process_alive(old)


def test_close_leaves_no_process_and_no_shared_memory(settings):
    inbox = Inbox()
    svc = RenderProcess(inbox.on_result, inbox.on_error)
    inbox.wait_final(svc.submit(settings, progressive=True))
    for _ in range(3):  # frames in flight at close: their segments must go too
        svc.submit(settings.with_(illuminant="FL11"), progressive=True)
    pids = list(svc.pids)
    svc.close()
    assert not any(process_alive(pid) for pid in pids)
    assert frame_shm.leftover_segments(os.getpid()) == []
    with pytest.raises(RuntimeError, match="closed"):
        svc.call(render_jobs.counters)


ORPHAN_SCRIPT = """
import sys
from app.core.render_process import RenderProcess
svc = RenderProcess(lambda r, f: None, lambda w, e: None)
assert svc.wait_ready(300)
print(svc.pid, flush=True)
sys.stdin.read()
"""


def test_a_render_process_whose_parent_dies_exits(tmp_path):
    import subprocess
    import sys
    import time

    parent = subprocess.Popen([sys.executable, "-c", ORPHAN_SCRIPT], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env={**os.environ})
    try:
        child = int(parent.stdout.readline())
        assert process_alive(child)
        parent.kill()  # no close(), no atexit: the child sees its pipe end
        parent.wait()
        deadline = time.monotonic() + WAIT_S
        while process_alive(child) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not process_alive(child), "the render process outlived its GUI process"
    finally:
        parent.kill()
