"""Errors as the user reads them (app.core.messages.user_text): no class names."""

from __future__ import annotations

import pytest

from app.core.messages import NO_DETAILS, user_text
from rig.errors import RigError


@pytest.mark.parametrize("exc", [RigError("the filter wheel did not answer"), ValueError("bad CCT"),
                                 RuntimeError("render stopped")])
def test_the_message_without_its_class_name(exc):
    assert user_text(exc) == str(exc)
    assert type(exc).__name__ not in user_text(exc)


def test_a_file_error_names_the_file_and_the_problem(tmp_path):
    with pytest.raises(OSError) as err:
        open(tmp_path / "missing" / "satin.h5", "w")
    text = user_text(err.value)
    assert text.startswith(str(tmp_path / "missing" / "satin.h5") + ": no such file")
    assert "FileNotFoundError" not in text and "Errno" not in text


def test_an_empty_message_still_says_something():
    assert user_text(RuntimeError()) == NO_DETAILS


def test_a_key_error_is_an_unknown_name():
    assert user_text(KeyError("light")) == "unknown name 'light'"
