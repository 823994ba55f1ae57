"""Translate CAD files in a child process, with a time and a memory limit (issue 14).

OCCT parses garbled STEP without harm, but translating what it parsed can segfault (found by
fuzzing screw.step: ``STEPCAFControl_Reader.Transfer`` crashes on several mutilated copies),
and coordinates out of double range (``1.E+400``) make ``STEPControl_ActorRead::Transfer``
run for many minutes. So STEP, IGES and BREP translations run in a child, which hands the
shapes back as one binary BRep compound (topology sharing survives, so sub-shape colours
still match) and the names, colours and notes as JSON. Every file goes there (issue 14:
"every translation"); ``SPECTRACAD_CAD_IN_PROCESS=1`` keeps sound files under
:data:`IN_PROCESS_MAX_BYTES` in process, with no limit (profiling, debugging). The child
has a wall-time limit (:data:`TIMEOUT_S`, or ``SPECTRACAD_CAD_TIMEOUT_S``)
and an address-space limit (``RLIMIT_AS``: its size at the fork plus
:func:`memory_allowance`, or ``SPECTRACAD_CAD_MEMORY_GB``); a crash, an overrun or an
exhausted limit becomes one :class:`CADLoadError` line.

The child is a ``fork`` of this process: nothing to import or pickle; it costs the fork and
the hand-back, 40-60 ms a file (``bench/cad_guard.py``). Forking a threaded process (Qt,
OpenBLAS) can in principle inherit a lock another thread held; OCCT's reader takes none of
ours, and were it to block, the time limit turns that into an error, not a hang.
"""

from __future__ import annotations

import faulthandler
import io
import json
import multiprocessing
import os
import resource
import signal
import tempfile
from pathlib import Path

from OCP.BinTools import BinTools, BinTools_FormatVersion
from OCP.BRep import BRep_Builder
from OCP.TopoDS import TopoDS_Compound, TopoDS_Iterator, TopoDS_Shape

from cad.errors import CADLoadError
from cad.step_xcaf import RawShape

#: wall-time limit of one CAD translation (s); ``SPECTRACAD_CAD_TIMEOUT_S`` overrides it
TIMEOUT_S = 120.0
TIMEOUT_ENV = "SPECTRACAD_CAD_TIMEOUT_S"
#: memory a translation may add to the child's address space (GB); default: see memory_allowance
MEMORY_ENV = "SPECTRACAD_CAD_MEMORY_GB"
#: cap of the default allowance (bytes): the largest test part needs well under 1 GB
MAX_DEFAULT_ALLOWANCE = 16 << 30
_EXIT_LOAD_ERROR, _EXIT_NO_MEMORY = 2, 3
#: with ``SPECTRACAD_CAD_IN_PROCESS=1``, sound files up to this size are translated in
#: process, without limits (bytes): the fork and the hand-back cost a fixed 40-130 ms a file
#: (bench/cad_guard.py), more than the reading of a small part; a damaged file goes to the
#: child whatever its size and setting
IN_PROCESS_MAX_BYTES = 256 * 1024
IN_PROCESS_ENV = "SPECTRACAD_CAD_IN_PROCESS"


def _env_number(name: str, default: float) -> float:
    text = os.environ.get(name)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise ValueError(f"{name}={text!r}: expected a positive number")
    return value


def time_limit() -> float:
    """Wall-time limit of a translation (s): ``SPECTRACAD_CAD_TIMEOUT_S`` or :data:`TIMEOUT_S`."""
    return _env_number(TIMEOUT_ENV, TIMEOUT_S)


def available_memory_bytes() -> int:
    """Memory this machine can give without swapping (bytes): MemAvailable, or free pages."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def memory_allowance() -> int:
    """Bytes a translation may allocate: ``SPECTRACAD_CAD_MEMORY_GB``, else the available
    memory (at most :data:`MAX_DEFAULT_ALLOWANCE`)."""
    default = min(available_memory_bytes(), MAX_DEFAULT_ALLOWANCE) / 2**30
    return int(_env_number(MEMORY_ENV, default) * 2**30)


def in_process(path: Path) -> bool:
    """Whether a sound file is read in process: only on request (``SPECTRACAD_CAD_IN_PROCESS=1``)
    and under :data:`IN_PROCESS_MAX_BYTES`; every other translation has the child's limits."""
    if os.environ.get(IN_PROCESS_ENV, "") in ("", "0"):
        return False
    return path.stat().st_size <= IN_PROCESS_MAX_BYTES


def _address_space() -> int | None:
    """This process's virtual size (bytes), None where /proc is missing."""
    try:
        with open("/proc/self/statm", encoding="ascii") as fh:
            return int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return None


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
    out = io.BytesIO()  # binary: a third of the text format's time on the test parts
    BinTools.Write_s(compound, out, True, False, BinTools_FormatVersion.BinTools_FormatVersion_CURRENT)
    (folder / "shapes.bin").write_bytes(out.getvalue())
    (folder / "meta.json").write_text(json.dumps({"raws": meta, "notes": notes}))


def _read(folder: Path) -> tuple[list[RawShape], list[str]]:
    compound = TopoDS_Shape()
    BinTools.Read_s(compound, io.BytesIO((folder / "shapes.bin").read_bytes()))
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


def _limit_memory(allowance: int) -> None:
    size = _address_space()
    if size is not None:
        limit = size + allowance
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def _child(reader, path: Path, folder: Path, allowance: int) -> None:
    """Runs in the child: limit, read, translate, write; the exit code says how it went."""
    faulthandler.disable()  # a crash here is expected and reported by the parent, not dumped
    _limit_memory(allowance)
    try:
        raws, notes = reader(path)
        _write(raws, notes, folder)
    except CADLoadError as exc:
        (folder / "error.txt").write_text(exc.reason)
        os._exit(_EXIT_LOAD_ERROR)
    except MemoryError:
        os._exit(_EXIT_NO_MEMORY)
    except Exception as exc:  # OCCT's Standard_OutOfMemory and kin arrive as OCP classes
        if "Memory" in type(exc).__name__:
            os._exit(_EXIT_NO_MEMORY)
        (folder / "error.txt").write_text(f"garbled: the kernel failed reading the file "
                                          f"({type(exc).__name__}: {exc})")
        os._exit(_EXIT_LOAD_ERROR)
    os._exit(0)


def run_guarded(reader, path: Path, *, timeout_s: float | None = None,
                memory_bytes: int | None = None) -> tuple[list[RawShape], list[str]]:
    """``reader(path)`` in a child process with a time and a memory limit.

    Parameters
    ----------
    reader : callable
        ``reader(path) -> (raws, notes)``, run in the forked child.
    path : Path
    timeout_s : float, optional
        Wall-time limit (s); default :func:`time_limit`.
    memory_bytes : int, optional
        Address space the translation may add (bytes); default :func:`memory_allowance`.

    Raises
    ------
    CADLoadError
        The reader's own error, or one line on a crash, an overrun of the time limit or an
        exhausted memory limit (with the limit and how to raise it).
    """
    if "fork" not in multiprocessing.get_all_start_methods():
        return reader(path)  # no cheap isolation on this platform: read in-process
    ctx = multiprocessing.get_context("fork")
    try:
        timeout_s = time_limit() if timeout_s is None else timeout_s
        memory_bytes = memory_allowance() if memory_bytes is None else memory_bytes
    except ValueError as exc:
        raise CADLoadError(path, str(exc)) from None
    with tempfile.TemporaryDirectory(prefix="spectracad-guard-") as tmp:
        folder = Path(tmp)
        child = ctx.Process(target=_child, args=(reader, path, folder, memory_bytes), daemon=True)
        child.start()
        child.join(timeout_s)
        if child.is_alive():
            child.kill()
            child.join()
            raise CADLoadError(path, f"the kernel did not finish translating the file within "
                                     f"the time limit of {timeout_s:g} s (raise it with "
                                     f"{TIMEOUT_ENV} or --cad-timeout)")
        _check_exit(child.exitcode, path, folder, memory_bytes)
        return _read(folder)


def _check_exit(code: int, path: Path, folder: Path, memory_bytes: int) -> None:
    if code == 0:
        return
    if code == _EXIT_LOAD_ERROR:
        raise CADLoadError(path, (folder / "error.txt").read_text())
    if code == _EXIT_NO_MEMORY:
        raise CADLoadError(path, f"translating the file needed more than the memory limit of "
                                 f"{memory_bytes / 2**30:.3g} GB (raise it with {MEMORY_ENV})")
    how = f"crashed ({signal.Signals(-code).name})" if code < 0 else f"failed (exit code {code})"
    # OCCT turns some failed allocations into a SIGSEGV: the limit may be the cause
    raise CADLoadError(path, f"garbled: the kernel {how} while translating the file (memory "
                             f"limit {memory_bytes / 2**30:.3g} GB; {MEMORY_ENV} raises it)")
