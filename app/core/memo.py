"""The pipeline's memo of derived inputs: materials, H and G on the render grid, spectra,
display profiles, cameras. Owned by one :class:`app.core.pipeline.Pipeline` (and shared with
the pipelines it derives); nothing here is process-global."""

from __future__ import annotations

import threading
from collections import OrderedDict

#: entries kept per kind (least recently used dropped first)
DEFAULT_SIZE = 16


class Memo:
    """Bounded least-recently-used results, one table per kind of input."""

    def __init__(self, size: int = DEFAULT_SIZE):
        self.size = size
        self._tables: dict[str, OrderedDict] = {}
        self._lock = threading.Lock()
        self.stats = {"hits": 0, "misses": 0}

    def get(self, kind: str, key, compute, *, owner=None):
        """``compute()`` for (kind, key), computed once while it stays in the table.

        ``owner``: an object the result derives from (a material, a G matrix). The key
        gets its ``id`` and the entry keeps a reference to it, so the id cannot be reused
        by another object while the entry lives.
        """
        if owner is not None:
            key = (key, id(owner))
        with self._lock:
            table = self._tables.setdefault(kind, OrderedDict())
            if key in table:
                table.move_to_end(key)
                self.stats["hits"] += 1
                return table[key][0]
        value = compute()  # outside the lock: a slow load must not block other kinds
        with self._lock:
            table[key] = (value, owner)
            self.stats["misses"] += 1
            while len(table) > self.size:
                table.popitem(last=False)
        return value

    def clear(self, *, keep=()) -> None:
        """Drop every table but those of the kinds in ``keep``."""
        with self._lock:
            for kind in [k for k in self._tables if k not in keep]:
                del self._tables[kind]
