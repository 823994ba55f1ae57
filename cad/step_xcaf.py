"""STEP and IGES through OCCT's XCAF document: shapes with their names, colours and materials.

``cadquery.Assembly.importStep`` fails on both sample files that carry names and colours
(see NOTES.md), so the XCAF label tree is walked here directly: free shapes, assembly
components (with their placement) and referred shapes; colours and names are looked up on
the component first (an instance may override its prototype), then on the prototype, then on
the solid's own sub-shape label.
"""

from __future__ import annotations

import contextlib
import re
from dataclasses import dataclass, field
from pathlib import Path

from OCP.IFSelect import IFSelect_ReturnStatus
from OCP.IGESCAFControl import IGESCAFControl_Reader
from OCP.Message import Message, Message_Gravity
from OCP.Quantity import Quantity_Color
from OCP.STEPCAFControl import STEPCAFControl_Reader
from OCP.TCollection import TCollection_ExtendedString
from OCP.TDataStd import TDataStd_Name, TDataStd_TreeNode
from OCP.TDF import TDF_Label, TDF_LabelSequence
from OCP.TDocStd import TDocStd_Document
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS_Shape
from OCP.XCAFDoc import (
    XCAFDoc,
    XCAFDoc_ColorTool,
    XCAFDoc_ColorType,
    XCAFDoc_DocumentTool,
    XCAFDoc_Material,
)

from cad.errors import CADLoadError

# Fixes the STEP reader makes on sound files too: reporting them would cry wolf.
_ROUTINE_FIXES = ("Missing seam-edge added",)

# Names XCAF makes up when the file has none (XCAFDoc_ShapeTool auto-naming): an instance gets
# "=>[0:1:1:2]", the entry of its prototype, and a shape the name of its type ("COMPOUND").
# They say nothing to the user; the prototype's product name, or the file's, says more.
_AUTO_NAME = re.compile(r"=>\[[\d:]+\]|(COMPOUND|COMPSOLID|SOLID|SHELL|FACE|WIRE|EDGE|VERTEX|SHAPE)")

# Surface colour wins over the generic one; curve colours say nothing about how a part looks.
_COLOR_TYPES = (XCAFDoc_ColorType.XCAFDoc_ColorSurf, XCAFDoc_ColorType.XCAFDoc_ColorGen)


@dataclass
class RawShape:
    """One simple (non-assembly) shape of the document, placed in world coordinates."""

    name: str
    shape: TopoDS_Shape
    color: tuple[float, float, float] | None
    material: str | None
    sub_labels: list = field(default_factory=list)  # [(shape, name|None, color|None)] sub-shapes
    path: tuple[str, ...] = ()  # instance names from the root assembly down to this shape

    def __post_init__(self):
        self.path = self.path or (self.name,)


class _Doc:
    """The XCAF tools of one document, with label lookups that return None when unset."""

    def __init__(self, doc: TDocStd_Document):
        self.doc = doc
        self.shapes = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
        self.colors = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())

    def name(self, label: TDF_Label) -> str | None:
        # OCP's FindAttribute crashes when the attribute is absent: ask IsAttribute first.
        attr = TDataStd_Name()
        gid = TDataStd_Name.GetID_s()
        if label.IsAttribute(gid) and label.FindAttribute(gid, attr):
            text = attr.Get().ToExtString().strip()
            return None if not text or _AUTO_NAME.fullmatch(text) else text
        return None

    def color(self, label: TDF_Label) -> tuple[float, float, float] | None:
        col = Quantity_Color()
        for kind in _COLOR_TYPES:
            if XCAFDoc_ColorTool.GetColor_s(label, kind, col):
                return (col.Red(), col.Green(), col.Blue())
        return None

    def material(self, label: TDF_Label) -> str | None:
        node = TDataStd_TreeNode()
        gid = XCAFDoc.MaterialRefGUID_s()
        if not label.IsAttribute(gid) or not label.FindAttribute(gid, node) or not node.HasFather():
            return None
        # GetMaterial_s cannot hand back its string handles through OCP: read the attribute.
        mat_label, mat = node.Father().Label(), XCAFDoc_Material()
        gid = XCAFDoc_Material.GetID_s()
        if mat_label.IsAttribute(gid) and mat_label.FindAttribute(gid, mat):
            text = mat.GetName().ToCString().strip()
            return text or None
        return None

    def sub_labels(self, label: TDF_Label) -> list:
        seq = TDF_LabelSequence()
        self.shapes.GetSubShapes_s(label, seq)
        out = []
        for i in range(1, seq.Length() + 1):
            sub = seq.Value(i)
            out.append((self.shapes.GetShape_s(sub), self.name(sub), self.color(sub)))
        return out


def _walk(doc: _Doc, label: TDF_Label, loc: TopLoc_Location, inherited: dict, out: list) -> None:
    """Depth-first over assemblies; appends one RawShape per simple shape."""
    if doc.shapes.IsAssembly_s(label):
        comps = TDF_LabelSequence()
        doc.shapes.GetComponents_s(label, comps, False)
        for i in range(1, comps.Length() + 1):
            comp = comps.Value(i)
            ref = TDF_Label()
            if not doc.shapes.GetReferredShape_s(comp, ref):
                continue
            attrs = _attrs(doc, comp, ref, inherited)
            attrs["path"] = (*inherited.get("path", ()), attrs["name"])
            _walk(doc, ref, loc.Multiplied(doc.shapes.GetLocation_s(comp)), attrs, out)
        return
    shape = doc.shapes.GetShape_s(label)
    if shape.IsNull():
        return
    attrs = inherited if inherited.get("own") else _attrs(doc, label, label, inherited)
    placed = shape if loc.IsIdentity() else shape.Moved(loc)
    out.append(
        RawShape(
            name=attrs["name"],
            shape=placed,
            color=attrs["color"],
            material=attrs["material"],
            sub_labels=[(s if loc.IsIdentity() else s.Moved(loc), n, c)
                        for s, n, c in doc.sub_labels(label)],
            path=attrs.get("path") or (attrs["name"],),
        )
    )


def _attrs(doc: _Doc, first: TDF_Label, second: TDF_Label, inherited: dict) -> dict:
    """Name/colour/material of an instance: its own label, then its prototype, then the parent."""

    def pick(getter, key):
        return getter(first) or getter(second) or inherited.get(key)

    return {
        "name": doc.name(first) or doc.name(second) or inherited.get("name") or "",
        "color": pick(doc.color, "color"),
        "material": pick(doc.material, "material"),
        "own": True,
    }


def _new_document() -> TDocStd_Document:
    return TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))


@contextlib.contextmanager
def quiet_kernel():
    """Keep OCCT's console messages (syntax errors, entity counts) off stdout while reading.

    What they say is collected from the model's check list instead (see ``_check_notes``).
    """
    printers = Message.DefaultMessenger_s().Printers()
    saved = [printers.Value(i) for i in range(1, printers.Length() + 1)]
    levels = [p.GetTraceLevel() for p in saved]
    for p in saved:
        p.SetTraceLevel(Message_Gravity.Message_Alarm)
    try:
        yield
    finally:
        for p, level in zip(saved, levels, strict=True):
            p.SetTraceLevel(level)


def _check_notes(reader) -> list[str]:
    """Warning lines from the reader: entities it skipped, and what its shape fixing repaired.

    The STEP reader runs ShapeFix during transfer (e.g. it re-orients a face whose sense is
    flipped in a closed shell) and records it only in the transfer's check list.
    """
    ws = _workspace(reader)
    failed = _messages(ws.ModelCheckList(False), fails=True)
    notes = []
    if failed:
        first = next(iter(failed))
        notes.append(f"the reader met {sum(failed.values())} parse or reference errors and skipped "
                     f"those entities (first: {first}); the geometry shown may be incomplete")
    fixed = _messages(ws.TransferReader().TransientProcess().CheckList(False), fails=False)
    notes.extend(f"repaired by the reader: {msg}" + (f" ({n}×)" if n > 1 else "")
                 for msg, n in fixed.items() if not any(b in msg for b in _ROUTINE_FIXES))
    return notes


def _messages(checks, fails: bool) -> dict[str, int]:
    """Count the fail (or warning) messages of an Interface_CheckIterator, by text."""
    out: dict[str, int] = {}
    checks.Start()
    while checks.More():
        check = checks.Value()
        n = check.NbFails() if fails else check.NbWarnings()
        for i in range(1, n + 1):
            msg = (check.CFail(i) if fails else check.CWarning(i)).strip()
            out[msg] = out.get(msg, 0) + 1
        checks.Next()
    return out


class DamagedFile(Exception):
    """The parse reported failures: translating the file may crash the kernel (see guard.py)."""


def _workspace(reader):
    return reader.Reader().WS() if hasattr(reader, "Reader") else reader.WS()


def _read(reader, path: Path, kind: str, damaged_ok: bool) -> tuple[_Doc, list[str]]:
    with quiet_kernel():
        return _read_quiet(reader, path, kind, damaged_ok)


def _read_quiet(reader, path: Path, kind: str, damaged_ok: bool) -> tuple[_Doc, list[str]]:
    status = reader.ReadFile(str(path))
    if status != IFSelect_ReturnStatus.IFSelect_RetDone:
        raise CADLoadError(path, f"the {kind} reader could not parse the file ({status.name})")
    if not damaged_ok and _messages(_workspace(reader).ModelCheckList(False), fails=True):
        raise DamagedFile(path)
    doc = _new_document()
    try:
        ok = reader.Transfer(doc)
    except Exception as exc:  # OCCT raises Standard_Failure subclasses through OCP
        raise CADLoadError(path, f"{kind} transfer failed: {exc}") from exc
    if not ok:
        raise CADLoadError(path, f"the {kind} reader found no transferable geometry")
    return _Doc(doc), _check_notes(reader)


def _collect(read: tuple[_Doc, list[str]]) -> tuple[list[RawShape], list[str]]:
    doc, notes = read
    free = TDF_LabelSequence()
    doc.shapes.GetFreeShapes(free)
    out: list[RawShape] = []
    for i in range(1, free.Length() + 1):
        _walk(doc, free.Value(i), TopLoc_Location(), {}, out)
    return out, notes


def read_step(path: Path, *, damaged_ok: bool = False) -> tuple[list[RawShape], list[str]]:
    """All simple shapes of a STEP file, with XCAF names, colours and materials (mm).

    Returns the shapes and warning lines (entities the reader had to skip). Raises
    :class:`DamagedFile` when the parse failed somewhere, unless ``damaged_ok``.
    """
    reader = STEPCAFControl_Reader()
    reader.SetColorMode(True)
    reader.SetNameMode(True)
    reader.SetMatMode(True)
    reader.SetLayerMode(False)
    return _collect(_read(reader, path, "STEP", damaged_ok))


def read_iges(path: Path, *, damaged_ok: bool = False) -> tuple[list[RawShape], list[str]]:
    """All simple shapes of an IGES file, with names and colours (mm); see :func:`read_step`."""
    reader = IGESCAFControl_Reader()
    reader.SetColorMode(True)
    reader.SetNameMode(True)
    reader.SetLayerMode(False)
    return _collect(_read(reader, path, "IGES", damaged_ok))
