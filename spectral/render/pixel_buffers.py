"""Output images of the hit-pixel kernels, reused across relights when nobody holds them.

A relight writes only the pixels that show a part; the background of its output images
(XYZ, 8-bit RGB, gamut mask) is zero and stays zero while the view (the hit mask) is the
same. Allocating a zeroed 1024×768 XYZ image costs about as much as the relight kernel
itself (glibc serves large blocks from the heap once one was freed, and calloc must then
clear all 9.4 MB), so the kernels take their outputs from a :class:`BufferPool`:

* a buffer is handed out again only when no array anywhere refers to it (the pool checks
  the owner's reference count: every numpy view holds one reference to its base), so a
  frame that someone still holds is never overwritten;
* a buffer last written for the same hit pixels is returned as is (background already
  zero, the hit pixels are overwritten by the kernel); otherwise it is cleared first;
* callers get read-only views, so the zero background cannot be spoiled from outside.

The pool also remembers which hit mask each buffer covers (:meth:`BufferPool.coverage`),
so a later stage given only the image knows its pixels without asking the ray caster.
"""

from __future__ import annotations

import sys
import threading
from dataclasses import dataclass

import numpy as np

#: references to an idle owner seen by :meth:`BufferPool._idle`: the pool's entry,
#: the loop variable and ``sys.getrefcount``'s own argument.
_IDLE_REFS = 3


@dataclass
class _Entry:
    buf: np.ndarray  # owner of the memory, C-contiguous, writable
    index: np.ndarray | None  # the flat hit indices it was last written for
    hit: np.ndarray | None


class BufferPool:
    """Reusable zero-background output arrays, keyed by shape and dtype.

    Parameters
    ----------
    per_key : buffers kept per (shape, dtype); two cover the frame shown while the next
        is rendered, a third a caller that keeps one more frame.
    keys : (shape, dtype) kinds kept; the least recently used kind is dropped beyond it
        (a quarter-resolution preview pass and the full frame are two kinds).
    """

    def __init__(self, per_key: int = 3, keys: int = 6):
        self.per_key, self.keys = per_key, keys
        self._entries: dict[tuple, list[_Entry]] = {}
        self._lock = threading.Lock()
        self.stats = {"allocated": 0, "reused": 0, "cleared": 0}

    def take(self, shape: tuple, dtype, index: np.ndarray, hit: np.ndarray | None = None) -> np.ndarray:
        """A writable owner array of ``shape``, zero everywhere except possibly at ``index``.

        ``index`` are flat indices into the leading ``shape[0]`` axis; the caller must
        write every element at them. Keep the result only as long as it is written to,
        and hand out :func:`read_only` views of it.
        """
        key = (tuple(shape), np.dtype(dtype).str)
        with self._lock:
            entries = self._touch(key)
            for entry in entries:
                if not self._idle(entry):
                    continue
                if not _same_index(entry.index, index):
                    entry.buf.fill(0)
                    self.stats["cleared"] += 1
                entry.index, entry.hit = index, hit
                self.stats["reused"] += 1
                return entry.buf
            buf = np.zeros(shape, dtype)
            self.stats["allocated"] += 1
            if len(entries) < self.per_key:
                entries.append(_Entry(buf, index, hit))
            return buf

    def coverage(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(hit (H, W) bool, flat index (K,)) of a pooled image or a view of one, else None."""
        owner = image.base if isinstance(image, np.ndarray) and image.base is not None else image
        with self._lock:
            for entries in self._entries.values():
                for entry in entries:
                    if entry.buf is owner and entry.hit is not None:
                        return entry.hit, entry.index
        return None

    def clear(self) -> None:
        """Forget every buffer (arrays still held elsewhere stay valid)."""
        with self._lock:
            self._entries.clear()

    def _touch(self, key: tuple) -> list[_Entry]:
        entries = self._entries.pop(key, [])
        self._entries[key] = entries  # most recently used last
        while len(self._entries) > self.keys:
            del self._entries[next(iter(self._entries))]
        return entries

    @staticmethod
    def _idle(entry: _Entry) -> bool:
        buf = entry.buf
        return sys.getrefcount(buf) <= _IDLE_REFS


def _same_index(a: np.ndarray | None, b: np.ndarray) -> bool:
    if a is b:
        return True
    return a is not None and a.shape == b.shape and bool(np.array_equal(a, b))


def read_only(a: np.ndarray, shape: tuple) -> np.ndarray:
    """A read-only view of ``a`` reshaped to ``shape`` (its base stays the pooled owner)."""
    view = a.reshape(shape)
    view.setflags(write=False)
    return view


#: the pool the hit-pixel kernels of :mod:`spectral.render.pixel_kernels` draw from
POOL = BufferPool()
