import json
import os
import sys
from pathlib import Path

import pytest

# the naive reference and the closed forms live beside the tests
sys.path.insert(0, str(Path(__file__).parent))

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"

# keep the Green's function cache of the test session out of the user's cache folder
os.environ.setdefault(
    "FRICTIONRIDE_CACHE_DIR", str(Path(__file__).parent.parent / ".pytest_cache" / "frictionride")
)


@pytest.fixture(scope="session")
def paper():
    from frictionride import resolve

    return resolve("paper")


NOTEBOOK_KERNEL_NAME = "frictionride-tests"
NOTEBOOK_CELL_TIMEOUT_S = 600


class ExecutedNotebooks:
    """The notebooks of ``notebooks/``, each executed at most once per test session in quick
    mode (``FRICTIONRIDE_QUICK=1``) on a kernel that is this session's Python, into a results
    folder of its own. ``tests/test_notebooks.py`` checks each execution and
    ``tests/test_docs.py`` renders the same executed copies into the documentation site, so
    the notebooks are not run twice."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.jupyter_path = folder / "jupyter"
        spec = self.jupyter_path / "kernels" / NOTEBOOK_KERNEL_NAME
        spec.mkdir(parents=True)
        # first on JUPYTER_PATH, it needs nothing installed beyond ipykernel and cannot be
        # shadowed by a user's or the system's python3 kernelspec pointing at another Python
        (spec / "kernel.json").write_text(
            json.dumps(
                {
                    "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                    "display_name": "frictionride tests",
                    "language": "python",
                }
            )
        )
        self.executed = folder / "executed"
        self.executed.mkdir()
        self._done = {}

    def results_dir(self, name: str) -> Path:
        return self.folder / "results" / Path(name).stem

    def run(self, name: str):
        """The executed notebook ``name`` (an nbformat node); raises what its execution
        raised (``CellExecutionError`` names the cell), the same error at every call."""
        if name not in self._done:
            try:
                self._done[name] = (self._execute(name), None)
            except Exception as exc:  # kept, and raised again to every caller
                self._done[name] = (None, exc)
        nb, error = self._done[name]
        if error is not None:
            raise error
        return nb

    def _execute(self, name: str):
        import nbformat
        from nbclient import NotebookClient

        scratch = self.folder / "scratch" / Path(name).stem
        scratch.mkdir(parents=True)
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("FRICTIONRIDE_QUICK", "1")
            mp.setenv("FRICTIONRIDE_RESULTS_DIR", str(self.results_dir(name)))
            mp.setenv("JUPYTER_PATH", str(self.jupyter_path))
            mp.setenv("JUPYTER_RUNTIME_DIR", str(scratch / "runtime"))
            mp.setenv("IPYTHONDIR", str(scratch / "ipython"))
            mp.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")  # debugpy's frozen-modules note
            nb = nbformat.read(NOTEBOOK_DIR / name, as_version=4)
            client = NotebookClient(
                nb,
                kernel_name=NOTEBOOK_KERNEL_NAME,
                timeout=NOTEBOOK_CELL_TIMEOUT_S,
                resources={"metadata": {"path": str(NOTEBOOK_DIR)}},
            )
            client.execute()
        nbformat.write(nb, self.executed / name)
        return nb


@pytest.fixture(scope="session")
def executed_notebooks(tmp_path_factory):
    return ExecutedNotebooks(tmp_path_factory.mktemp("notebooks"))


#: test files that share the session's notebook execution (``executed_notebooks``): one
#: xdist group, so that the notebooks run once, on one worker
_NOTEBOOK_FILES = {"test_docs.py", "test_notebooks.py"}


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``--dist loadgroup``, set in pyproject.toml), a test file runs
    whole on one worker, so that its module fixtures (fresh processes, sweeps, executed
    notebooks) are made once; the two files of the notebooks share a group."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            name = item.path.name
            item.add_marker(
                pytest.mark.xdist_group("notebooks" if name in _NOTEBOOK_FILES else name)
            )
