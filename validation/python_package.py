"""The Python package `drape` for the tests that use it (validation/tests/test_python_*.py).

README's test command installs it into validation/.venv (`pip install ./crates/python`, built by maturin
from the workspace crate drape-python). Without it those tests fail at collection with what to run, rather
than being skipped: a missing package is a broken install, not a reason to test less.
"""

import pytest

try:
    import drape
except ImportError as e:  # pragma: no cover - the message is the point
    pytest.fail(
        f"the Python package drape is not installed ({e}): run "
        "`validation/.venv/bin/pip install ./crates/python` from the repository root "
        "(docs/python.md, 'Install')",
        pytrace=False,
    )

__all__ = ["drape"]
