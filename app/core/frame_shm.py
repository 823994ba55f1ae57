"""Frames across a process boundary: the arrays through one shared-memory segment each.

The render process writes a frame's display arrays into a fresh
:class:`multiprocessing.shared_memory.SharedMemory` segment and sends only its name and a
layout; the GUI process copies them out into its own arrays and unlinks the segment at once,
so a segment lives for one hand-over. Segment names start with :data:`PREFIX` and the
parent's pid, so a leak check can list what is left in ``/dev/shm``.

The band images (H × W × N per light group, tens of MB) stay in the render process: the GUI
shows ``srgb`` and plots ``XYZ_hits``; the exports that need bands run there, on its copy of
the frame (:class:`FrameRef`). Qt-free.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass
from multiprocessing import shared_memory
from pathlib import Path

import numpy as np

from app.core.frame import Frame

PREFIX = "spectracad-frame"
#: the arrays that travel (``signals`` and ``gamut_mask`` when present)
SHIPPED = ("srgb", "XYZ_hits", "index", "hit", "signals", "gamut_mask")
_ALIGN = 64
_names = itertools.count()


@dataclass(frozen=True)
class FrameRef:
    """Names a frame the render process kept (its copy has the band images)."""

    key: int


def segment_prefix(owner_pid: int) -> str:
    """Name prefix of the segments made for GUI process ``owner_pid``."""
    return f"{PREFIX}-{owner_pid}-"


def leftover_segments(owner_pid: int) -> list[str]:
    """Segments of ``owner_pid`` still in ``/dev/shm`` (Linux; [] where it does not exist)."""
    root = Path("/dev/shm")
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir() if p.name.startswith(segment_prefix(owner_pid)))


def frame_to_shm(frame: Frame, owner_pid: int) -> tuple[str, dict]:
    """Copy the frame's shipped arrays into a new segment; returns (name, layout).

    ``layout`` maps array name -> (dtype str, shape, byte offset). The segment is closed here
    but not unlinked: the receiver unlinks it (:func:`frame_from_shm`, :func:`discard`).
    """
    arrays = {k: np.ascontiguousarray(getattr(frame, k)) for k in SHIPPED
              if getattr(frame, k) is not None}
    layout, offset = {}, 0
    for k, a in arrays.items():
        layout[k] = (a.dtype.str, a.shape, offset)
        offset += -(-a.nbytes // _ALIGN) * _ALIGN
    name = f"{segment_prefix(owner_pid)}{os.getpid()}-{next(_names)}"
    shm = shared_memory.SharedMemory(name=name, create=True, size=max(offset, 1))
    try:
        for k, a in arrays.items():
            _view(shm, layout[k])[...] = a
    finally:
        shm.close()
    return name, layout


def frame_from_shm(name: str, layout: dict, timings: dict, stats: dict) -> Frame:
    """The frame of segment ``name`` (arrays copied out; the segment is unlinked)."""
    shm = shared_memory.SharedMemory(name=name)
    try:
        arrays = {k: _view(shm, spec).copy() for k, spec in layout.items()}
    finally:
        shm.close()
        shm.unlink()
    return Frame(arrays["srgb"], arrays["XYZ_hits"], arrays["index"], {}, arrays["hit"],
                 arrays.get("signals"), arrays.get("gamut_mask"), timings, stats)


def discard(name: str) -> None:
    """Unlink segment ``name`` unread (a frame that arrived after close or went stale)."""
    try:
        shm = shared_memory.SharedMemory(name=name)
    except FileNotFoundError:
        return
    shm.close()
    shm.unlink()


def _view(shm, spec) -> np.ndarray:
    dtype, shape, offset = spec
    dtype = np.dtype(dtype)
    count = int(np.prod(shape, dtype=np.int64))
    return np.frombuffer(shm.buf, dtype, count, offset).reshape(shape)
