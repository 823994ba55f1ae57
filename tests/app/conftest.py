"""Fixtures for pipeline and CLI tests: small renders of the bundled demo part."""

from __future__ import annotations

import pytest

from app.commands.demo import demo_part

SMALL = (96, 72)


@pytest.fixture(scope="module")
def demo_path():
    return demo_part()


@pytest.fixture
def pipeline(demo_path):
    from app.pipeline import Pipeline

    return Pipeline.from_file(demo_path, size=SMALL, material="red-satin", illuminant="D65")
