"""pytest setup for validation/: makes `drapeval` and `cases` importable and builds drape once per session."""

import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import drapeval  # noqa: E402


@pytest.fixture(scope="session")
def drape():
    """The drape binary (built on first use with drapeval's cargo profile, cached for the session)."""
    try:
        return drapeval.drape_binary()
    except drapeval.DrapeError as e:
        pytest.fail(str(e))
