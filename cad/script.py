"""Running a cadquery script and collecting what it shows (its code runs: callers must opt in).

The script's objects come from ``show_object(obj, name=None, options=None)`` calls (the
CQ-editor convention) or, failing that, its ``result`` variable (one object or a list). An
Assembly goes through a temporary STEP export and the XCAF reader, so a script and its
committed STEP export load into the same part names and colours.
"""

from __future__ import annotations

import runpy
import tempfile
from pathlib import Path

from OCP.TopoDS import TopoDS_Shape

from cad.errors import CADLoadError
from cad.step_xcaf import RawShape, read_step


def run_script(path: Path) -> list[RawShape]:
    """Execute ``path`` and return its shown objects as raw shapes."""
    shown: list[tuple[object, str | None]] = []

    def show_object(obj, name=None, options=None, **_):
        shown.append((obj, name))

    try:
        namespace = runpy.run_path(str(path), init_globals={"show_object": show_object},
                                   run_name="__cadquery_script__")
    except Exception as exc:  # the script's own error, whatever it is, is the reason
        raise CADLoadError(path, f"the script raised {type(exc).__name__}: {exc}") from exc
    if not shown and "result" in namespace:
        result = namespace["result"]
        items = list(result) if isinstance(result, list | tuple) else [result]
        shown.extend((obj, None) for obj in items)
    if not shown:
        raise CADLoadError(path, "the script showed nothing: set `result` or call show_object()")
    raws: list[RawShape] = []
    for k, (obj, name) in enumerate(shown):
        raws.extend(_to_raw(path, obj, name or ("result" if len(shown) == 1 else f"object_{k}")))
    return raws


def _to_raw(path: Path, obj, name: str) -> list[RawShape]:
    import cadquery as cq  # slow import (~1 s), needed only for scripts

    if isinstance(obj, cq.Assembly):
        return _assembly_raw(path, obj)
    if isinstance(obj, cq.Workplane):
        shapes = [v for v in obj.vals() if isinstance(v, cq.Shape)]
        if not shapes:
            raise CADLoadError(path, f"{name!r} is a Workplane with no solids or faces")
        obj = cq.Compound.makeCompound(shapes)
    if isinstance(obj, cq.Shape):
        obj = obj.wrapped
    if not isinstance(obj, TopoDS_Shape):
        raise CADLoadError(path, f"{name!r} is a {type(obj).__name__}, expected a cadquery "
                                 f"Workplane, Shape or Assembly")
    return [RawShape(name, obj, None, None)]


def _assembly_raw(path: Path, assy) -> list[RawShape]:
    with tempfile.TemporaryDirectory(prefix="spectracad-") as tmp:
        step = Path(tmp) / f"{path.stem}.step"
        assy.export(str(step), exportType="STEP")
        raws, _ = read_step(step)
    return raws
