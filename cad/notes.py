"""Load notes in a designer's words: what the CAD kernel's repair messages mean for the part.

``cad.load`` keeps the kernel's own text in ``Scene.warnings`` (exact, for the log and for
bug reports); :func:`in_user_words` turns one note into a sentence about what the user will
see. The kernel messages are those of OCCT's IGES/STEP readers and ShapeFix (their message
files ``XSTEPResource/IGES`` and ``SHMessage``), matched by their stable wording.
"""

from __future__ import annotations

import re

#: (pattern in the kernel's message, what it means for the part on screen)
_KERNEL_MEANINGS = (
    (r"C0-continuous", "some curved faces have sharp creases where the file describes them as "
                       "smooth; the shading may show faint lines along them"),
    (r"[Dd]egenerated edge", "edges of zero length were cleaned up"),
    (r"[Ss]mall (edge|wire|face)|was small", "tiny edges or faces were removed"),
    (r"intersecting|[Ss]elf-intersection", "face outlines that crossed themselves were corrected"),
    (r"[Ll]acking edge|[Gg]aps in a wire|[Mm]issing seam", "small gaps in face outlines were closed"),
    (r"[Nn]ull area wire", "outlines enclosing no area were dropped"),
    (r"natural bounds", "a face without an outline was shown whole"),
    (r"not corrected|[Cc]annot orient|[Ii]mpossible to orient",
     "some faces point inwards and could not be turned; they may look dark"),
    (r"incorrectly oriented|[Ww]ire on face was reversed|[Oo]rientation of shell|orient",
     "faces pointing inwards were turned outwards, so they shade from the right side"),
    (r"[Nn]ot same parameter|tolerance", "edge tolerances were adjusted so faces meet"),
    (r"open shell", "a body with a hole in its skin is shown as a surface, not a solid"),
    (r"split into", "badly connected bodies were split into separate pieces"),
    (r"(Spot|Strip) face removed", "faces thinner than a line were removed"),
    (r"[Ii]ncomplete edge", "edges without any geometry were removed"),
)
_READER = re.compile(r"^repaired by the reader: (?P<msg>.*?)(?: \((?P<n>\d+)×\))?$", re.S)
_PART = re.compile(r"^part (?P<part>'[^']*'): inconsistent face orientation")


def in_user_words(note: str) -> str:
    """One load note as a sentence a designer understands (``note`` without the file name).

    >>> in_user_words("repaired by the reader: Resulting Geom_Surface is C0-continuous. (25×)")
    'The file was repaired while reading (25 places): some curved faces have sharp creases \
where the file describes them as smooth; the shading may show faint lines along them.'
    """
    found = _READER.match(note)
    if found:
        places = f" ({found['n']} places)" if found["n"] else ""
        return f"The file was repaired while reading{places}: {_meaning(found['msg'])}."
    part = _PART.match(note)
    if part:
        return (f"Part {part['part']}: some faces pointed inwards and were turned outwards, "
                "so they shade from the right side.")
    return note[:1].upper() + note[1:]


def _meaning(kernel_message: str) -> str:
    for pattern, meaning in _KERNEL_MEANINGS:
        if re.search(pattern, kernel_message):
            return meaning
    return f"the CAD kernel reports “{kernel_message.rstrip('.')}”"
