"""Where the positioned lights are: a thin outline per rect light (with a tick along the
side it emits on), a small sphere per sphere light, a dot per point light.

Drawn in the light gizmo's overlay renderer (:class:`app.viewport.light_gizmo.LightGizmo`),
so they show over the spectral image and leave the image's screenshots alone. Plain
geometry from :class:`app.core.settings.LightSpec`; nothing here is interactive.
"""

from __future__ import annotations

import numpy as np
import pyvista as pv
from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper

EMITTER_RGB = (1.0, 0.84, 0.0)  # the gizmo's arrow colour
OUTLINE_PX = 2.0
#: a rect's emitting-side tick, a point light's dot: in units of the scene's diagonal
TICK, DOT = 0.08, 0.02


def rect_outline(center, u, v, tick: float) -> pv.PolyData:
    """The rectangle ``center ± u/2 ± v/2`` as a closed line, and a ``tick`` mm line from its
    centre along ``u × v`` (the side it lights)."""
    c, u, v = (np.asarray(x, float) for x in (center, u, v))
    corners = [c + su * u / 2 + sv * v / 2 for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    n = np.cross(u, v)
    points = np.array([*corners, c, c + n / np.linalg.norm(n) * tick])
    lines = np.array([5, 0, 1, 2, 3, 0, 2, 4, 5])
    return pv.PolyData(points, lines=lines)


def emitter_mesh(spec, diagonal: float) -> pv.PolyData | None:
    """The outline of a rect, sphere or point light (None for other kinds)."""
    if spec.kind == "rect":
        return rect_outline(spec.vector, spec.u, spec.v, TICK * diagonal)
    if spec.kind == "sphere":
        return pv.Sphere(radius=spec.radius, center=spec.vector, theta_resolution=16, phi_resolution=12)
    if spec.kind == "point":
        return pv.Sphere(radius=DOT * diagonal, center=spec.vector, theta_resolution=8, phi_resolution=6)
    return None


class EmitterOutlines:
    """The outlines in ``renderer`` (the gizmo's overlay); see the module docstring."""

    def __init__(self, renderer):
        self._renderer = renderer
        self._actors: list = []

    def set_lights(self, sources, bounds) -> None:
        """Draw the positioned lights of ``sources`` (LightSpecs) for a scene of ``bounds``."""
        self.clear()
        lo, hi = (np.asarray(b, float).ravel() for b in bounds)
        diagonal = float(np.linalg.norm(hi - lo)) or 1.0
        for spec in sources:
            mesh = emitter_mesh(spec, diagonal)
            if mesh is not None:
                self._actors.append(self._add(mesh))

    def _add(self, mesh) -> vtkActor:
        actor = vtkActor()
        mapper = vtkPolyDataMapper()
        mapper.SetInputData(mesh)
        actor.SetMapper(mapper)
        prop = actor.GetProperty()
        prop.SetColor(*EMITTER_RGB)
        prop.SetAmbient(0.6)  # an emitter: bright from every side
        prop.SetLineWidth(OUTLINE_PX)
        self._renderer.AddActor(actor)
        return actor

    @property
    def count(self) -> int:
        """How many lights are drawn."""
        return len(self._actors)

    def clear(self) -> None:
        for actor in self._actors:
            self._renderer.RemoveActor(actor)
        self._actors = []

    def close(self) -> None:
        self.clear()
        self._renderer = None
