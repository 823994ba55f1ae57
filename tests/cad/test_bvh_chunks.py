"""A large mesh's BVH is built from several embree geometries (GIL switches between them):
the G-buffer must not change."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

import cad
from cad.lod import MeshCache
from resources import path as resource_path

raycast_module = importlib.import_module("cad.raycast")  # cad.raycast is also the function


@pytest.fixture(scope="module")
def mesh():
    scene = cad.load(resource_path("demo", "demo_part.step"))
    return MeshCache(worker=False).get(scene, 0.05)


def _gbuffer(mesh, chunk, monkeypatch):
    monkeypatch.setattr(raycast_module, "BVH_CHUNK_TRIANGLES", chunk)
    tracer = cad.Tracer(mesh)
    cam = cad.standard_view(mesh.bounds, "iso", width=160, height=120)
    return tracer, cad.raycast(tracer, cam, [cad.DirectionalLight(direction=(-1, -0.5, -1))])


def test_chunked_bvh_same_gbuffer(mesh, monkeypatch):
    assert mesh.n_triangles > 3 * 4096  # several chunks below
    one_tracer, one = _gbuffer(mesh, 10**9, monkeypatch)
    many_tracer, many = _gbuffer(mesh, 4096, monkeypatch)
    assert isinstance(many_tracer.scene, raycast_module._ChunkedScene)
    assert not isinstance(one_tracer.scene, raycast_module._ChunkedScene)
    assert np.array_equal(one.hit, many.hit)
    for name in ("part_id", "face_id", "depth", "visibility", "theta_i", "theta_o"):
        assert np.array_equal(getattr(one, name), getattr(many, name)), name


def test_chunked_primid_indexes_the_mesh(mesh, monkeypatch):
    """Rays aimed at chosen triangles' centroids report those triangles' mesh indices."""
    monkeypatch.setattr(raycast_module, "BVH_CHUNK_TRIANGLES", 4096)
    tracer = cad.Tracer(mesh)
    unit = tracer.to_frame(mesh.vertices)
    picks = np.array([0, 4095, 4096, 9000, mesh.n_triangles - 1])
    centroids = unit[mesh.triangles[picks]].mean(axis=1)
    normals = tracer.tri_normals[picks].astype(float)
    origins = (centroids + 1e-3 * normals).astype(np.float32)
    res = tracer.scene.run(origins, (-normals).astype(np.float32), output=1)
    assert np.array_equal(res["primID"], picks)
    miss = tracer.scene.run(np.full((1, 3), 50, np.float32), np.ones((1, 3), np.float32), output=1)
    assert miss["primID"][0] == -1
