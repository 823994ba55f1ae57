"""Shared test fixtures: paths to test data, and ../shared when present (optional)."""

from __future__ import annotations

from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
DATA = TESTS / "data"
REPO = TESTS.parent
SHARED_DATA = REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """tests/data: the files tests need, copied with their licences (see NOTICE.md)."""
    return DATA


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """../shared/data when it exists (developer machines and CI); tests using it skip otherwise."""
    if not SHARED_DATA.is_dir():
        pytest.skip("../shared/data not present")
    return SHARED_DATA


#: image size of pipeline and CLI tests: small, so the suite stays fast on 2 cores
SMALL = (96, 72)


@pytest.fixture(scope="module")
def demo_path():
    """The bundled demo part (STEP)."""
    from app.demo import demo_part

    return str(demo_part())


@pytest.fixture
def pipeline(demo_path):
    """A fresh pipeline on the demo part: red satin under D65 at :data:`SMALL`."""
    from app.core.pipeline import Pipeline

    return Pipeline.from_file(demo_path, size=SMALL, material="red-satin", illuminant="D65")
