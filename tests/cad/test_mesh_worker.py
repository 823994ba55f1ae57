"""The tessellation child process: same meshes as in process, failures as CADError, never a hang."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import cad
from cad import mesh_worker
from cad.lod import MeshCache
from resources import path as resource_path

FIELDS = ("vertices", "triangles", "normals", "uv", "tangents", "part_ids", "face_ids")


@pytest.fixture(scope="module")
def worker():
    """The process-wide child (the one the render service uses), closed after this module."""
    w = mesh_worker.shared_worker()
    assert w is not None
    yield w
    mesh_worker.shutdown()


def _assert_same(a: cad.Mesh, b: cad.Mesh) -> None:
    for name in FIELDS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.part_names == b.part_names
    assert a.stats["triangles_per_part"] == b.stats["triangles_per_part"]


def _both(scene, deflection, worker):
    here = MeshCache(worker=False).get(scene, deflection)
    cache = MeshCache(worker=True)
    there = cache.get(scene, deflection)
    assert cache.stats["in_worker"] == len(scene.parts) and there.stats["in_worker"]
    return here, there


def test_demo_part_identical(worker):
    scene = cad.load(resource_path("demo", "demo_part.step"))
    for deflection in (0.05, 0.0125):  # two levels: the child's shapes carry the first one
        _assert_same(*_both(scene, deflection, worker))


def test_freeform_part_identical(worker, data_dir):
    scene = cad.load(data_dir / "cad" / "sunglasses_lens.igs")  # B-spline surfaces
    here, there = _both(scene, 0.02 * scene.size / 8, worker)
    assert here.n_triangles > 100
    _assert_same(here, there)


def test_subset_keeps_part_ids(worker):
    scene = cad.load(resource_path("demo", "demo_part.step"))
    mesh = MeshCache(worker=True).get(scene, 0.05, parts=["lens"])
    assert set(np.unique(mesh.part_ids)) == {scene.part_names.index("lens")}
    _assert_same(MeshCache(worker=False).get(scene, 0.05, parts=["lens"]), mesh)


def test_child_death_is_cad_error_then_restarts(worker):
    scene = cad.load(resource_path("demo", "demo_part.step"))
    worker.start()
    starts = worker.stats["starts"]
    worker._proc.kill()  # internal on purpose: the fault is a child killed behind the API's back
    worker._proc.join(5)
    with pytest.raises(cad.CADError, match="tessellation worker"):
        # internal on purpose: the next request of any kind finds the child dead
        worker._request(("mesh", "no-such-scene", 0, 0, 0.1, 0.5), 10.0, "testing")
    assert not worker.alive
    part = worker.tessellate_part(scene, 0, 0, 0.1, 0.5)  # a fresh child, the scene resent
    assert worker.stats["starts"] == starts + 1 and part.n_triangles > 0


def test_child_error_is_reported(worker):
    worker.start()
    with pytest.raises(cad.CADError, match="unknown request"):
        worker._request(("nonsense",), 10.0, "testing")  # internal on purpose: a bad message
    assert worker.alive  # an error in a request does not cost the child


def test_overrun_is_cad_error(worker, monkeypatch):
    worker.start()
    monkeypatch.setattr(mesh_worker, "POLL_S", 0.01)
    with pytest.raises(cad.CADError, match="took over"):
        # internal on purpose: a zero budget (no public call has one) overruns at once
        worker._wait(0.0, "testing")  # nothing asked, a zero budget: overruns at once
    assert not worker.alive


def test_start_failure_warns_once_and_falls_back(monkeypatch):
    def refuse(self):
        raise cad.CADError("the tessellation worker could not start: refused")

    monkeypatch.setattr(mesh_worker.MeshWorker, "start", refuse)
    monkeypatch.setattr(mesh_worker, "_shared", None)
    monkeypatch.setattr(mesh_worker, "_shared_failed", False)
    with pytest.warns(cad.CADWarning, match="in this process"):
        assert mesh_worker.shared_worker() is None
    assert mesh_worker.shared_worker() is None  # no second warning (it would fail the run)
    scene = cad.load(resource_path("demo", "demo_part.step"))
    cache = MeshCache(worker=True)
    mesh = cache.get(scene, 0.05, parts=["lens"])
    assert cache.stats["in_worker"] == 0 and not mesh.stats["in_worker"]


def test_auto_meshes_in_child_off_main_thread(worker):
    """The default cache, called from a worker thread (a GUI's render service), uses the child."""
    scene = cad.load(resource_path("demo", "demo_part.step"))
    cache, box = MeshCache(), {}
    t = threading.Thread(target=lambda: box.setdefault("mesh", cache.get(scene, 0.05)))
    t.start()
    t.join()
    assert cache.stats["in_worker"] == len(scene.parts)
    _assert_same(MeshCache(worker=False).get(scene, 0.05), box["mesh"])


def test_auto_uses_child_only_off_main_thread(monkeypatch):
    asked = []
    monkeypatch.setattr(mesh_worker, "shared_worker", lambda: asked.append(1))  # returns None
    cache = MeshCache()
    # internal on purpose: which worker the cache would use, without tessellating
    assert cache._child() is None and not asked
    t = threading.Thread(target=cache._child)
    t.start()
    t.join()
    assert asked == [1]
    assert MeshCache(worker=False)._child() is None and asked == [1]


def test_budget_grows_with_work():
    # internal on purpose: the child's timeout policy, a private helper of cad.mesh_worker
    assert mesh_worker._budget_s(10, 100.0, 1.0) == mesh_worker.BASE_TIMEOUT_S + 10 * mesh_worker.PER_FACE_S
    assert mesh_worker._budget_s(10, 100.0, 0.01) > mesh_worker._budget_s(10, 100.0, 1.0)
    assert mesh_worker._budget_s(20, 100.0, 1.0) > mesh_worker._budget_s(10, 100.0, 1.0)

