"""``cad.load``: a CAD file (STEP, IGES, BREP, cadquery script) to a :class:`cad.Scene`.

Every solid becomes one named :class:`cad.Part`; shell and surface models give one part per
shell (loose faces are sewn into shells first). Bad input raises :class:`cad.CADLoadError`
with the reason; repairs are reported as :class:`cad.CADWarning` and in ``Scene.warnings``.
"""

from __future__ import annotations

import contextlib
import warnings
from collections import Counter
from functools import partial
from pathlib import Path

from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepBuilderAPI import BRepBuilderAPI_Sewing
from OCP.BRepTools import BRepTools
from OCP.TopAbs import TopAbs_FACE, TopAbs_SHELL, TopAbs_SOLID
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS_Shape
from OCP.TopTools import TopTools_IndexedMapOfShape

from cad import step_xcaf
from cad.errors import CADLoadError, CADWarning
from cad.exchange_text import check_iges_text, check_step_text
from cad.guard import in_process, run_guarded
from cad.repair import count, repair_solid, subshapes
from cad.scene import Part, Scene
from cad.script import run_script
from cad.step_xcaf import RawShape


def _read_exchange(read, path: Path) -> tuple[list[RawShape], list[str]]:
    """In the limited child (cad.guard); in process only on request, and a damaged file never."""
    if in_process(path):
        try:
            return read(path)
        except step_xcaf.DamagedFile:
            pass
    return run_guarded(partial(_read_damaged_ok, read), path)


def _read_damaged_ok(read, path: Path) -> tuple[list[RawShape], list[str]]:
    """Runs in the guarded child: a file whose parse failed is read again, taking what survives."""
    try:
        return read(path)
    except step_xcaf.DamagedFile:
        return read(path, damaged_ok=True)


def _checked(check, path: Path, allow_partial: bool) -> list[str]:
    """Run the text check; with ``allow_partial`` a damage it would refuse becomes a note
    (the scene says it was read partially), other refusals stand."""
    try:
        check(path)
    except CADLoadError as exc:
        if not (allow_partial and exc.partial):
            raise
        check(path, allow_partial=True)  # what a partial read still refuses (bad numbers)
        return [f"read partially at your request: {exc.reason.split('. Use --allow-partial')[0]}"]
    return []


def _read_step(path: Path, allow_partial: bool = False) -> tuple[list[RawShape], list[str]]:
    note = _checked(check_step_text, path, allow_partial)
    raws, notes = _read_exchange(step_xcaf.read_step, path)
    return raws, note + notes


def _read_iges(path: Path, allow_partial: bool = False) -> tuple[list[RawShape], list[str]]:
    note = _checked(check_iges_text, path, allow_partial)
    raws, notes = _read_exchange(step_xcaf.read_iges, path)
    return raws, note + notes


def _read_brep(path: Path, allow_partial: bool = False) -> tuple[list[RawShape], list[str]]:
    return _read_brep_file(path) if in_process(path) else run_guarded(_read_brep_file, path)


def _read_brep_file(path: Path) -> tuple[list[RawShape], list[str]]:
    shape = TopoDS_Shape()
    with step_xcaf.quiet_kernel():
        ok = BRepTools.Read_s(shape, str(path), BRep_Builder())
    if not ok or shape.IsNull():
        raise CADLoadError(path, "the BREP reader could not parse the file")
    return [RawShape(path.stem, shape, None, None, [])], []


def _read_script(path: Path, allow_partial: bool = False) -> tuple[list[RawShape], list[str]]:
    return run_script(path), []


_READERS = {
    ".step": _read_step,
    ".stp": _read_step,
    ".igs": _read_iges,
    ".iges": _read_iges,
    ".brep": _read_brep,
    ".py": _read_script,
}

SCRIPT_REFUSAL = ("is a Python (cadquery) script: loading it runs its code. Load it only if you "
                  "trust it: cad.load(path, allow_scripts=True), or --allow-scripts on the CLI")


def load(path, *, allow_scripts: bool = False, allow_partial: bool = False) -> Scene:
    """Load a CAD file into a scene of named parts (millimetres).

    Parameters
    ----------
    path : str or Path
        ``.step``/``.stp``, ``.igs``/``.iges``, ``.brep``, or a cadquery ``.py`` script whose
        ``result`` variable (or ``show_object`` calls) is a Workplane, Shape or Assembly.
        Extensions are case-insensitive.
    allow_scripts : bool
        Scripts are code: they run only when this is True.
    allow_partial : bool
        Read a STEP/IGES file that looks truncated or damaged (entities referenced but not
        defined, IGES section counts short) for what is there, instead of refusing it.

    Returns
    -------
    Scene

    Raises
    ------
    CADLoadError
        Unsupported extension, missing file, refused script, truncated or garbled file,
        no usable geometry (empty shells, tessellated-only STEP).
    """
    path = Path(path)
    reader = _READERS.get(path.suffix.lower())
    if reader is None:
        raise CADLoadError(path, f"unsupported extension {path.suffix or '(none)'!r}; expected "
                                 f"one of {', '.join(sorted(_READERS))}")
    if not path.is_file():
        raise CADLoadError(path, "no such file" if not path.exists() else "not a regular file")
    if path.suffix.lower() == ".py" and not allow_scripts:
        raise CADLoadError(path, SCRIPT_REFUSAL)
    with _kernel_errors(path):
        raws, notes = reader(path, allow_partial)
        parts, more = _parts_from(raws, path)
    notes = notes + more
    for note in notes:
        warnings.warn(f"{path.name}: {note}", CADWarning, stacklevel=2)
    return Scene(parts=parts, path=path, warnings=notes)


@contextlib.contextmanager
def _kernel_errors(path: Path):
    """OCCT's exceptions (Standard_OutOfRange, ...) reach Python as unrelated classes of the
    OCP modules: turn those, and only those, into load errors."""
    try:
        yield
    except Exception as exc:
        if isinstance(exc, CADLoadError) or not type(exc).__module__.startswith("OCP"):
            raise
        raise CADLoadError(path, f"garbled: the kernel failed reading the file "
                                 f"({type(exc).__name__}: {exc})") from exc


def _parts_from(raws: list[RawShape], path: Path) -> tuple[list[Part], list[str]]:
    """Split raw shapes into solid/shell parts, repair them, name them uniquely."""
    named: list[tuple[tuple[str, ...], Part]] = []
    loose: list[tuple[RawShape, TopoDS_Shape]] = []
    empty: list[str] = []
    for raw in raws:
        if not _meaningful(raw.name):
            raw.name, raw.path = path.stem, (*raw.path[:-1], path.stem)
        pieces = subshapes(raw.shape, TopAbs_SOLID) or subshapes(raw.shape, TopAbs_SHELL)
        if not pieces:
            loose.extend((raw, f) for f in subshapes(raw.shape, TopAbs_FACE))
            if raw.shape.ShapeType() in (TopAbs_SHELL, TopAbs_SOLID):
                empty.append(raw.name)
        for k, piece in enumerate(pieces):
            if count(piece, TopAbs_FACE) == 0:
                empty.append(raw.name)
                continue
            named.append((_piece_path(raw, k, len(pieces)), _make_part(raw, piece)))
    named.extend(_sew_loose(loose))
    notes: list[str] = []
    if not named:
        raise CADLoadError(path, _no_geometry_reason(raws, empty))
    if empty:
        notes.append(f"skipped {len(empty)} empty shell(s) with no faces: {', '.join(empty)}")
    named, more = _keep_geometric(path, named)
    notes.extend(more)
    parts = []
    for name, (_, part) in zip(_unique_names([n for n, _ in named]), named, strict=True):
        part.name = name
        if part.shape.ShapeType() == TopAbs_SOLID:
            part.shape, fixes = repair_solid(name, part.shape)
            notes.extend(fixes)
        parts.append(part)
    return parts, notes


# Names exporters write when the user gave none: the file's own name says more.
_PLACEHOLDER_NAMES = {"", "part", "face", "shell", "solid", "document", "the product name"}


def _meaningful(name: str) -> bool:
    low = name.strip().lower()
    return low not in _PLACEHOLDER_NAMES and not low.startswith("open cascade step translator")


def _piece_path(raw: RawShape, k: int, n: int) -> tuple[str, ...]:
    return raw.path if n == 1 else (*raw.path[:-1], f"{raw.path[-1]}_{k + 1}")


def _make_part(raw: RawShape, piece: TopoDS_Shape) -> Part:
    color, name = raw.color, None
    for sub, sub_name, sub_color in raw.sub_labels:
        if sub.IsSame(piece):
            name, color = sub_name, color or sub_color
    part = Part(name=name or raw.name, shape=piece, color=color or _face_color(raw, piece),
                material=raw.material)
    return part


def _face_color(raw: RawShape, piece: TopoDS_Shape):
    """The most common face colour of a piece (files often colour faces, not solids)."""
    if not raw.sub_labels:
        return None
    faces = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(piece, TopAbs_FACE, faces)
    votes = Counter(c for s, _, c in raw.sub_labels if c is not None and faces.Contains(s))
    return votes.most_common(1)[0][0] if votes else None


def _sew_loose(loose: list[tuple[RawShape, TopoDS_Shape]]) -> list[tuple[tuple[str, ...], Part]]:
    """Sew loose faces (surface models, typically IGES) into shells: one part per shell."""
    if not loose:
        return []
    sewing = BRepBuilderAPI_Sewing(1e-3)  # mm: joins edges that meet within 1 µm
    for _, face in loose:
        sewing.Add(face)
    sewing.Perform()
    sewn = sewing.SewedShape()
    shells = subshapes(sewn, TopAbs_SHELL)
    in_shells = TopTools_IndexedMapOfShape()
    for shell in shells:
        TopExp.MapShapes_s(shell, TopAbs_FACE, in_shells)
    rest = [f for f in subshapes(sewn, TopAbs_FACE) if not in_shells.Contains(f)]
    first = loose[0][0]
    stem = first.name
    pieces = shells + rest
    return [((stem if len(pieces) == 1 else f"{stem}_{k + 1}",),
             Part(name=stem, shape=p, color=first.color, material=first.material))
            for k, p in enumerate(pieces)]


def _no_geometry_reason(raws: list[RawShape], empty: list[str]) -> str:
    if empty:
        return f"empty shell: {', '.join(empty)} has no faces, so there is no geometry to show"
    if not raws:
        return "no geometry: the file holds no solids, shells or faces"
    return "no geometry: the file's shapes have no faces (wires or points only?)"


def _keep_geometric(path: Path, named: list) -> tuple[list, list[str]]:
    """Drop tessellated-only pieces (faces with triangles but no surface to evaluate normals,
    uv and tangents on); raise when nothing else is left."""
    kept, dropped, partial = [], [], 0
    for item in named:
        flags = [BRep_Tool.IsGeometric_s(f) for f in subshapes(item[1].shape, TopAbs_FACE)]
        if any(flags):
            kept.append(item)
            partial += flags.count(False)
        else:
            dropped.append(item[1].name)
    if not kept:
        raise CADLoadError(path, f"tessellated-only: {', '.join(dropped)} carries triangles but no "
                                 f"B-rep surfaces the kernel can evaluate (export as B-rep)")
    notes = [f"left out {len(dropped)} tessellated-only piece(s) without B-rep surfaces: "
             f"{', '.join(dropped)}"] if dropped else []
    if partial:
        notes.append(f"left out {partial} tessellated-only face(s) without a B-rep surface")
    return kept, notes


def _unique_names(paths: list[tuple[str, ...]]) -> list[str]:
    """Leaf names, qualified by as much of the assembly path as it takes to tell repeats apart."""
    names = [p[-1] for p in paths]
    for depth in range(2, max(len(p) for p in paths) + 1):
        dup = {n for n, c in Counter(names).items() if c > 1}
        if not dup:
            break
        names = ["/".join(p[-depth:]) if n in dup else n for n, p in zip(names, paths, strict=True)]
    seen: Counter = Counter()
    out = []
    for n in names:
        seen[n] += 1
        out.append(n if seen[n] == 1 else f"{n}#{seen[n]}")
    return out
