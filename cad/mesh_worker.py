"""BRepMesh in a persistent child process, so meshing never holds this process's GIL.

OCP keeps the GIL through ``BRepMesh_IncrementalMesh`` (over a second on a fine soap box), and
a Qt GUI thread cannot run a single slot meanwhile. The child (``spawn`` context: never a fork
of a threaded Qt process) receives each scene once, as one binary BRep compound of its parts
without triangulations (topology sharing between parts survives, like in process), keeps it,
and meshes parts on request with :func:`cad.tessellate.tessellate_part`, the very code of the
in-process path: the :class:`~cad.tessellate.PartMesh` it pickles back is identical. The
parent waits in ``Connection.poll``, which releases the GIL.

A child that dies or overruns its time budget becomes a :class:`cad.CADError` (and the next
call starts a fresh child); a child that cannot start at all makes :func:`shared_worker`
return None after one :class:`cad.CADWarning`, and callers mesh in process.
"""

from __future__ import annotations

import atexit
import io
import multiprocessing
import os
import threading
import uuid
import warnings
import weakref
from collections import OrderedDict

from cad.errors import CADError, CADWarning
from cad.scene import Scene

START_TIMEOUT_S = 60.0  # the child imports OCP and numpy (~1 s idle, much more under load)
POLL_S = 0.25  # how often a waiting parent checks that the child is still alive
BASE_TIMEOUT_S = 60.0
PER_FACE_S = 0.05  # budget per face at 1 % of the scene size; scales with size / deflection
_SCENES_KEPT = 4  # scenes the child keeps (a GUI session reopens a few files)
#: set to "0" to mesh in process everywhere (a debugging switch: profilers see one process)
ENV_SWITCH = "SPECTRACAD_MESH_WORKER"


def _budget_s(n_faces: int, size: float, deflection: float) -> float:
    """Time allowed for one part: generous (it is a hang guard, deaths are seen at once)."""
    fineness = max(1.0, 0.01 * size / max(deflection, 1e-12))
    return BASE_TIMEOUT_S + PER_FACE_S * n_faces * fineness


# ---------------------------------------------------------------------- child side
def _read_compound(data: bytes) -> list:
    """Part shapes from a binary BRep compound, in the order they were added."""
    from OCP.BinTools import BinTools
    from OCP.TopoDS import TopoDS_Iterator, TopoDS_Shape

    shape = TopoDS_Shape()
    BinTools.Read_s(shape, io.BytesIO(data))
    it, out = TopoDS_Iterator(shape), []
    while it.More():
        out.append(it.Value())
        it.Next()
    return out


def _serve(conn) -> None:
    """Child main loop: ("scene", token, bytes) stores, ("mesh", token, i, ...) meshes."""
    from cad.scene import Part
    from cad.tessellate import tessellate_part

    scenes: OrderedDict[str, list] = OrderedDict()
    conn.send(("ready",))
    while True:
        try:
            msg = conn.recv()
        except EOFError:  # the parent went away
            return
        if msg[0] == "close":
            return
        try:
            if msg[0] == "scene":
                scenes[msg[1]] = [Part(str(i), s) for i, s in enumerate(_read_compound(msg[2]))]
                while len(scenes) > _SCENES_KEPT:
                    scenes.popitem(last=False)
                conn.send(("ok", None))
            elif msg[0] == "mesh":
                token, index, offset, deflection, angular = msg[1:]
                if token not in scenes:
                    conn.send(("unknown", token))
                    continue
                scenes.move_to_end(token)
                conn.send(("ok", tessellate_part(scenes[token][index], index, offset,
                                                 deflection, angular)))
            else:
                conn.send(("error", f"unknown request {msg[0]!r}"))
        except Exception as exc:  # reported to the parent, the child keeps serving
            conn.send(("error", f"{type(exc).__name__}: {exc}"))


# ---------------------------------------------------------------------- parent side
def _scene_bytes(scene: Scene) -> bytes:
    """The scene's part shapes as one binary BRep compound, without triangulations."""
    from OCP.BinTools import BinTools, BinTools_FormatVersion
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    builder, compound = BRep_Builder(), TopoDS_Compound()
    builder.MakeCompound(compound)
    for part in scene.parts:
        builder.Add(compound, part.shape)
    out = io.BytesIO()
    BinTools.Write_s(compound, out, False, False, BinTools_FormatVersion.BinTools_FormatVersion_CURRENT)
    return out.getvalue()


class MeshWorker:
    """One tessellation child process, started lazily, reused, restarted after a failure.

    Thread-safe: requests from several threads take turns on the one pipe.
    """

    def __init__(self):
        self._ctx = multiprocessing.get_context("spawn")
        self._lock = threading.Lock()
        self._proc = self._conn = None
        self._tokens: weakref.WeakKeyDictionary[Scene, str] = weakref.WeakKeyDictionary()
        self._sent: set[str] = set()  # scene tokens the current child holds
        self.stats = {"starts": 0, "parts": 0, "scenes_sent": 0}

    @property
    def alive(self) -> bool:
        return self._proc is not None and self._proc.is_alive()

    def start(self) -> None:
        """Start the child now (else the first request does); raises CADError if it cannot."""
        with self._lock:
            self._ensure()

    def _ensure(self) -> None:
        if self.alive:
            return
        self._reset()
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(target=_serve, args=(child,), name="spectracad-mesh", daemon=True)
        try:
            proc.start()
        except Exception as exc:  # no interpreter to spawn, no file descriptors...
            raise CADError(f"the tessellation worker could not start: {exc}") from exc
        child.close()
        self._proc, self._conn = proc, parent
        self.stats["starts"] += 1
        reply = self._wait(START_TIMEOUT_S, "starting")
        if reply != ("ready",):
            self._reset()
            raise CADError(f"the tessellation worker answered {reply!r} instead of 'ready'")

    def _reset(self) -> None:
        """Forget the child (killed if still running): the next request starts a new one."""
        if self._proc is not None and self._proc.is_alive():
            self._proc.kill()
            self._proc.join(5.0)
        if self._conn is not None:
            self._conn.close()
        self._proc = self._conn = None
        self._sent.clear()

    def _wait(self, timeout_s: float, doing: str):
        """The child's next reply; waits without the GIL, and never past its death or timeout."""
        waited = 0.0
        while not self._conn.poll(POLL_S):
            waited += POLL_S
            if not self._proc.is_alive():
                code = self._proc.exitcode
                self._reset()
                raise CADError(f"the tessellation worker died (exit code {code}) while {doing}")
            if waited >= timeout_s:
                self._reset()
                raise CADError(f"the tessellation worker took over {timeout_s:.0f} s {doing}; "
                               "it was stopped")
        try:
            return self._conn.recv()
        except (EOFError, OSError) as exc:
            self._reset()
            raise CADError(f"the tessellation worker's pipe broke while {doing}") from exc

    def _request(self, msg: tuple, timeout_s: float, doing: str):
        try:
            self._conn.send(msg)
        except (OSError, ValueError) as exc:  # a closed pipe: the child is gone
            self._reset()
            raise CADError(f"the tessellation worker is gone (while {doing})") from exc
        reply = self._wait(timeout_s, doing)
        if reply[0] == "error":
            raise CADError(f"the tessellation worker failed while {doing}: {reply[1]}")
        return reply

    def _send_scene(self, scene: Scene) -> str:
        token = self._tokens.setdefault(scene, uuid.uuid4().hex)
        if token not in self._sent:
            self._request(("scene", token, _scene_bytes(scene)), START_TIMEOUT_S,
                          f"receiving the scene {scene.path or '(built in code)'}")
            self._sent.add(token)
            self.stats["scenes_sent"] += 1
        return token

    def tessellate_part(self, scene: Scene, part_index: int, face_offset: int, deflection: float,
                        angular_deflection: float, n_faces: int = 1):
        """:func:`cad.tessellate.tessellate_part` of ``scene.parts[part_index]``, in the child.

        Returns
        -------
        cad.tessellate.PartMesh
            Identical to the in-process result.

        Raises
        ------
        cad.CADError
            The child could not start, died, overran its budget or raised.
        """
        doing = f"meshing part {scene.parts[part_index].name!r} at {deflection:g} mm"
        with self._lock:
            for _ in range(2):  # once more if the child forgot the scene (it keeps a few)
                self._ensure()
                token = self._send_scene(scene)
                reply = self._request(("mesh", token, part_index, face_offset, float(deflection),
                                       float(angular_deflection)),
                                      _budget_s(n_faces, scene.size, deflection), doing)
                if reply[0] == "ok":
                    self.stats["parts"] += 1
                    return reply[1]
                self._sent.discard(token)
        raise CADError(f"the tessellation worker kept losing the scene while {doing}")

    def close(self) -> None:
        """Ask the child to exit (killed if it does not within 5 s)."""
        with self._lock:
            if self.alive:
                try:
                    self._conn.send(("close",))
                    self._proc.join(5.0)
                except (OSError, ValueError):
                    pass  # already gone: _reset below cleans up
            self._reset()


_shared: MeshWorker | None = None
_shared_failed = False
_shared_lock = threading.Lock()


def shared_worker() -> MeshWorker | None:
    """The process-wide worker, started on first use; None (warned once) if it cannot start."""
    global _shared, _shared_failed
    if os.environ.get(ENV_SWITCH) == "0":
        return None
    with _shared_lock:
        if _shared_failed:
            return None
        if _shared is None:
            worker = MeshWorker()
            try:
                worker.start()
            except CADError as exc:
                _shared_failed = True
                warnings.warn(f"{exc}; tessellating in this process instead (the GUI may stall "
                              "while it meshes)", CADWarning, stacklevel=2)
                return None
            _shared = worker
            atexit.register(worker.close)
        return _shared


def shutdown() -> None:
    """Stop the shared worker (a later :func:`shared_worker` starts a new one)."""
    global _shared, _shared_failed
    with _shared_lock:
        worker, _shared, _shared_failed = _shared, None, False
    if worker is not None:
        worker.close()
