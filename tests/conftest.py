import os
import sys
from pathlib import Path

import pytest

# the naive reference and the closed forms live beside the tests
sys.path.insert(0, str(Path(__file__).parent))

# keep the Green's function cache of the test session out of the user's cache folder
os.environ.setdefault(
    "FRICTIONRIDE_CACHE_DIR", str(Path(__file__).parent.parent / ".pytest_cache" / "frictionride")
)


@pytest.fixture(scope="session")
def paper():
    from frictionride import resolve

    return resolve("paper")
