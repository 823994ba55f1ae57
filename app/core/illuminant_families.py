"""Illuminants grouped by family, for a chooser that the user can scan and search (Qt-free).

``spectral.illuminant_names()`` is one flat list of about 110 names (CIE illuminants,
colour-science's measured lamps, formula examples). :func:`illuminant_families` sorts them
into the families a lighting person thinks in; the rules are name patterns, so a new
registry entry lands in a family (or in "Other lamps") with no edit here.
"""

from __future__ import annotations

import re

#: (family, pattern its names match), first match wins; the order is the chooser's
FAMILIES = (
    ("Daylight (CIE D series)", r"D\d\d|ID\d\d|D:.*|[BC]"),
    ("Incandescent and blackbody (A)", r"A|blackbody:.*|.*Incandescent.*|60 A/W.*"),
    ("Fluorescent (F)", r"FL.*|F\d\d.*|T8 .*|.*TL-84|Thorn .*|.* FL|Natural"),
    ("LED", r".*LED.*|Luxeon .*|PHOS-\d"),
    ("Other lamps (discharge, xenon, equal energy)", r".*"),
)
#: the daylight family (the CCT slider keeps to CIE daylight there)
DAYLIGHT = FAMILIES[0][0]
#: the family of SPD files the user imported (they are not registry names)
IMPORTED = "Measured and imported (files)"
_COMPILED = tuple((family, re.compile(pattern, re.S)) for family, pattern in FAMILIES)


def family_of(name: str) -> str:
    """The family ``name`` belongs to (a registry name or a formula; anything else is a file).

    >>> family_of("D65"), family_of("FL11"), family_of("LED-B3"), family_of("blackbody:3200")
    ('Daylight (CIE D series)', 'Fluorescent (F)', 'LED', 'Incandescent and blackbody (A)')
    """
    return next(family for family, pattern in _COMPILED if pattern.fullmatch(name))


def illuminant_families(names, imported=()) -> dict[str, list[str]]:
    """``names`` by family, in :data:`FAMILIES` order and each in its given order.

    Parameters
    ----------
    names : iterable of str
        Registry names and formulas (``spectral.illuminant_names()``).
    imported : iterable of str
        SPD file paths the user imported: the last family, :data:`IMPORTED`.

    Returns
    -------
    dict
        family -> names; families with no name are left out.
    """
    out: dict[str, list[str]] = {family: [] for family, _ in FAMILIES}
    for name in names:
        out[family_of(name)].append(name)
    out[IMPORTED] = list(dict.fromkeys(imported))
    return {family: members for family, members in out.items() if members}


#: CCTs (K) of the named illuminants a CCT slider should start from; CIE 15:2018, table 9
_NOMINAL_K = {"A": 2856.0, "ID50": 5003.0, "ID65": 6504.0}
_D_SERIES = re.compile(r"D(\d\d)")


def nominal_cct(name: str) -> float | None:
    """The correlated colour temperature (K) ``name`` is known by, when it has one by definition.

    A formula's own temperature, A's 2856 K, a D-series illuminant's nominal CCT (the
    number times 100, times 1.4388/1.4380 for the revised c2: D65 is 6504 K); else None.

    >>> nominal_cct("D65"), nominal_cct("blackbody:3200"), nominal_cct("FL2")
    (6504.0, 3200.0, None)
    """
    prefix, _, arg = name.partition(":")
    if arg and prefix.lower() in ("blackbody", "d"):
        try:
            return float(arg)
        except ValueError:
            return None
    found = _D_SERIES.fullmatch(name)
    if found:
        return float(round(int(found[1]) * 100 * 1.4388 / 1.4380))
    return _NOMINAL_K.get(name)
