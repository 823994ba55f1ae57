"""Pre-scan of STEP text for numbers the kernel cannot take (issue 14).

Coordinates rewritten to ``1.E+400`` make OCCT crash or translate for minutes
(``STEPControl_ActorRead::Transfer`` → ``Geom_BSplineCurve::UpdateKnots``), and so do
numbers of hundreds of digits. A writer emits at most 17 significant digits and exponents
within a double's range, so such a number is damage (or an attack), refused before the
kernel parses anything. A hit inside a quoted string (a name, a description) is skipped. The scan holds
one normalised copy of the file (its size in bytes) for the length of the check.
"""

from __future__ import annotations

import mmap
import re
from pathlib import Path

from cad.errors import CADLoadError

#: longest digit run a number may have: 17 significant digits plus generous zero padding
MAX_DIGITS = 64
#: decimal exponents of a double: 1e308 is its largest power of ten, 5e-324 its least subnormal
MAX_EXPONENT, MIN_EXPONENT = 308, -324
# digits -> "0", "e" -> "E": candidates are then found by bytes.find (memchr speed; a regex
# pass over a 1.3 MB part took 50-90 ms, this takes a few)
_NORMALISE = bytes.maketrans(b"0123456789e", b"0000000000E")
_LONG_RUN = b"0" * (MAX_DIGITS + 1)
_EXPONENT_HEADS = (b"E+000", b"E-000", b"E000")
_EXPONENT = re.compile(rb"[eE]([+-]?[0-9]+)")


def check_numbers(path: Path) -> None:
    """Raise :class:`CADLoadError` naming the first number out of range and its line."""
    with path.open("rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as text:
        norm = text[:].translate(_NORMALISE)
        for pos in _find_all(norm, _LONG_RUN):
            if not _quoted(text, pos):
                raise CADLoadError(path, f"a number of more than {MAX_DIGITS} digits at line "
                                         f"{_line(text, pos)} (damaged file?)")
        for pos in sorted(p for head in _EXPONENT_HEADS for p in _find_all(norm, head)):
            exponent = int(_EXPONENT.match(text, pos).group(1))
            if (not MIN_EXPONENT <= exponent <= MAX_EXPONENT and pos > 0 and norm[pos - 1] in b"0."
                    and not _quoted(text, pos)):
                raise CADLoadError(path, f"a number out of double range (exponent "
                                         f"{exponent:+d}) at line {_line(text, pos)}: "
                                         f"expected exponents in {MIN_EXPONENT}..{MAX_EXPONENT}")


def _find_all(data: bytes, needle: bytes):
    pos = data.find(needle)
    while pos >= 0:
        yield pos
        pos = data.find(needle, pos + 1)


def _quoted(text, offset: int) -> bool:
    """Inside a quoted string of its entity (odd count of quotes since the last ';')?"""
    start = text.rfind(b";", 0, offset) + 1
    return text[start:offset].count(b"'") % 2 == 1


def _line(text, offset: int) -> int:
    return text[:offset].count(b"\n") + 1
