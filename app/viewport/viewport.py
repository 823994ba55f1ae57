"""PyVista viewport: raster preview while the camera moves, the spectral image at rest.

The tessellated mesh is drawn by VTK (part colours, a headlight) so orbit, pan and
zoom stay interactive. Every camera change restarts a debounce timer; when the camera
has rested for ``REST_MS`` the viewport emits ``camera_rested(CameraSpec, w, h)`` and
the session renders exactly that camera. The spectral frame is shown pixel for pixel
as a 2-D image actor over the 3-D scene (an image layer), and hidden again as soon as
the camera moves, so a stale image is never shown over a different view.
"""

from __future__ import annotations

import contextlib

import numpy as np
import pyvista as pv
from PySide6.QtCore import QEvent, Qt, QTimer, Signal
from PySide6.QtWidgets import QVBoxLayout, QWidget
from pyvistaqt import QtInteractor
from vtkmodules.vtkRenderingCore import vtkActor2D, vtkImageMapper

from app.core.settings import CameraSpec
from app.viewport.emitter_outlines import EmitterOutlines
from app.viewport.light_gizmo import LightGizmo

REST_MS = 150
CLICK_SLOP_PX = 3
BACKGROUND = (0.16, 0.16, 0.19)
PREVIEW_GREY = (0.7, 0.7, 0.72)
MULTI_SAMPLES = 0


def mesh_to_polydata(mesh) -> pv.PolyData:
    """A ``cad.Mesh`` as PolyData with a ``part`` cell array (triangle -> part index)."""
    tris = np.asarray(mesh.triangles, dtype=np.int64)
    faces = np.column_stack([np.full(len(tris), 3, dtype=np.int64), tris]).ravel()
    poly = pv.PolyData(np.asarray(mesh.vertices, dtype=float), faces)
    poly.cell_data["part"] = np.asarray(mesh.part_ids, dtype=np.int32)
    return poly


def camera_spec(vtk_camera) -> CameraSpec:
    """The VTK camera as plain data (VTK's view angle is vertical, like ``cad.Camera``)."""
    return CameraSpec(view="custom", eye=tuple(map(float, vtk_camera.GetPosition())),
                      target=tuple(map(float, vtk_camera.GetFocalPoint())),
                      up=tuple(map(float, vtk_camera.GetViewUp())),
                      fov_deg=float(vtk_camera.GetViewAngle()))


class Viewport(QWidget):
    """The centre widget: a :class:`pyvistaqt.QtInteractor` with a spectral image layer."""

    camera_rested = Signal(object, int, int)
    clicked = Signal(int, int)  # render-window pixel (x, y), y down; a click without a drag
    part_clicked = Signal(int, int)  # the same, with Ctrl held (pick a part; a plain click probes)
    light_moved = Signal(int, object)  # directional light index, new travel direction (gizmo)

    def __init__(self, parent=None):
        super().__init__(parent)
        # no MSAA: under Mesa's software GL (llvmpipe, Xvfb, VMs) pyvista's default 8 samples
        # make every draw of the view ~4x slower, and each one blocks the GUI thread
        self.plotter = QtInteractor(self, auto_update=False, multi_samples=MULTI_SAMPLES)
        self.plotter.set_background(BACKGROUND)
        # pyvistaqt reads dropped files itself (pyvista.read fails on STEP): let drops reach
        # the main window, which opens them like File ▸ Open
        self.plotter.interactor.setAcceptDrops(False)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.plotter.interactor)
        self._rest = QTimer(self, singleShot=True, interval=REST_MS)
        self._rest.timeout.connect(self._emit_rest)
        self._image_mapper = vtkImageMapper()
        self._image_mapper.SetColorWindow(255.0)
        self._image_mapper.SetColorLevel(127.5)
        self._image_actor = vtkActor2D()
        self._image_actor.SetMapper(self._image_mapper)
        self._image_actor.VisibilityOff()
        self.plotter.renderer.AddViewProp(self._image_actor)
        self._shown_camera = self._known_camera = None
        self._poly, self._part_names = None, ()
        self.light_gizmo = LightGizmo(self.plotter, self.light_moved.emit)
        self.emitters = EmitterOutlines(self.light_gizmo.overlay)
        self._observer = self.plotter.camera.AddObserver("ModifiedEvent", self._camera_moved)
        self.image_shown = False
        self._press = None
        self.plotter.interactor.installEventFilter(self)

    def eventFilter(self, obj, event):
        kind = event.type()
        if kind == QEvent.MouseButtonPress and event.button() == Qt.LeftButton:
            self._press = event.position()
        elif kind == QEvent.MouseButtonRelease and event.button() == Qt.LeftButton and self._press:
            moved = (event.position() - self._press).manhattanLength()
            self._press = None
            if moved <= CLICK_SLOP_PX:
                ratio = self.plotter.interactor.devicePixelRatioF()
                ctrl = bool(event.modifiers() & Qt.ControlModifier)
                (self.part_clicked if ctrl else self.clicked).emit(int(event.position().x() * ratio),
                                                                   int(event.position().y() * ratio))
        return False

    # ------------------------------------------------------------------ scene
    @property
    def mesh(self):
        """The whole preview mesh (``pyvista.PolyData``, hidden parts included), or None."""
        return self._poly

    def part_at(self, x: int, y: int) -> str | None:
        """The name of the shown part under render-window pixel (x, y) (y down), or None.

        Picks the preview mesh (hidden parts are not in it) even while the spectral image
        covers it: both show the same camera.
        """
        actor = self.plotter.actors.get("preview")
        if actor is None:
            return None
        from vtkmodules.vtkRenderingCore import vtkCellPicker

        picker = vtkCellPicker()
        picker.SetTolerance(1e-4)
        picker.PickFromListOn()
        picker.AddPickList(actor)
        shown = actor.GetVisibility()
        actor.SetVisibility(True)  # pickers skip hidden actors; nothing is drawn in between
        try:
            height = self.plotter.render_window.GetSize()[1]
            hit = picker.Pick(float(x), float(height - 1 - y), 0.0, self.plotter.renderer)
        finally:
            actor.SetVisibility(shown)
        if not hit or picker.GetCellId() < 0:
            return None
        part = int(picker.GetDataSet().GetCellData().GetArray("part").GetValue(picker.GetCellId()))
        return self._part_names[part] if 0 <= part < len(self._part_names) else None

    @property
    def part_names(self) -> tuple:
        """The preview mesh's part names, in the order of its ``part`` cell array."""
        return self._part_names

    def set_mesh(self, mesh, colors: list[tuple], bounds) -> None:
        """Replace the preview mesh; ``colors`` per part index (RGB 0–1)."""
        self._poly, self._part_names = None, ()
        if mesh is not None and mesh.n_triangles:
            poly = mesh_to_polydata(mesh)
            rgb = np.array([colors[i] if i < len(colors) and colors[i] else PREVIEW_GREY
                            for i in range(len(mesh.part_names) or 1)], float)
            self._part_rgb = (rgb * 255).astype(np.uint8)  # per part index
            poly.cell_data["rgb"] = self._part_rgb[poly.cell_data["part"]]
            self._poly, self._part_names = poly, tuple(mesh.part_names)
        self.bounds = bounds
        self.set_hidden_parts(())

    def set_part_colors(self, colors: dict) -> bool:
        """Paint the named parts of the preview in ``colors`` (name -> RGB 0–1), e.g. their
        colours in the last full render (:func:`app.core.preview_colors.part_preview_colors`).

        Updates the cell colours in place (no new actor); False when nothing changed.
        """
        if self._poly is None:
            return False
        new = self._part_rgb.copy()
        for i, name in enumerate(self._part_names[:len(new)]):
            if name in colors:
                new[i] = np.clip(np.round(np.asarray(colors[name]) * 255), 0, 255)
        if np.array_equal(new, self._part_rgb):
            return False
        self._part_rgb = new
        self._poly.cell_data["rgb"] = new[self._poly.cell_data["part"]]
        actor = self.plotter.actors.get("preview")
        shown = actor.mapper.dataset if actor is not None else None  # the mapper's input is a filter's output
        if shown is not None:
            shown.cell_data["rgb"] = new[shown.cell_data["part"]]
            shown.Modified()
        if not self.image_shown:
            self.refresh()
        return True

    def set_hidden_parts(self, hidden) -> None:
        """Leave the named parts out of the raster preview (the render leaves them out too)."""
        self.plotter.remove_actor("preview", render=False)
        if self._poly is not None:
            hidden_ids = [i for i, n in enumerate(self._part_names) if n in set(hidden)]
            keep = np.nonzero(~np.isin(self._poly.cell_data["part"], hidden_ids))[0]
            if keep.size:
                shown = self._poly.extract_cells(keep).extract_surface(algorithm="dataset_surface")
                actor = self.plotter.add_mesh(shown, scalars="rgb", rgb=True, name="preview",
                                              smooth_shading=True, reset_camera=False, render=False)
                actor.SetVisibility(not self.image_shown)
        self.refresh()

    def set_lights(self, directions: list, bounds, sources=()) -> None:
        """Arrows showing where each directional light comes from, with draggable handles,
        and outlines of the rect, sphere and point lights among ``sources`` (LightSpecs)."""
        self.light_gizmo.set_lights(directions, bounds)
        self.emitters.set_lights(sources, bounds)
        self.refresh()

    # ------------------------------------------------------------------ camera
    def set_camera(self, cam) -> None:
        """Put the VTK camera where a ``cad.Camera`` (or CameraSpec with eye) is."""
        c = self.plotter.camera
        c.SetPosition(*map(float, cam.eye))
        c.SetFocalPoint(*map(float, cam.target))
        c.SetViewUp(*map(float, cam.up))
        c.SetViewAngle(float(cam.fov_deg))
        self.plotter.renderer.ResetCameraClippingRange()
        self.refresh()

    def camera_spec(self) -> CameraSpec:
        return camera_spec(self.plotter.camera)

    def pixel_size(self) -> tuple[int, int]:
        w, h = self.plotter.window_size
        return int(w), int(h)

    def _camera_moved(self, *_):
        spec = self.camera_spec()
        if spec == self._known_camera:  # clipping-range updates modify the camera too
            return
        self._known_camera = spec
        if self._shown_camera is not None and spec != self._shown_camera:
            self._image_actor.VisibilityOff()
            self._show_3d(True)
            self.image_shown = False
        self._rest.start()

    def _emit_rest(self):
        self.plotter.renderer.ResetCameraClippingRange()
        w, h = self.pixel_size()
        self.camera_rested.emit(self.camera_spec(), w, h)

    def resizeEvent(self, event):
        super().resizeEvent(event)
        self._image_actor.VisibilityOff()
        self._show_3d(True)
        self.image_shown = False
        self._rest.start()

    # ------------------------------------------------------------------ image layer
    def show_image(self, rgb8: np.ndarray, camera: CameraSpec, size: tuple[int, int]) -> bool:
        """Show a frame rendered for ``camera`` at full ``size`` (w, h) (a pass may be smaller).

        Returns False, showing nothing, when the view moved or was resized since.
        """
        w, h = self.pixel_size()
        if camera != self.camera_spec() or tuple(size) != (w, h):
            return False
        img = _fit(rgb8, w, h)
        data = pv.ImageData(dimensions=(w, h, 1))
        data.point_data["rgb"] = np.ascontiguousarray(img[::-1].reshape(-1, 3))  # VTK rows go up
        self._image_mapper.SetInputData(data)
        self._image_actor.VisibilityOn()
        self._show_3d(False)  # the image covers the view: no need to raster the mesh behind it
        self._shown_camera = camera
        self.image_shown = True
        self.refresh()
        return True

    def hide_image(self) -> None:
        self._image_actor.VisibilityOff()
        self._show_3d(True)
        self.image_shown = False
        self.refresh()

    def _show_3d(self, visible: bool) -> None:
        for actor in self.plotter.renderer.actors.values():
            if actor is not self._image_actor:
                actor.SetVisibility(visible)

    def refresh(self) -> None:
        self.plotter.render()

    def screenshot(self, gizmo: bool = False) -> np.ndarray:
        """What the viewport shows now, (H, W, 3) uint8; the light gizmo only if ``gizmo``."""
        with self.light_gizmo.hidden() if not gizmo else contextlib.nullcontext():
            self.plotter.render()
            return np.asarray(self.plotter.screenshot(return_img=True))[..., :3]

    def close_viewport(self) -> None:
        self._rest.stop()
        self.plotter.interactor.removeEventFilter(self)
        self.plotter.camera.RemoveObserver(self._observer)
        self._image_mapper.SetInputData(None)
        self.plotter.renderer.RemoveViewProp(self._image_actor)
        self._image_actor = self._image_mapper = None
        self.emitters.close()
        self.light_gizmo.close()
        self.plotter.close()


def _fit(rgb8: np.ndarray, w: int, h: int) -> np.ndarray:
    """Nearest-neighbour scale (quarter-resolution passes) to exactly (h, w)."""
    ih, iw = rgb8.shape[:2]
    if (iw, ih) == (w, h):
        return rgb8
    rows = np.minimum((np.arange(h) * ih) // h, ih - 1)
    cols = np.minimum((np.arange(w) * iw) // w, iw - 1)
    # np.take, not fancy indexing: ~5x faster here (2 ms against 11 ms for a quarter pass
    # at 718×759), and this runs on the GUI thread for every quarter-resolution frame
    return np.take(np.take(rgb8, rows, axis=0), cols, axis=1)
