"""Camera bookmarks: named cameras of one review, an evented model and pure edits, Qt-free.

The bookmarks are plain :class:`app.core.session_file.Bookmark` data (a name and a
:class:`~app.core.settings.CameraSpec`); :class:`BookmarkModel` holds them for the window
(``marks`` is replaced, never mutated, so every edit is one event and one undo step) and
the session file saves them.
"""

from __future__ import annotations

from dataclasses import dataclass

from psygnal import evented

from app.core.session_file import Bookmark


@evented
@dataclass
class BookmarkModel:
    """The window's bookmarks, in the order they were added."""

    marks: tuple = ()


def free_name(marks, base: str = "View") -> str:
    """``base`` plus the first number no bookmark's name takes ("View 3")."""
    taken = {m.name for m in marks}
    return next(f"{base} {i}" for i in range(1, len(taken) + 2) if f"{base} {i}" not in taken)


def added(marks, name: str, camera) -> tuple:
    """``marks`` with ``camera`` bookmarked as ``name`` (a bookmark of that name is replaced)."""
    mark = Bookmark(name, camera)
    kept = tuple(m for m in marks if m.name != name)
    return kept + (mark,) if len(kept) == len(marks) else tuple(
        mark if m.name == name else m for m in marks)


def removed(marks, index: int) -> tuple:
    """``marks`` without bookmark ``index``; IndexError naming the count if there is none."""
    if not 0 <= index < len(marks):
        raise IndexError(f"bookmark {index}: expected 0..{len(marks) - 1}")
    return tuple(marks[:index]) + tuple(marks[index + 1:])
