"""Load notes in a designer's words (cad.notes.in_user_words)."""

from __future__ import annotations

import re

import pytest

import cad
from cad.notes import in_user_words

#: words a designer should not have to read
JARGON = re.compile(r"Geom_|TopoDS|ShapeFix|C0|B-?rep|pcurve|wire", re.I)

#: messages exactly as OCCT 7.9's readers and ShapeFix word them (XSTEPResource/IGES, SHMessage)
KERNEL = ("Resulting Geom_Surface is C0-continuous.",
          "Basis surface is C0-continuous but was corrected to C1-continuous.",
          "Degenerated edge(s) detected", "Small edge(s) removed", "Self-intersection corrected",
          "Lacking edge(s) inserted", "Null area wire detected, wire skipped",
          "Face created with natural bounds", "Wire on face was reversed",
          "Faces were incorrectly oriented in the shell, corrected", "Not same parameter edge fixed",
          "Solid cannot be created from an open shell", "Improperly connected solid split into several parts",
          "Strip face removed", "Faces were incorrectly oriented in the shell, not corrected")


@pytest.mark.parametrize("message", KERNEL)
def test_every_known_kernel_repair_becomes_a_sentence_without_jargon(message):
    text = in_user_words(f"repaired by the reader: {message} (25×)")
    assert text.startswith("The file was repaired while reading (25 places): ")
    assert text.endswith(".") and not JARGON.search(text), text


def test_the_c0_warning_of_the_issue_reads_as_a_designer_would_say_it():
    text = in_user_words("repaired by the reader: Resulting Geom_Surface is C0-continuous. (25×)")
    assert "creases" in text and "25 places" in text


def test_an_unknown_kernel_message_is_quoted_not_lost():
    text = in_user_words("repaired by the reader: Something new happened.")
    assert "“Something new happened”" in text and "places" not in text


def test_our_own_orientation_repair_names_the_part_not_the_algorithm():
    note = ("part 'body': inconsistent face orientation in a closed shell (3 edges used twice in "
            "one direction); re-oriented the faces with ShapeFix_Shell")
    text = in_user_words(note)
    assert text.startswith("Part 'body':") and not JARGON.search(text)


def test_a_reversed_face_file_warns_in_user_words(data_dir):
    with pytest.warns(cad.CADWarning):
        scene = cad.load(data_dir / "cad_broken" / "dodgy_Tsh010_reversed_face_normal.stp")
    texts = [in_user_words(n) for n in scene.warnings]
    assert texts and all(not JARGON.search(t) for t in texts), texts
    assert any("outwards" in t for t in texts)
