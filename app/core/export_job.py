"""What an export needs besides the writers: atomic files, an off-screen render at any size,
progress and cancellation (Qt-free; the export itself runs in the render worker).

* :class:`AtomicFiles` — every file of an export is written under a temporary name in the
  target's folder (same suffix: the writers choose the format by it) and renamed onto
  its target only once every file is written (``os.replace``: atomic on one file system).
  A failure or a cancel removes the temporaries; the target names never hold a partial file.
* :func:`render_at` — the view rendered again at ``(width, height)`` pixels through the
  pipeline (a derived pipeline that shares the caches: not an upscale of the viewport),
  pass by pass so that progress is reported and a cancel stops between passes.
* :class:`Progress` — the worker reports fractions in [0, 1] to it and asks whether the
  user cancelled; the GUI implements ``report`` with a queued signal.
"""

from __future__ import annotations

import os
import secrets
import threading
from pathlib import Path

#: largest export side (px): a 16k image is 268 M pixels, beyond what a desktop holds in memory
MAX_SIDE = 16384


class ExportCancelled(Exception):
    """The user cancelled the export; nothing was written at the target names."""


class Progress:
    """Progress of one export: ``report(fraction)`` from the worker, ``cancel()`` from the GUI.

    ``on_report(fraction)`` is called in the worker thread (the GUI passes a queued
    signal's ``emit``). Thread-safe: the flag is a :class:`threading.Event`.
    """

    def __init__(self, on_report=None):
        self._on_report = on_report
        self._cancelled = threading.Event()

    def report(self, fraction: float) -> None:
        """Say that ``fraction`` (0–1) of the export is done; raises if cancelled meanwhile."""
        self.check()
        if self._on_report is not None:
            self._on_report(min(max(float(fraction), 0.0), 1.0))

    def cancel(self) -> None:
        self._cancelled.set()

    @property
    def cancelled(self) -> bool:
        return self._cancelled.is_set()

    def check(self) -> None:
        """Raise :class:`ExportCancelled` once the user cancelled."""
        if self._cancelled.is_set():
            raise ExportCancelled("export cancelled")


def temporary_name(target) -> Path:
    """A hidden name next to ``target`` with its suffix: ``.view.3f2a9c1e.partial.png``."""
    target = Path(target)
    return target.with_name(f".{target.stem}.{secrets.token_hex(4)}.partial{target.suffix}")


class AtomicFiles:
    """Temporaries of one export's files, renamed onto their targets together by :meth:`commit`."""

    def __init__(self):
        self._pending: list[tuple[Path, Path]] = []  # (temporary, target)

    def path(self, target) -> Path:
        """Where to write ``target`` now (its folder is made if missing)."""
        target = Path(target)
        target.parent.mkdir(parents=True, exist_ok=True)
        temp = temporary_name(target)
        self._pending.append((temp, target))
        return temp

    @property
    def temporaries(self) -> list[Path]:
        return [temp for temp, _ in self._pending]

    def commit(self) -> list[Path]:
        """Rename every temporary onto its target; returns the targets."""
        for temp, _ in self._pending:
            if not temp.is_file():
                raise OSError(f"{temp.name}: the writer left no file")
        done = []
        for temp, target in self._pending:
            try:
                os.replace(temp, target)
            except OSError as exc:  # said of the target: the temporary's name means nothing to the user
                raise OSError(f"{target.name}: cannot be replaced ({exc.strerror or exc})") from exc
            done.append(target)
        self._pending.clear()
        return done

    def discard(self) -> None:
        """Remove the temporaries written so far (after a failure or a cancel)."""
        for temp, _ in self._pending:
            temp.unlink(missing_ok=True)
        self._pending.clear()


def write_atomically(write, progress: Progress | None = None) -> list[Path]:
    """Run ``write(files)`` (it writes to ``files.path(target)``), then commit; on any error
    or a cancel the temporaries are removed and the error is raised again."""
    files = AtomicFiles()
    try:
        write(files)
        if progress is not None:
            progress.check()  # a cancel during the write: no target is replaced
        return files.commit()
    except BaseException:
        files.discard()
        raise


def check_size(width, height) -> tuple[int, int]:
    """``(width, height)`` as positive ints at most :data:`MAX_SIDE`, else a one-line ValueError."""
    w, h = int(width), int(height)
    if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
        raise ValueError(f"export size {w}×{h}: width and height must be 1–{MAX_SIDE} px")
    return w, h


def render_at(pipe, settings, size, progress: Progress | None = None):
    """Render ``settings`` at ``size = (width, height)`` px off screen; returns (pipeline, frame).

    Parameters
    ----------
    pipe : app.core.pipeline.Pipeline, the worker's (its caches are shared, it is not changed).
    settings : RenderSettings of the view to export (the camera's vertical field of view is
        kept: another aspect ratio shows more or less of the sides).
    size : (int, int), pixels.
    progress : reported after each of the ``spp`` passes; a cancel stops between passes.
    """
    width, height = check_size(*size)
    p = pipe.derive()
    p.update(settings.with_(width=width, height=height))
    spp = p.settings.spp
    steps = spp + 1  # the passes, then relight + display
    for n in range(1, spp):
        if progress is not None:
            progress.report((n - 1) / steps)
        p.shaded(passes=n)
    if progress is not None:
        progress.report((spp - 1) / steps)
    frame = p.render()
    if progress is not None:
        progress.report(spp / steps)
    return p, frame
