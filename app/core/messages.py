"""Exceptions as the user reads them: the message, never the class name or a traceback.

Every error the GUI shows goes through :func:`user_text` (the notifier, the measurement
tab); the class and the traceback go to the log, where a bug report finds them.
"""

from __future__ import annotations

#: said when an exception carries no message of its own
NO_DETAILS = "something went wrong, with no further explanation (the log has the details)"


def user_text(exc: BaseException | str) -> str:
    """``exc``'s message for a dialog: a file error names the file and what is wrong with it.

    >>> user_text(FileNotFoundError(2, "No such file or directory", "out/satin.h5"))
    'out/satin.h5: no such file or directory'
    >>> user_text(ValueError("unknown illuminant 'D66'"))
    "unknown illuminant 'D66'"
    """
    if isinstance(exc, str):
        return exc
    if isinstance(exc, OSError) and exc.filename and exc.strerror:
        return f"{exc.filename}: {exc.strerror[:1].lower()}{exc.strerror[1:]}"
    if isinstance(exc, KeyError) and exc.args:
        return f"unknown name {exc.args[0]!r}"
    return str(exc).strip() or NO_DETAILS
