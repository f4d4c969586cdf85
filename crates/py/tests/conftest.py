import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session")
def hexafly_bin():
    """The command-line binary the Python results are compared with
    (HEXAFLY_BIN, or target/release/hexafly, built if missing)."""
    b = os.environ.get("HEXAFLY_BIN") or str(ROOT / "target" / "release" / "hexafly")
    if not os.path.isfile(b):
        subprocess.run(["cargo", "build", "--release", "-p", "hexafly"], cwd=ROOT, check=True)
    return b
