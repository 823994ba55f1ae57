"""Level of detail: the deflection a view needs, and meshes cached per power-of-two level.

A camera that orbits at a fixed distance needs the same deflection, so it must never
re-tessellate; zooming in needs finer triangles only once the pixel footprint has shrunk by
more than 2×. Levels are powers of two in mm: a needed deflection d maps to the level
2**floor(log2 d) ≤ d, so a cached mesh is always at least as fine as asked.
"""

from __future__ import annotations

import math
import threading
import time
import weakref
from collections import OrderedDict

import numpy as np
from OCP.TopAbs import TopAbs_FACE

from cad import mesh_worker
from cad.mesh import Mesh
from cad.repair import subshapes
from cad.scene import Scene
from cad.tessellate import combine, face_offsets, select_parts, tessellate_part

# Deflection limits relative to the scene's bounding-box diagonal: below 1e-5 BRepMesh
# produces millions of triangles for no visible gain; above 2 % curved parts turn faceted.
MIN_RELATIVE_DEFLECTION = 1e-5
MAX_RELATIVE_DEFLECTION = 2e-2


def nearest_distance(scene: Scene, eye) -> float:
    """Distance (mm) from ``eye`` to the scene's bounding sphere (0 inside it).

    The sphere rather than the box: the distance then stays the same all around an orbit of
    the scene's centre, so an orbit can never cross a level boundary and re-tessellate.
    """
    lo, hi = scene.bounds
    centre, radius = (lo + hi) / 2, np.linalg.norm(hi - lo) / 2
    return float(max(np.linalg.norm(np.asarray(eye, dtype=float) - centre) - radius, 0.0))


def deflection_for(scene: Scene, camera, pixel_fraction: float = 0.5) -> float:
    """Chordal deflection (mm) whose error stays under ``pixel_fraction`` of a pixel.

    The footprint is taken at the nearest point of the scene's bounding sphere, the worst case
    for any visible part; for an orthographic camera it does not depend on distance.

    Parameters
    ----------
    scene : Scene
    camera : cad.Camera or cad.OrthographicCamera
        Anything with ``eye`` and ``pixel_size_at(distance_mm)``.
    pixel_fraction : float
        Allowed chord error in pixels (> 0).

    Returns
    -------
    float
        Deflection in mm, clamped to [1e-5, 2e-2] × the scene's bounding-box diagonal.
    """
    if not pixel_fraction > 0:
        raise ValueError(f"pixel_fraction must be positive, got {pixel_fraction}")
    size = scene.size
    floor = MIN_RELATIVE_DEFLECTION * size
    # A camera inside the bounds sees something arbitrarily close: use the finest level.
    distance = max(nearest_distance(scene, camera.eye), 1e-3 * size)
    wanted = pixel_fraction * camera.pixel_size_at(distance)
    return float(np.clip(wanted, floor, MAX_RELATIVE_DEFLECTION * size))


def level_of(deflection: float) -> int:
    """Power-of-two level whose deflection 2**level is the largest one ≤ ``deflection``."""
    if not (math.isfinite(deflection) and deflection > 0):
        raise ValueError(f"deflection must be a positive finite length in mm, got {deflection}")
    return math.floor(math.log2(deflection))


class MeshCache:
    """Tessellations per (part, deflection level), reused while the level does not change.

    ``get`` returns the very same :class:`Mesh` object for a repeated request, so consumers
    can key their own caches (e.g. a BVH) on the mesh's identity. Per scene, the
    ``max_levels`` most recently used levels are kept (a zoom sweep would otherwise hoard
    every fine mesh it passed through).

    Parameters
    ----------
    angular_deflection : float, radians
    max_levels : int
    worker : bool or None
        Mesh in the tessellation child process (:mod:`cad.mesh_worker`), which keeps
        BRepMesh from holding this process's GIL: True always, False never, None (default)
        when called off the main thread (a GUI's render worker), not from the main thread
        (a CLI render, where the child's ~1 s start-up would only add). The meshes are the
        same either way; a child that cannot start falls back to in-process meshing.

    Attributes
    ----------
    stats : dict
        ``gets``, ``hits`` and ``misses`` (per part), ``tessellations`` (parts meshed),
        ``in_worker`` (of those, meshed in the child), ``evictions`` (levels dropped).
    """

    def __init__(self, angular_deflection: float = 0.5, max_levels: int = 4, *,
                 worker: bool | None = None):
        if max_levels < 1:
            raise ValueError(f"max_levels must be at least 1, got {max_levels}")
        self.angular_deflection = float(angular_deflection)
        self.max_levels = int(max_levels)
        self.worker = worker
        # scene -> level -> ({part index: PartMesh}, {part indices: combined Mesh})
        self._scenes: weakref.WeakKeyDictionary[Scene, OrderedDict[int, tuple[dict, dict]]] = (
            weakref.WeakKeyDictionary())
        self.stats = {"gets": 0, "hits": 0, "misses": 0, "tessellations": 0, "in_worker": 0,
                      "evictions": 0}
        self._lock = threading.Lock()

    def get(self, scene: Scene, deflection: float, *, parts=None) -> Mesh:
        """Mesh of the scene at the level of ``deflection`` (mm), tessellating only what is new.

        Thread-safe: tessellation runs in workers, and BRepMesh writes its triangulation onto
        the shared shape, so two workers must never mesh one part at once.
        """
        with self._lock:
            return self._get(scene, level_of(deflection), tuple(select_parts(scene, parts)))

    def _get(self, scene: Scene, level: int, indices: tuple[int, ...]) -> Mesh:
        self.stats["gets"] += 1
        part_meshes, combined = self._level(scene, level)
        if indices in combined:
            self.stats["hits"] += len(indices)
            return combined[indices]
        t0 = time.perf_counter()
        offsets = face_offsets(scene)
        child = self._child() if any(i not in part_meshes for i in indices) else None
        for i in indices:
            if i in part_meshes:
                self.stats["hits"] += 1
                continue
            self.stats["misses"] += 1
            self.stats["tessellations"] += 1
            part_meshes[i] = self._tessellate(child, scene, i, offsets, 2.0**level)
        mesh = combine([part_meshes[i] for i in indices], scene, 2.0**level, level=level,
                       time_ms=(time.perf_counter() - t0) * 1e3, in_worker=child is not None)
        combined[indices] = mesh
        return mesh

    def _child(self):
        """The tessellation child to use for this call, or None to mesh in process."""
        use = self.worker
        if use is None:
            use = threading.current_thread() is not threading.main_thread()
        return mesh_worker.shared_worker() if use else None

    def _tessellate(self, child, scene: Scene, i: int, offsets: list[int], deflection: float):
        if child is None:
            return tessellate_part(scene.parts[i], i, offsets[i], deflection,
                                   self.angular_deflection)
        self.stats["in_worker"] += 1
        return child.tessellate_part(scene, i, offsets[i], deflection, self.angular_deflection,
                                     n_faces=len(subshapes(scene.parts[i].shape, TopAbs_FACE)))

    def _level(self, scene: Scene, level: int) -> tuple[dict, dict]:
        """The (part meshes, combined meshes) of one level, most recently used last."""
        levels = self._scenes.setdefault(scene, OrderedDict())
        if level not in levels:
            levels[level] = ({}, {})
            while len(levels) > self.max_levels:
                levels.popitem(last=False)
                self.stats["evictions"] += 1
        levels.move_to_end(level)
        return levels[level]

    def clear(self) -> None:
        with self._lock:
            self._scenes.clear()
