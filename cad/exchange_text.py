"""Text checks of STEP and IGES files before the kernel sees them.

OCCT accepts much that it should not: a STEP file cut short with a valid end marker
appended parses, with a warning, into half a part; half an IGES renders; numbers beyond
double range make its B-spline code hang or crash. These checks are cheap scans of the text
(a few ms per MB) that refuse such files with the reason, unless the user asks for a partial
read (``allow_partial``).

References: ISO 10303-21 (comments ``/* */`` allowed anywhere, strings in ``'...'`` with
``''`` escapes); IGES 5.3 §2.2 (80-column records, section letter in column 73, the
Terminate record counting the lines of each section).
"""

from __future__ import annotations

import re
from pathlib import Path

from cad.errors import CADLoadError

STEP_HEAD = b"ISO-10303-21"
STEP_TAIL = b"END-ISO-10303-21"
#: the largest decimal exponent a double holds (1.8e308)
MAX_EXPONENT = 308
#: digits in one number beyond which OCCT's reader spends minutes (400-digit literals hang it)
MAX_DIGITS = 40

_COMMENT = re.compile(rb"/\*.*?\*/", re.S)
_STRING = re.compile(rb"'(?:[^']|'')*'|\"[0-9A-Fa-f]*\"")  # strings and binary literals
_DEFINED = re.compile(rb"#(\d+)\s*=")
_REFERENCED = re.compile(rb"#(\d+)")
_LONG_DIGITS = re.compile(rb"\d{%d,}" % (MAX_DIGITS + 1))
_EXPONENT = re.compile(rb"(?<=[\d.])[eEdD]([+-]?\d+)")  # IGES may write 1.0D+3


def check_step_text(path: Path, *, allow_partial: bool = False) -> None:
    """Refuse a STEP file that is not one, is truncated or holds out-of-range numbers.

    Raises
    ------
    CADLoadError naming the file and what is wrong.
    """
    raw = path.read_bytes()
    if not raw:
        raise CADLoadError(path, "empty file (0 bytes)")
    head = _COMMENT.sub(b"", raw[:65536]).lstrip(b"\xef\xbb\xbf \t\r\n")
    if not head.startswith(STEP_HEAD):
        raise CADLoadError(path, f"not a STEP file: expected it to start with "
                                 f"'ISO-10303-21;', found {head[:20]!r}")
    body = _STRING.sub(b"''", _COMMENT.sub(b" ", raw))
    if STEP_TAIL not in body[-4096:]:
        raise CADLoadError(path, f"truncated: the file ({len(raw)} bytes) ends without "
                                 f"'END-ISO-10303-21;' (cut short while writing or copying?)")
    _check_numbers(path, body)
    if allow_partial:
        return
    data = body[body.find(b"DATA;"):] if b"DATA;" in body else body
    defined = {int(m) for m in _DEFINED.findall(data)}
    dangling = {int(m) for m in _REFERENCED.findall(data)} - defined
    if dangling:
        raise CADLoadError(path, f"truncated or damaged: {len(dangling)} entities are referenced "
                                 f"but not defined (e.g. #{min(dangling)}); the end of the file "
                                 "looks appended. Use --allow-partial to read what is there",
                           partial=True)


def _check_numbers(path: Path, body: bytes) -> None:
    long = _LONG_DIGITS.search(body)
    if long:
        raise CADLoadError(path, f"a number with {len(long.group())} digits at byte "
                                 f"{long.start()}: not a coordinate (at most {MAX_DIGITS})")
    for m in _EXPONENT.finditer(body):
        if abs(int(m.group(1))) > MAX_EXPONENT:
            raise CADLoadError(path, f"a number with exponent E{m.group(1).decode()} at byte "
                                     f"{m.start()}: beyond double range (E±{MAX_EXPONENT})")


def check_iges_text(path: Path, *, allow_partial: bool = False) -> None:
    """Refuse an IGES file whose section line counts disagree with its Terminate record.

    Raises
    ------
    CADLoadError naming the file and the section that is short.
    """
    raw = path.read_bytes()
    if not raw:
        raise CADLoadError(path, "empty file (0 bytes)")
    lines = [ln for ln in raw.splitlines() if ln.strip()]
    # data columns: 1-64 in the parameter section (65-72 point back), 1-72 elsewhere
    _check_numbers(path, b"\n".join(ln[:64] if ln[72:73] == b"P" else ln[:72] for ln in lines))
    if allow_partial:
        return
    letters = [ln[72:73] for ln in lines if len(ln) >= 73]
    if not any(x in (b"S", b"G") for x in letters[:2]):
        raise CADLoadError(path, "not an IGES file: it does not start with 80-column Start (S) "
                                 "or Global (G) records")
    if letters[-1] != b"T":
        raise CADLoadError(path, "truncated: no Terminate (T) record at the end of the IGES file "
                                 "(cut short while writing or copying?)")
    declared = _terminate_counts(lines[-1])
    if declared is None:
        return  # a non-standard Terminate record: nothing to compare with
    for section, n in declared.items():
        found = letters.count(section.encode())
        if found != n:
            raise CADLoadError(path, f"truncated or damaged: the {section} section has {found} "
                                     f"lines, the Terminate record says {n}. Use --allow-partial "
                                     "to read what is there", partial=True)


def _terminate_counts(line: bytes) -> dict[str, int] | None:
    fields = re.findall(rb"([SGDP])\s*(\d+)", line[:72])
    if len(fields) != 4:
        return None
    return {k.decode(): int(v) for k, v in fields}
