"""A CAD file refused as truncated or damaged: offer to read what it holds (issue 14).

The command line has ``render --allow-partial``; in the window the refusal becomes a
question (``Session.confirm_partial``, asked by the main window), and a yes opens the file
again with ``allow_partial``. The partial read is said in a warning when it opens.
"""

from __future__ import annotations

from pathlib import Path

#: the command-line advice in the reader's message, not for the window
_CLI_ADVICE = ". Use --allow-partial to read what is there"


def load_failed(session, path: str, exc: BaseException, settings=None) -> None:
    """``session.open_file(path)`` failed with ``exc``: ask for a partial read where the reader
    allows one (``CADLoadError.partial``), else report the error."""
    name = Path(path).name
    if not getattr(exc, "partial", False):
        session.notifier.error(f"Open {name}", exc)
        return
    reason = str(getattr(exc, "reason", exc)).replace(_CLI_ADVICE, "")
    if session.confirm_partial(path, reason):
        session.open_file(path, settings, allow_partial=True)
    else:
        session.notifier.error(f"Open {name}", f"{name}: {reason} (not opened)")
