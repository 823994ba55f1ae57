"""The render worker: results of the newest request only, errors reported, never lost."""

import threading

import pytest

from app.core.pipeline import Pipeline
from app.core.render_service import RenderService
from app.core.settings import RenderSettings
from tests.conftest import SMALL


@pytest.fixture
def settings(demo_path):
    return RenderSettings(part=str(demo_path), width=SMALL[0], height=SMALL[1])


def _service(results, errors, synchronous):
    return RenderService(Pipeline.from_settings, lambda r, f: results.append((r, f)),
                         lambda r, e: errors.append((r, e)), synchronous=synchronous)


def test_progressive_request_gives_quarter_then_full(settings):
    results, errors = [], []
    svc = _service(results, errors, synchronous=True)
    svc.submit(settings, progressive=True)
    assert not errors
    assert [r.scale for r, _ in results] == [0.25, 1.0]
    assert results[1][1].size == SMALL and results[0][1].size == (SMALL[0] // 4, SMALL[1] // 4)


def test_stale_requests_are_dropped(settings):
    results, errors = [], []
    gate = threading.Event()

    def slow_factory(s):
        gate.wait(30)  # hold the worker so the next submits queue up
        return Pipeline.from_settings(s)

    svc = RenderService(slow_factory, lambda r, f: results.append((r, f)),
                        lambda r, e: errors.append((r, e)))
    try:
        svc.submit(settings)
        svc.submit(settings.with_(illuminant="A"))
        last = svc.submit(settings.with_(illuminant="FL11"))
        gate.set()
        svc.call(lambda pipe: None)  # runs after the queue: everything is delivered by now
    finally:
        svc.close()
    assert not errors
    assert [r.serial for r, _ in results] == [last]
    assert results[0][0].settings.illuminant == "FL11"


def test_errors_reach_the_callback_and_the_worker_survives(settings):
    results, errors = [], []
    svc = _service(results, errors, synchronous=True)
    svc.submit(settings.with_(part="/no/such/file.step"))
    assert len(errors) == 1 and "no such file" in str(errors[0][1])
    svc.submit(settings)
    assert len(results) == 1


def test_call_propagates_exceptions(settings):
    svc = _service([], [], synchronous=True)
    svc.submit(settings)
    assert svc.call(lambda pipe: pipe.scene.part_names)[0] == "body"
    with pytest.raises(ZeroDivisionError):
        svc.call(lambda pipe: 1 / 0)


def test_jobs_before_any_render_get_none_and_jobs_after_close_fail_clearly(settings):
    svc = _service([], [], synchronous=True)
    assert svc.call(lambda pipe: pipe) is None
    gate = threading.Event()
    slow = RenderService(lambda s: gate.wait(30) and Pipeline.from_settings(s),
                         lambda r, f: None, lambda r, e: None)
    slow.submit(settings)
    errors = []
    waiter = threading.Thread(target=lambda: errors.append(_call_error(slow)))
    waiter.start()
    while not slow.queued_jobs:  # the job is queued behind the held render
        threading.Event().wait(0.01)
    slow.close(timeout=0.1)
    waiter.join(10)
    gate.set()
    assert not waiter.is_alive() and "closed" in str(errors[0])


def _call_error(svc):
    try:
        svc.call(lambda pipe: None)
    except RuntimeError as exc:
        return exc
    return None


def test_a_new_render_keeps_jobs_queued_before_it(settings):
    """A submit drops stale renders but never a queued job: its caller waits for it."""
    gate = threading.Event()
    results = []
    svc = RenderService(lambda s: gate.wait(30) and Pipeline.from_settings(s),
                        lambda r, f: results.append(r.serial), lambda r, e: None)
    try:
        svc.submit(settings)
        answers = []
        waiter = threading.Thread(target=lambda: answers.append(svc.call(lambda pipe: "ran")))
        waiter.start()
        while not svc.queued_jobs:
            threading.Event().wait(0.01)
        last = svc.submit(settings.with_(illuminant="A"))
        gate.set()
        waiter.join(30)
        svc.call(lambda pipe: None)
    finally:
        svc.close()
    assert answers == ["ran"]
    assert results[-1] == last
