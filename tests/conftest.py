"""Shared fixtures: the real JIGSAWS copy and a small synthetic dataset."""

import os
from pathlib import Path

import pytest

SKIP_REASON = (
    "real JIGSAWS data not found: set SKSIAM_DATA_HOME to a JIGSAWS copy "
    "(e.g. SKSIAM_DATA_HOME=../shared/jigsaws) to run this test"
)


def pytest_configure(config):
    """Make a relative ``SKSIAM_DATA_HOME`` absolute, against where pytest started.

    The README's ``SKSIAM_DATA_HOME=../shared/jigsaws`` is relative to the
    directory the command runs in; tests that change directory, and the
    Sphinx build of test_docs (whose gallery runs the examples from docs/),
    inherit the absolute path instead.
    """
    home = os.environ.get("SKSIAM_DATA_HOME")
    if home and not Path(home).expanduser().is_absolute():
        os.environ["SKSIAM_DATA_HOME"] = str(Path(home).expanduser().resolve())


@pytest.fixture(scope="session")
def data_home():
    """Path of the real JIGSAWS copy named by ``SKSIAM_DATA_HOME``, else skip."""
    home = os.environ.get("SKSIAM_DATA_HOME")
    if not home or not Path(home).is_dir():
        if os.environ.get("SKSIAM_REQUIRE_DATA"):
            pytest.fail("SKSIAM_REQUIRE_DATA is set but " + SKIP_REASON)
        pytest.skip(SKIP_REASON)
    return Path(home)
