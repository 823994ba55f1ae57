"""The loaded CAD scene: named parts with their kernel shapes, colours and materials."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
from OCP.Bnd import Bnd_Box
from OCP.BRepBndLib import BRepBndLib
from OCP.TopoDS import TopoDS_Shape


@dataclass(eq=False)
class Part:
    """One solid (or, for shell and surface models, one shell) of a scene.

    Attributes
    ----------
    name : str
        Unique within its scene (instance name from the file; suffixed when repeated).
    shape : OCP.TopoDS.TopoDS_Shape
        Kernel shape, placed in scene coordinates (mm).
    color : (3,) float in [0, 1] or None
        Linear RGB colour from the file (OCCT converts STEP's sRGB values to linear).
    material : str or None
        Material name from the file (STEP ``material name`` property), when present.
    """

    name: str
    shape: TopoDS_Shape
    color: tuple[float, float, float] | None = None
    material: str | None = None

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (lo, hi), each (3,) mm."""
        return shape_bounds(self.shape)


@dataclass(eq=False)
class Scene:
    """Everything :func:`cad.load` read from one file.

    Attributes
    ----------
    parts : list of Part
    path : Path or None
        The source file (None for scenes built in code).
    warnings : list of str
        One line per repair or approximation made while loading.
    """

    parts: list[Part]
    path: Path | None = None
    warnings: list[str] = field(default_factory=list)

    @property
    def part_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parts)

    @cached_property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (lo, hi) of all parts, each (3,) mm."""
        if not self.parts:
            raise ValueError("an empty scene has no bounds")
        boxes = np.array([p.bounds() for p in self.parts])  # (P, 2, 3)
        return boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)

    @property
    def size(self) -> float:
        """Diagonal of the bounding box, mm."""
        lo, hi = self.bounds
        return float(np.linalg.norm(hi - lo))


def shape_bounds(shape: TopoDS_Shape) -> tuple[np.ndarray, np.ndarray]:
    """Conservative axis-aligned bounds (lo, hi) of a shape, each (3,) mm.

    Exact for analytic faces; a B-spline face contributes its control polygon's box, which
    can be larger than the surface (the soap box: 10 % per side). ``AddOptimal`` would be
    tight but costs 2 s on the soap box, more than loading it. The triangulation is not used,
    so the bounds do not depend on whether (or how finely) the shape has been meshed.
    """
    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box, False)
    if box.IsVoid():
        raise ValueError("shape has no geometry to bound")
    lo, hi = box.CornerMin(), box.CornerMax()
    return np.array([lo.X(), lo.Y(), lo.Z()]), np.array([hi.X(), hi.Y(), hi.Z()])
