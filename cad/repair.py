"""Checks and repairs of loaded shapes that OCCT itself accepts as valid.

A face whose sense is flipped in a closed shell passes ``BRepCheck_Analyzer`` but shades
from the wrong side. The tell is topological: in a consistently oriented closed shell every
edge shared by two faces is used once forward and once reversed. When that fails,
``ShapeFix_Shell.FixFaceOrientation`` re-orients the faces and ``BRepLib.OrientClosedSolid``
makes the solid's outside the outside again.
"""

from __future__ import annotations

import numpy as np
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeSolid
from OCP.BRepLib import BRepLib
from OCP.ShapeFix import ShapeFix_Shell
from OCP.TopAbs import (
    TopAbs_EDGE,
    TopAbs_FACE,
    TopAbs_FORWARD,
    TopAbs_REVERSED,
    TopAbs_SHELL,
    TopAbs_SOLID,
)
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Shape
from OCP.TopTools import TopTools_IndexedMapOfShape

_CAST = {TopAbs_FACE: TopoDS.Face_s, TopAbs_EDGE: TopoDS.Edge_s, TopAbs_SHELL: TopoDS.Shell_s,
         TopAbs_SOLID: TopoDS.Solid_s}


def subshapes(shape: TopoDS_Shape, kind) -> list[TopoDS_Shape]:
    """Sub-shapes of one type (down-cast: TopoDS_Face, ...), in explorer order, with orientations
    composed from the parent."""
    out, exp, cast = [], TopExp_Explorer(shape, kind), _CAST[kind]
    while exp.More():
        out.append(cast(exp.Current()))
        exp.Next()
    return out


def count(shape: TopoDS_Shape, kind) -> int:
    return len(subshapes(shape, kind))


def misoriented_edges(shell: TopoDS_Shape) -> int:
    """Number of edges that two faces of ``shell`` use in the same direction.

    Zero for a consistently oriented shell; seam edges (used twice, oppositely, by one face)
    and boundary edges of open shells (used once) count as consistent.
    """
    edges = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shell, TopAbs_EDGE, edges)
    uses = np.zeros((edges.Extent() + 1, 2), dtype=np.int32)  # forward, reversed
    for face in subshapes(shell, TopAbs_FACE):
        for edge in subshapes(face, TopAbs_EDGE):
            o = edge.Orientation()
            if o in (TopAbs_FORWARD, TopAbs_REVERSED):
                uses[edges.FindIndex(edge), 0 if o == TopAbs_FORWARD else 1] += 1
    return int(np.count_nonzero((uses[:, 0] > 1) | (uses[:, 1] > 1)))


def fix_orientation(solid: TopoDS_Shape) -> tuple[TopoDS_Shape, int]:
    """Re-orient the faces of a solid's shells if their edge uses disagree.

    Returns
    -------
    shape : the repaired solid (or ``solid`` itself when nothing was wrong)
    n_bad : number of misoriented edges found before the repair
    """
    shells = subshapes(solid, TopAbs_SHELL)
    n_bad = sum(misoriented_edges(s) for s in shells)
    if n_bad == 0:
        return solid, 0
    maker = BRepBuilderAPI_MakeSolid()
    for shell in shells:
        fixer = ShapeFix_Shell()
        fixer.FixFaceOrientation(shell)
        maker.Add(fixer.Shell())
    fixed = maker.Solid()
    BRepLib.OrientClosedSolid_s(fixed)
    return fixed, n_bad


def repair_solid(name: str, solid: TopoDS_Shape) -> tuple[TopoDS_Shape, list[str]]:
    """Run the checks on one solid; returns the (possibly new) solid and one note per repair."""
    fixed, n_bad = fix_orientation(solid)
    if n_bad == 0:
        return solid, []
    still = sum(misoriented_edges(s) for s in subshapes(fixed, TopAbs_SHELL))
    note = (f"part {name!r}: inconsistent face orientation in a closed shell ({n_bad} edges "
            f"used twice in one direction); re-oriented the faces with ShapeFix_Shell")
    if still:
        note += f" ({still} edges still inconsistent)"
    return fixed, [note]
