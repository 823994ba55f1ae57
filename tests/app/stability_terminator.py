"""Stability rows for the shadow terminator (issue 15.2), rows of ``test_stability``'s table.

A Lambertian UV sphere with exact vertex normals at 4k and 40k triangles, lit by a
directional light at 90° to the view (:mod:`bench.accuracy.terminator`): the grey
Lambertian of the G-buffer (cos θi · V) against the analytic sphere, ΔE00 p95 in the
terminator band (|analytic cos θi| < 0.05). The product's default (shadow rays from the
smooth surface) is the method; switched off, the 4k row reads 6.9 (max 14.9).
"""

from __future__ import annotations

import numpy as np

from bench.accuracy import terminator as T

SIZE = 320
#: ΔE00 p95 of the terminator band (the issue's target; its max target is 5)
BAND_P95 = 1.0


def band_p95(name: str) -> tuple[float, np.ndarray]:
    r = T.measure(name, SIZE)
    figures = np.array([r["band_dE00_p95"], r["band_dE00_max"], r["dE00_p95"]])
    return r["band_dE00_p95"], figures


def rows():
    """(case, method, fn, tolerance, what) of each terminator row."""
    for name in T.SPHERES:
        yield "shadow terminator, light at 90° to the view", \
            f"raycast, sphere of {name} triangles", lambda n=name: band_p95(n), BAND_P95, \
            "terminator-band ΔE00 p95 vs the analytic Lambertian sphere"
