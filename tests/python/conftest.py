# Shared by the Python tests: where the sources and the keyhole executable are (ctest
# passes them in the environment), and the package imported from the build tree.
import os
import pathlib

import pytest

SRC = pathlib.Path(os.environ.get("KEYHOLE_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
BIN = os.environ.get("KEYHOLE_BIN", str(SRC / "build" / "src" / "keyhole"))


@pytest.fixture
def src():
    return SRC


@pytest.fixture
def keyhole_bin():
    return BIN


def scene_path(rel):
    return str(SRC / rel)
