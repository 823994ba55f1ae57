"""Undo history of the model changes: snapshots of the settings set by hand, Qt-free.

A :class:`Snapshot` is what one undo step restores: the base render settings
(:meth:`app.core.state.AppState.base_settings`, auto quality's changes not included) with
the view section left out, since camera moves are not undo steps (bookmarks keep views),
plus the auto-quality mode and target and the camera bookmarks (adding or deleting one is
a step). :class:`History` keeps the steps between snapshots
and coalesces bursts: a change of the same field within ``coalesce_s`` of the previous one
(a slider drag, a light drag) extends the last step instead of adding one.

The caller records a snapshot after each model change and applies what :meth:`History.undo`
or :meth:`History.redo` return without recording it again.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields

from app.core.settings import SECTIONS, RenderSettings, ViewSection

#: seconds within which changes of the same field are one step
COALESCE_S = 0.5
#: steps kept (the oldest are forgotten)
LIMIT = 200


@dataclass(frozen=True)
class Snapshot:
    """The state one step restores (see the module docstring)."""

    settings: RenderSettings
    quality_mode: str = "manual"
    target_de: float = 1.0
    bookmarks: tuple = ()


def snapshot(settings: RenderSettings, quality_mode: str = "manual", target_de: float = 1.0,
             bookmarks: tuple = ()) -> Snapshot:
    """A snapshot of ``settings`` with the view (camera, image size) at its default."""
    return Snapshot(settings.with_(view=ViewSection()), quality_mode, target_de, tuple(bookmarks))


@dataclass
class Step:
    """One undo step: from ``before`` to ``after``; ``key`` names what changed (coalescing)."""

    before: Snapshot
    after: Snapshot
    key: tuple
    text: str
    at: float


def _field_changes(section: str, name: str, old, new) -> list[tuple[tuple, str]]:
    """(key, text) of one changed field: per part for materials and visibility, per light."""
    if name in ("material_map", "group_scale", "group_illuminants"):
        keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
        what = {"material_map": "material", "group_scale": "intensity",
                "group_illuminants": "illuminant"}[name]
        return [((section, name, k), f"{what} of {k}") for k in keys]
    if name == "hidden_parts":
        return [((section, name, p), f"visibility of {p}") for p in sorted(set(old) ^ set(new))]
    if name == "sources":
        if len(new) != len(old):
            return [((section, name, "count"), "add light" if len(new) > len(old) else "remove light")]
        pairs = enumerate(zip(old, new, strict=True))  # same length here
        return [((section, name, i), f"light {i + 1}") for i, (a, b) in pairs if a != b]
    label = name.replace("_", " ")
    return [((section, name), f"display {label}" if section == "display" else label)]


def _bookmark_change(old: tuple, new: tuple) -> tuple[tuple, str]:
    """(key, text) of a bookmark edit: each edit is its own step (the key holds the result)."""
    came = sorted({m.name for m in new} - {m.name for m in old})
    gone = sorted({m.name for m in old} - {m.name for m in new})
    text = (f"add bookmark {', '.join(came)}" if came else
            f"delete bookmark {', '.join(gone)}" if gone else "bookmarks")
    return ("bookmarks", new), text


def describe(before: Snapshot, after: Snapshot) -> tuple[tuple, str]:
    """(key, text) of the change from ``before`` to ``after`` ("material of Part 2")."""
    changes = []
    for section in SECTIONS:
        old, new = getattr(before.settings, section), getattr(after.settings, section)
        if old != new:
            changes += [c for f in fields(old) for c in _field_changes(
                section, f.name, getattr(old, f.name), getattr(new, f.name))
                if getattr(old, f.name) != getattr(new, f.name)]
    if before.quality_mode != after.quality_mode:
        changes.append((("quality", "mode"), "quality mode"))
    if before.target_de != after.target_de:
        changes.append((("quality", "target_de"), "target ΔE"))
    if before.bookmarks != after.bookmarks:
        changes.append(_bookmark_change(before.bookmarks, after.bookmarks))
    if len(changes) == 1:
        return changes[0]
    keys = tuple(k for k, _ in changes)
    return keys, (", ".join(t for _, t in changes) if len(changes) <= 2 else f"{len(changes)} settings")


class History:
    """Undo/redo steps between snapshots, starting at ``start``.

    Parameters
    ----------
    start : Snapshot
        The state before any step.
    coalesce_s : float
        Changes of the same field this close in time (seconds) are one step.
    clock : callable
        Seconds, monotonic (injected by tests).
    limit : int
        Steps kept; the oldest go first.
    """

    def __init__(self, start: Snapshot, *, coalesce_s: float = COALESCE_S, clock=time.monotonic,
                 limit: int = LIMIT):
        self.coalesce_s, self.clock, self.limit = coalesce_s, clock, limit
        self.reset(start)

    def reset(self, start: Snapshot) -> None:
        """Forget every step: ``start`` is the new origin (a file was opened)."""
        self._steps: list[Step] = []
        self._index = 0  # steps[:index] are done
        self._origin = start

    @property
    def current(self) -> Snapshot:
        return self._steps[self._index - 1].after if self._index else self._origin

    def record(self, snap: Snapshot) -> str | None:
        """Note the models are now at ``snap``: "new" (a step added), "merged" (the last step
        extended) or None (nothing changed)."""
        if snap == self.current:
            return None
        key, text = describe(self.current, snap)
        now = self.clock()
        top = self._steps[-1] if self._index == len(self._steps) and self._steps else None
        if top is not None and top.key == key and now - top.at <= self.coalesce_s:
            top.after, top.at = snap, now
            return "merged"
        del self._steps[self._index:]
        self._steps.append(Step(self.current, snap, key, text, now))
        if len(self._steps) > self.limit:
            del self._steps[0]
        self._index = len(self._steps)
        return "new"

    @property
    def can_undo(self) -> bool:
        return self._index > 0

    @property
    def can_redo(self) -> bool:
        return self._index < len(self._steps)

    @property
    def undo_text(self) -> str:
        return self._steps[self._index - 1].text if self.can_undo else ""

    @property
    def redo_text(self) -> str:
        return self._steps[self._index].text if self.can_redo else ""

    def undo(self) -> Snapshot | None:
        """Step back: the snapshot to apply, or None at the start."""
        if not self.can_undo:
            return None
        self._index -= 1
        return self._steps[self._index].before

    def redo(self) -> Snapshot | None:
        """Step forward again: the snapshot to apply, or None at the newest step."""
        if not self.can_redo:
            return None
        self._index += 1
        return self._steps[self._index - 1].after
