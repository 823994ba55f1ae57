"""Geometry-side knobs: tessellation chord error and image resolution / supersampling.

Each setting runs a cold product render (fresh :class:`app.core.pipeline.Pipeline` on the same
scene: tessellation, BVH, ray casting, shading, relight, display) and is timed as a whole.
"""

from __future__ import annotations

import numpy as np

from app.core.pipeline import Pipeline
from bench.accuracy.knobs import Context, Point, knob, point, timed


def _fresh(ctx: Context, **changes) -> Pipeline:
    p = Pipeline(ctx.pipe.scene, ctx.pipe.settings.with_(**changes))
    p._camera_override = ctx.pipe._camera_override
    return p


@knob("tessellation", "Tessellation chord error (pixels)", "cold render time (ms)")
def tessellation(ctx: Context) -> list[Point]:
    default = ctx.pipe.settings.pixel_fraction
    values = (0.25, 0.5, 1.0, 2.0, 4.0) if ctx.quick else (0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
    out = []
    for pf in values:
        p = _fresh(ctx, pixel_fraction=pf)
        frame, ms = timed(p.render, repeat=1)
        pt = point(ctx, f"{pf:g} px", pf, ms, frame.XYZ, hit=frame.hit, default=(pf == default))
        pt.extra["triangles"] = frame.stats["triangles"]
        out.append(pt)
    return out


def _resample(XYZ: np.ndarray, hit: np.ndarray, factor: float, shape: tuple) -> tuple:
    """Bring an image rendered at ``factor`` × the view back to ``shape`` (box / nearest)."""
    if factor >= 1:
        k = int(factor)
        h, w = shape
        box = lambda a: a.reshape(h, k, w, k, *a.shape[2:]).mean(axis=(1, 3))  # noqa: E731
        return box(XYZ.astype(float)), box(hit.astype(float)) > 0
    k = int(round(1 / factor))
    up = lambda a: np.repeat(np.repeat(a, k, axis=0), k, axis=1)  # noqa: E731
    return up(XYZ), up(hit)


@knob("resolution", "Resolution and supersampling (vs box-filtered truth, silhouettes included)",
      "cold render time (ms)")
def resolution(ctx: Context) -> list[Point]:
    s = ctx.pipe.settings
    out = []
    for factor in ((0.5, 1, 2, 3) if ctx.quick else (0.25, 0.5, 1, 2, 3, 4)):
        w, h = int(s.width * factor), int(s.height * factor)
        p = _fresh(ctx, width=w, height=h)
        frame, ms = timed(p.render, repeat=1)
        XYZ, hit = _resample(frame.XYZ, frame.hit, factor, (s.height, s.width))
        label = f"{factor:g}× ({w}×{h})" if factor < 1 else f"{int(factor)}×{int(factor)} spp"
        out.append(point(ctx, label, factor, ms, XYZ, hit=hit, interior=False, kind="box",
                         default=(factor == 1)))
    return out


@knob("terminator", "Shadow terminator: blocked shadow rays retried from the smooth surface",
      "ray cast time (ms)")
def terminator(ctx: Context) -> list[Point]:
    """The demo view with the knob on and off, timed by its ray cast alone (mesh and BVH
    kept); ``extra``: the Lambertian 4k-triangle sphere against its analytic answer
    (:mod:`bench.accuracy.terminator`), where the knob matters most."""
    import cad
    from bench.accuracy import terminator as sphere

    out = []
    for on in (True, False):
        p = _fresh(ctx, terminator=on)
        frame = p.render()
        _, ms = timed(cad.raycast, p._tracer, p.camera(), p.lights(), terminator=on)
        pt = point(ctx, "smooth retry" if on else "flat triangle", on, ms, frame.XYZ,
                   hit=frame.hit, default=on)
        r = sphere.measure("4k", terminator=on)
        pt.extra.update({f"sphere_4k_{k}": r[k] for k in ("band_dE00_p95", "band_dE00_max",
                                                          "dE00_p95")})
        out.append(pt)
    return out
