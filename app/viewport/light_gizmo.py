"""Light direction gizmo: an arrow per directional light and a draggable handle at its tip.

The gizmo is drawn in an overlay layer of the render window (a second renderer, layer 1,
with its own copy of the scene camera), so it stays visible and grabbable over the spectral
image, which covers the 3-D scene at rest. Dragging a handle turns its arrow live (viewport
only); the release reports the new travel direction once, ``on_moved(index, vector)``, and
the window sets it in the light model (:func:`set_light_direction`): the sliders follow and
the usual render runs. The light travels from the handle towards the scene's centre.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import replace

import numpy as np
import pyvista as pv
from vtkmodules.vtkInteractionWidgets import vtkHandleWidget, vtkSphereHandleRepresentation
from vtkmodules.vtkRenderingCore import vtkActor, vtkCamera, vtkPolyDataMapper, vtkRenderer

#: arrow geometry, in units of the scene's bounding-box diagonal: it starts this far from the
#: centre and is this long, so its tip (the handle) sits at TAIL - LENGTH from the centre
TAIL, LENGTH = 0.9, 0.3
#: handle size on screen, pixels (VTK sizes sphere handles in display units)
HANDLE_PX = 30
ARROW_RGB, HANDLE_RGB, ACTIVE_RGB = (1.0, 0.84, 0.0), (1.0, 0.55, 0.1), (1.0, 1.0, 1.0)


def set_light_direction(model, index: int, vector) -> None:
    """Set the travel direction of the ``index``-th directional light of ``model`` (one value)."""
    lights = list(model.sources)
    k = [i for i, light in enumerate(lights) if light.kind == "directional"][index]
    lights[k] = replace(lights[k], vector=tuple(float(x) for x in vector))
    model.sources = tuple(lights)


def direction_from(handle, centre) -> np.ndarray | None:
    """Unit travel direction of a light whose handle is at ``handle`` (None at the centre)."""
    d = np.asarray(centre, float) - np.asarray(handle, float)
    n = float(np.linalg.norm(d))
    return d / n if n > 1e-12 else None


class LightGizmo:
    """Arrows and handles in an overlay renderer of ``plotter``; see the module docstring."""

    def __init__(self, plotter, on_moved):
        self._plotter, self._on_moved = plotter, on_moved
        self.overlay = vtkRenderer()
        self.overlay.SetLayer(1)
        self.overlay.InteractiveOff()  # camera navigation stays with the scene's renderer
        self.overlay.SetActiveCamera(vtkCamera())
        window = plotter.render_window
        window.SetNumberOfLayers(max(2, window.GetNumberOfLayers()))
        window.AddRenderer(self.overlay)
        self._sync_tag = self.overlay.AddObserver("StartEvent", self._sync_camera)
        self._centre, self._size = np.zeros(3), 1.0
        self._items: list[tuple] = []  # (widget, representation, arrow actor, observer tags)

    # ------------------------------------------------------------------ lights
    def set_lights(self, directions: list, bounds) -> None:
        """One arrow and handle per travel direction, around the centre of ``bounds``.

        The handles are kept when their number does not change: a release sets the model,
        which calls this from inside the widget's own callback, so it must not delete it.
        """
        lo, hi = (np.asarray(b, float) for b in bounds)
        self._centre, self._size = (lo + hi) / 2, float(np.linalg.norm(hi - lo))
        units = [np.asarray(d, float) / np.linalg.norm(d) for d in directions]
        if len(units) != len(self._items):
            self._clear()
            self._items = [self._add(i) for i in range(len(units))]
        for (_widget, rep, actor, _tags), d in zip(self._items, units, strict=True):
            rep.SetWorldPosition(self.tip(d))
            self._draw_arrow(actor, d)

    def _add(self, i: int) -> tuple:
        actor = vtkActor()
        actor.SetMapper(vtkPolyDataMapper())
        actor.GetProperty().SetColor(*ARROW_RGB)
        actor.GetProperty().SetAmbient(0.35)  # readable from any side, whatever the headlight
        self.overlay.AddActor(actor)
        rep = vtkSphereHandleRepresentation()
        rep.SetHandleSize(HANDLE_PX)
        rep.GetProperty().SetColor(*HANDLE_RGB)
        rep.GetSelectedProperty().SetColor(*ACTIVE_RGB)
        widget = vtkHandleWidget()
        widget.SetInteractor(self._plotter.iren.interactor)
        widget.SetCurrentRenderer(self.overlay)
        widget.SetRepresentation(rep)
        widget.EnabledOn()
        tags = (widget.AddObserver("InteractionEvent", lambda *_: self._dragged(i)),
                widget.AddObserver("EndInteractionEvent", lambda *_: self.release(i)))
        return widget, rep, actor, tags

    def tip(self, d) -> np.ndarray:
        """Where the handle of a light travelling along unit ``d`` sits (the arrow's tip)."""
        return self._centre - np.asarray(d, float) * self._size * (TAIL - LENGTH)

    def _draw_arrow(self, actor, d) -> None:
        arrow = pv.Arrow(start=self._centre - d * self._size * TAIL, direction=d,
                         scale=self._size * LENGTH)
        actor.GetMapper().SetInputData(arrow)

    # ------------------------------------------------------------------ interaction
    def handle_position(self, i: int) -> np.ndarray:
        return np.array(self._items[i][1].GetWorldPosition())

    def direction(self, i: int) -> np.ndarray | None:
        """The travel direction light ``i``'s handle points along now."""
        return direction_from(self.handle_position(i), self._centre)

    def _dragged(self, i: int) -> None:
        d = self.direction(i)
        if d is not None:  # the arrow follows the handle; the model waits for the release
            self._draw_arrow(self._items[i][2], d)

    def release(self, i: int) -> None:
        """End of a drag of handle ``i``: report its direction once (what the widget calls)."""
        d = self.direction(i)
        if d is not None:
            self._on_moved(i, tuple(float(x) for x in d))

    # ------------------------------------------------------------------ drawing
    def _sync_camera(self, *_):
        # a copy, not the shared camera: the overlay's clipping range must cover the arrows
        # (outside the scene's bounds) without touching the scene camera the viewport watches
        cam = self.overlay.GetActiveCamera()
        cam.DeepCopy(self._plotter.renderer.GetActiveCamera())
        self.overlay.ResetCameraClippingRange()

    @contextmanager
    def hidden(self):
        """Leave the gizmo out of what is drawn meanwhile (screenshots of the image layer)."""
        self.overlay.DrawOff()
        try:
            yield
        finally:
            self.overlay.DrawOn()

    def display_position(self, i: int) -> tuple[float, float]:
        """Handle ``i`` in VTK display coordinates (pixels, origin bottom left)."""
        self._sync_camera()
        self.overlay.SetWorldPoint(*self.handle_position(i), 1.0)
        self.overlay.WorldToDisplay()
        x, y, _ = self.overlay.GetDisplayPoint()
        return x, y

    def _clear(self) -> None:
        for widget, _rep, actor, tags in self._items:
            for tag in tags:
                widget.RemoveObserver(tag)
            widget.EnabledOff()
            widget.SetInteractor(None)
            self.overlay.RemoveActor(actor)
        self._items = []

    def close(self) -> None:
        self._clear()
        self.overlay.RemoveObserver(self._sync_tag)
        self._plotter.render_window.RemoveRenderer(self.overlay)
        self.overlay = None
