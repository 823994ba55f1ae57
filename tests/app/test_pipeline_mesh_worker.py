"""Pipeline(mesh_worker=...): where its tessellation stage meshes (cad.mesh_worker)."""

from __future__ import annotations

import numpy as np

import cad
from app.core.pipeline import Pipeline
from cad import mesh_worker
from resources import path as resource_path


def test_default_follows_the_thread_and_true_uses_the_child():
    scene = cad.load(resource_path("demo", "demo_part.step"))
    assert Pipeline(scene)._mesh_cache.worker is None  # auto: the child only off the main thread
    here = Pipeline(scene, mesh_worker=False).mesh()
    try:
        there = Pipeline(scene, mesh_worker=True).mesh()
    finally:
        mesh_worker.shutdown()
    assert there.stats["in_worker"] and not here.stats["in_worker"]
    assert np.array_equal(here.triangles, there.triangles)
    assert np.array_equal(here.vertices, there.vertices)
