"""Shared fixtures: the repository, the shared test data, the msenv CLI binary."""

import os
import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]


def shared_data() -> pathlib.Path:
    """MSENV_SHARED_DATA, else ../shared/data beside the repository."""
    return pathlib.Path(os.environ.get("MSENV_SHARED_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def repo() -> pathlib.Path:
    return REPO


@pytest.fixture(scope="session")
def data() -> pathlib.Path:
    d = shared_data()
    if not d.is_dir():
        pytest.skip(f"the shared test data is not at {d} (set MSENV_SHARED_DATA)")
    return d


@pytest.fixture(scope="session")
def msenv_bin() -> str:
    """The msenv CLI (MSENV_BIN). Missing is a failure, never a silent skip:
    these tests are what proves the package equals the CLI."""
    b = os.environ.get("MSENV_BIN")
    if not b:
        pytest.fail("MSENV_BIN is not set: build the CLI (cargo build --release -p msenv-cli) and "
                    "set MSENV_BIN=target/release/msenv", pytrace=False)
    if not (os.path.isfile(b) and os.access(b, os.X_OK)):
        pytest.fail(f"MSENV_BIN={b} is not an executable file", pytrace=False)
    return b
