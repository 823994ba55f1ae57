"""Illuminants by family (app.core.illuminant_families): every registry name in one family."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

import spectral
from app.core.illuminant_families import (
    DAYLIGHT,
    FAMILIES,
    IMPORTED,
    family_of,
    illuminant_families,
    nominal_cct,
)

EXPECTED = {"D65": DAYLIGHT, "D:6500": DAYLIGHT, "A": "Incandescent and blackbody (A)",
            "blackbody:3200": "Incandescent and blackbody (A)", "FL11": "Fluorescent (F)",
            "Philips TL-84": "Fluorescent (F)", "Daylight FL": "Fluorescent (F)",
            "F32T8/TL841 (Triphosphor)": "Fluorescent (F)", "LED-B3": "LED",
            "4-LED Yellow": "LED", "Luxeon WW 2880": "LED", "HPS": FAMILIES[-1][0]}


def test_every_registry_name_is_in_exactly_one_family_in_registry_order():
    names = spectral.illuminant_names()
    families = illuminant_families(names, imported=["lamp.csv", "lamp.csv"])
    listed = [n for family, members in families.items() if family != IMPORTED for n in members]
    assert sorted(listed) == sorted(names) and len(listed) == len(set(listed))
    assert list(families) == [f for f, _ in FAMILIES] + [IMPORTED]
    assert families[IMPORTED] == ["lamp.csv"]
    for family, members in families.items():
        assert members == [n for n in [*names, "lamp.csv"] if n in members], family


def test_well_known_names_land_where_a_lighting_person_looks():
    assert {name: family_of(name) for name in EXPECTED} == EXPECTED
    assert len(illuminant_families(spectral.illuminant_names())["LED"]) >= 20


@given(st.text(max_size=40))
def test_any_text_has_a_family(text):
    assert family_of(text) in {f for f, _ in FAMILIES}


def test_nominal_cct():
    assert nominal_cct("D65") == 6504.0 and nominal_cct("D50") == 5003.0 and nominal_cct("A") == 2856.0
    assert nominal_cct("D:7000") == 7000.0 and nominal_cct("blackbody:2700") == 2700.0
    assert nominal_cct("FL2") is None and nominal_cct("blackbody:warm") is None
