"""Translate damaged files in a child process, so a kernel crash is an error, not our death.

OCCT parses garbled STEP without harm, but translating what it parsed can segfault (found by
fuzzing screw.step: ``STEPCAFControl_Reader.Transfer`` crashes on several mutilated copies).
Sound files take the fast in-process path; a file whose parse reported failures is read again
in a forked child, which hands the shapes back as one BREP compound (topology sharing
survives, so sub-shape colours still match) and the names, colours and notes as JSON.
"""

from __future__ import annotations

import faulthandler
import json
import multiprocessing
import os
import signal
import tempfile
from pathlib import Path

from OCP.BRep import BRep_Builder
from OCP.BRepTools import BRepTools
from OCP.TopoDS import TopoDS_Compound, TopoDS_Iterator, TopoDS_Shape

from cad.errors import CADLoadError
from cad.step_xcaf import RawShape

TIMEOUT_S = 120.0  # a damaged file that takes longer than this is reported, not waited for


def _write(raws: list[RawShape], notes: list[str], folder: Path) -> None:
    builder, compound = BRep_Builder(), TopoDS_Compound()
    builder.MakeCompound(compound)
    meta = []
    for raw in raws:
        builder.Add(compound, raw.shape)
        for sub, _, _ in raw.sub_labels:
            builder.Add(compound, sub)
        meta.append({"name": raw.name, "color": raw.color, "material": raw.material,
                     "path": list(raw.path),
                     "subs": [[n, c] for _, n, c in raw.sub_labels]})
    BRepTools.Write_s(compound, str(folder / "shapes.brep"))
    (folder / "meta.json").write_text(json.dumps({"raws": meta, "notes": notes}))


def _read(folder: Path) -> tuple[list[RawShape], list[str]]:
    compound = TopoDS_Shape()
    BRepTools.Read_s(compound, str(folder / "shapes.brep"), BRep_Builder())
    shapes, it = [], TopoDS_Iterator(compound)
    while it.More():
        shapes.append(it.Value())
        it.Next()
    data = json.loads((folder / "meta.json").read_text())
    raws, k = [], 0
    for m in data["raws"]:
        shape, subs = shapes[k], shapes[k + 1:k + 1 + len(m["subs"])]
        k += 1 + len(m["subs"])
        raws.append(RawShape(
            name=m["name"], shape=shape, material=m["material"], path=tuple(m["path"]),
            color=tuple(m["color"]) if m["color"] else None,
            sub_labels=[(s, n, tuple(c) if c else None) for s, (n, c) in
                        zip(subs, m["subs"], strict=True)]))
    return raws, data["notes"]


def _child(reader, path: Path, folder: Path) -> None:
    """Runs in the child: read, translate, write; the exit code says how it went."""
    faulthandler.disable()  # a crash here is expected and reported by the parent, not dumped
    try:
        raws, notes = reader(path)
    except CADLoadError as exc:
        (folder / "error.txt").write_text(exc.reason)
        os._exit(2)
    _write(raws, notes, folder)
    os._exit(0)


def run_guarded(reader, path: Path) -> tuple[list[RawShape], list[str]]:
    """``reader(path)`` in a forked child; its crash or hang becomes a :class:`CADLoadError`."""
    if "fork" not in multiprocessing.get_all_start_methods():
        return reader(path)  # no cheap isolation on this platform: read in-process
    ctx = multiprocessing.get_context("fork")
    with tempfile.TemporaryDirectory(prefix="spectracad-guard-") as tmp:
        folder = Path(tmp)
        child = ctx.Process(target=_child, args=(reader, path, folder), daemon=True)
        child.start()
        child.join(TIMEOUT_S)
        if child.is_alive():
            child.kill()
            child.join()
            raise CADLoadError(path, f"garbled: the kernel did not finish translating the "
                                     f"damaged file within {TIMEOUT_S:.0f} s")
        code = child.exitcode
        if code == 2:
            raise CADLoadError(path, (folder / "error.txt").read_text())
        if code != 0:
            how = (f"crashed ({signal.Signals(-code).name})" if code < 0
                   else f"failed (exit code {code})")
            raise CADLoadError(path, f"garbled: the kernel {how} while translating the damaged "
                                     f"file")
        return _read(folder)
