"""Compare mode's controller: renders the view against side B in the render worker and shows it.

:class:`CompareController` runs a comparison (:func:`app.core.render_jobs.compare`) after
each finished frame of the view and whenever side B changes (newest wins: a request while
one runs starts again once it is done), puts the comparison's image in the viewport, turns
clicks into pixel probes and exports the comparison. The Compare dock
(:class:`app.qt.qt_compare.QtCompare`) and the wiring (:func:`app.qt.qt_compare.install_compare`)
are in :mod:`app.qt.qt_compare`.
"""

from __future__ import annotations

from PySide6.QtCore import QObject

from app.core import compare, compare_export, render_jobs


class CompareController(QObject):
    """Renders and shows comparisons of the view against side B (see the module docstring).

    Parameters
    ----------
    model : app.core.compare.CompareModel; session : app.qt.qt_session.Session (its worker,
    state and shown frame); viewport : app.viewport.viewport.Viewport; choose_file :
    ``(mode, caption, name, filter) -> path or ""`` (the window's file chooser).
    """

    def __init__(self, model, session, viewport, choose_file, parent=None):
        super().__init__(parent)
        self.model, self.session, self.viewport = model, session, viewport
        self.choose_file = choose_file
        self.comparison = None
        self.shown_rgb = None  # the image last put in the viewport (what the user sees)
        self.probes: list[dict] = []
        self._again = self._closed = False
        self._pick = None
        self._sources = ((model.events.active, self._active_changed),
                         (model.events.b, self.run), (model.events.white, self.run),
                         (model.events.show, self.redisplay), (model.events.split, self.redisplay),
                         (model.events.probe_mode, self._probe_mode_changed),
                         (session.frame_shown, self._frame_shown), (viewport.clicked, self._clicked))
        for signal, slot in self._sources:
            signal.connect(slot)

    # ------------------------------------------------------------------ mode
    def _active_changed(self, active: bool) -> None:
        if active:
            with self.model.events.b.blocked():  # one comparison, run below
                self.model.b = compare.copied_side(self.session.state.to_settings())
            self.run()
            return
        self.comparison, self.shown_rgb, self._pick = None, None, None
        self.model.stats = self.model.probe = None
        frame, request = self.session.frame, self.session.request
        if frame is not None:  # back to the view's own image
            s = request.settings
            self.viewport.show_image(frame.srgb, s.camera, (s.width, s.height))

    def _frame_shown(self, request, frame) -> None:
        if self.model.active and request.final:
            self.run()

    # ------------------------------------------------------------------ comparisons
    def run(self, *_) -> None:
        """Compare the shown view with side B (after the queued renders); a request while one
        runs starts again once it is done."""
        if not self.model.active or self.session.request is None:
            return
        if self.model.busy:
            self._again = True
            return
        base, white = self.session.request.settings, self.model.white
        sides = compare.Sides(b=dict(self.model.b))
        self.model.busy = True
        self.session.worker.call_async(render_jobs.compare, self._done, self._failed,
                                       args=(base, sides, white))

    def _done(self, cmp) -> None:
        if self._closed:
            return
        self.model.busy = False
        again, self._again = self._again, False
        if again:  # side B or the view changed meanwhile: this comparison is stale
            self.run()
            return
        if not self.model.active:
            return
        self.comparison, self.probes, self._pick = cmp, [], None
        self.model.probe = None
        self.model.stats = {**cmp.stats, "basis": cmp.basis}
        self.redisplay()

    def _failed(self, exc) -> None:
        if self._closed:
            return
        self.model.busy = self._again = False
        self.session.notifier.error("Compare", exc)

    def redisplay(self, *_) -> None:
        """Put the comparison's image (:data:`app.core.compare.SHOW`) in the viewport."""
        cmp = self.comparison
        if cmp is None or not self.model.active:
            return
        img = compare_export.shown_image(cmp, self.model.show, self.model.split)
        s = cmp.settings_a
        if self.viewport.show_image(img, s.camera, (s.width, s.height)):
            self.shown_rgb = img

    # ------------------------------------------------------------------ probes
    def _probe_mode_changed(self, *_) -> None:
        self._pick = None

    def _clicked(self, x: int, y: int) -> None:
        cmp = self.comparison
        if cmp is None or not self.model.active:
            return
        h, w = cmp.mask.shape
        if not (0 <= x < w and 0 <= y < h):
            return  # the view was resized since: the click is not on this comparison
        self.probe(x, y)

    def probe(self, x: int, y: int) -> None:
        """A click at viewport pixel (x, y): the pixel under it on both sides ("same"), or the
        pair's next pick (of the side under the click; in the ΔE map, first A then B)."""
        m, cmp = self.model, self.comparison
        picked = compare_export.picked_pixel(m.show, m.split, cmp.mask.shape, x, y)
        if picked is None:
            return  # a margin of the side-by-side view: no pixel there
        side, px, py = picked
        if m.probe_mode == "same":
            result = compare.pixel_probe(cmp, ("A", px, py), ("B", px, py))
        elif self._pick is None:
            self._pick = (side or "A", px, py)
            first = compare.pixel_probe(cmp, self._pick, self._pick)["first"]
            m.probe = {"first": first, "second": None, "delta_E": None}
            return
        else:
            result, self._pick = compare.pixel_probe(cmp, self._pick, (side or "B", px, py)), None
        self.probes.append(result)
        m.probe = result

    # ------------------------------------------------------------------ export
    def export_dialog(self) -> None:
        path = self.choose_file("save", "Export comparison", "compare.json", "Comparison (*.json)")
        if path:
            self.export(path)

    def export(self, path) -> None:
        """Write the comparison's files beside ``path`` in the worker
        (:func:`app.core.compare_export.export_comparison`)."""
        cmp, probes = self.comparison, list(self.probes)
        if cmp is None:
            self.session.notifier.error("Export comparison", "no comparison yet: enter compare mode first")
            return
        self.session.worker.call_async(render_jobs.export_comparison,
                                       lambda paths: self.session.exported.emit("compare", paths),
                                       lambda exc: self.session.notifier.error("Export comparison", exc),
                                       args=(cmp, path, probes))

    def close(self) -> None:
        self._closed = True
        for signal, slot in self._sources:
            signal.disconnect(slot)
