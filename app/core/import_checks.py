"""Check a file the user imports (illuminant SPD, material, display profile) before a model takes it.

Qt-free. Each check reads the file with the reader the pipeline uses (``spectral.illuminant``,
:func:`app.core.stages.material`, :func:`app.core.stages.display_profile`), so what passes here
renders, and what fails never reaches the models: the previous choice stays. A rejection is an
:class:`ImportRejected` whose text is one line, ``<file>: <what is wrong>``. The GUI runs a
check in the render worker (a material file can take a second to read) through
:meth:`app.qt.qt_session.Session.check_import`.
"""

from __future__ import annotations

from pathlib import Path

import spectral
from app.core import stages


class ImportRejected(ValueError):
    """A file the user chose cannot be used; ``str()`` is the one-line message."""


def one_line(value, exc: BaseException) -> str:
    """``<file name>: <reason>`` on one line (the reader's text, without repeating the path)."""
    name = Path(str(value)).name or str(value)
    text = " ".join(str(exc).split()) or type(exc).__name__
    text = text.replace(str(value), name)
    for prefix in (f"{name}: ", f"illuminant file {name}: "):
        if text.startswith(prefix):
            text = text[len(prefix):]
            break
    return f"{name}: {text}"


def _rejecting(value, read):
    try:
        return read()
    except (ValueError, OSError, KeyError, TypeError) as exc:  # the readers' errors, all of them
        raise ImportRejected(one_line(value, exc)) from exc


def check_illuminant(spec, wavelength_step: float = 5.0) -> str:
    """``spec`` (a name, formula or SPD file) as the pipeline reads it on the render grid.

    Raises :class:`ImportRejected` for an unreadable, empty, non-numeric, negative, too short
    or out-of-range SPD (``spectral.illuminant``'s checks). Returns ``spec`` as a string.
    """
    wl = stages.wavelength_grid(wavelength_step)
    _rejecting(spec, lambda: spectral.illuminant(str(spec), wl))
    return str(spec)


def check_material(name, others=()) -> str:
    """A material name or file, readable and measured in the bands of ``others`` (the
    materials the other parts keep: a render needs one band model)."""
    material = _rejecting(name, lambda: stages.material(str(name)))
    for other in others:
        _rejecting(name, lambda o=other: stages.common_band_model([o, material]))
    return str(name)


def check_display_profile(name, wavelength_step: float = 5.0) -> str:
    """A display profile name or JSON file, as the pipeline loads it on the render grid."""
    wl = stages.wavelength_grid(wavelength_step)
    _rejecting(name, lambda: stages.display_profile(str(name), wl))
    return str(name)


#: what the user imports -> its check (``check(value, **context)``)
CHECKS = {"illuminant": check_illuminant, "material": check_material,
          "display profile": check_display_profile}


def check(kind: str, value, **context) -> str:
    """Run the check for ``kind`` (a key of :data:`CHECKS`); returns the value to store."""
    if kind not in CHECKS:
        raise ValueError(f"unknown import {kind!r}; known: {', '.join(CHECKS)}")
    return CHECKS[kind](value, **context)


def apply_if_valid(kind: str, value, apply, on_error, **context) -> bool:
    """Check now (this thread), then ``apply(value)``; else ``on_error(message)``. The default
    of a panel without a session (the session checks in its worker instead)."""
    try:
        checked = check(kind, value, **context)
    except ImportRejected as exc:
        on_error(str(exc))
        return False
    apply(checked)
    return True


def _other_materials(pipe, part: str | None) -> list:
    """The materials of the parts other than ``part`` in the worker's pipeline (none: every part)."""
    if pipe is None or part is None:
        return []
    try:
        return [m for name, m in pipe.materials().items() if name != part]
    except (ValueError, OSError):  # the pipeline's own materials are the render's to report
        return []


def check_in_worker(pipe, kind: str, value, part: str | None = None, wavelength_step: float = 5.0) -> str:
    """:func:`check` as the render worker runs it: a material against the other parts'
    materials in ``pipe`` (the worker's pipeline, or None before the first render); an SPD
    or a profile on the grid of ``wavelength_step`` nm."""
    if kind == "material":
        return check(kind, value, others=_other_materials(pipe, part))
    return check(kind, value, wavelength_step=wavelength_step)
