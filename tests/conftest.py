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

#: the groups that take longest (seconds on the two workers of a fresh checkout, measured
#: 2026-12-24: 297, 185, 161, 143, 109, 71, 57, 51), handed out first, longest first, so
#: that the two workers finish together; the rest follow in collection order
LONGEST_FIRST = (
    "test_vehicle_events.py",
    "notebooks",
    "test_timoshenko.py",
    "test_determinism.py",
    "test_vehicles.py",
    "test_layered.py",
    "test_sweep.py",
    "test_faults.py",
)


def _group(item) -> str:
    marker = item.get_closest_marker("xdist_group")
    if marker is not None:
        return marker.args[0] if marker.args else marker.kwargs.get("name", "default")
    name = item.path.name
    return "notebooks" if name in _NOTEBOOK_FILES else name


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``--dist loadgroup``, set in pyproject.toml), a test file runs
    whole on one worker, so that its module fixtures (fresh processes, sweeps, executed
    notebooks) are made once; the two files of the notebooks share a group. The groups of
    LONGEST_FIRST come first (every worker collects the same order)."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(_group(item)))
    rank = {group: k for k, group in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(_group(item), len(rank)))  # stable: the rest kept


#: seconds the warm-up of numba's cache may take before the session goes on without it
WARM_UP_TIMEOUT_S = 600


def pytest_configure(config):
    """On the controller of a pytest-xdist session with two workers or more:
    - hand out the groups in the order of the collection (LONGEST_FIRST), not by their
      number of tests (xdist's default);
    - compile the kernels into numba's disk cache once (tests/warm_kernels.py, its parts
      side by side) while the workers start and collect, and let them run tests only then
      (:func:`pytest_runtestloop`), so that they load the kernels instead of compiling
      each its own copy at the same time; for the whole suite only (``pytest`` given no
      paths). ``FRICTIONRIDE_TEST_WARM_UP=0`` leaves the warm-up out."""
    workers = getattr(config.option, "numprocesses", 0) or 0
    if hasattr(config, "workerinput") or not isinstance(workers, int) or workers < 2:
        return
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False
    if os.environ.get("FRICTIONRIDE_TEST_WARM_UP", "1") == "0":
        return
    # the whole suite only (no paths given): a run of a few files compiles what they need
    if getattr(config, "args_source", None) != pytest.Config.ArgsSource.TESTPATHS:
        return
    import subprocess
    import tempfile
    import time

    import warm_kernels

    script = Path(__file__).with_name("warm_kernels.py")
    # the Green's functions it computes go to a scratch cache: the session's is its own
    scratch = tempfile.TemporaryDirectory(prefix="frictionride-warm-")
    env = {**os.environ, "FRICTIONRIDE_CACHE_DIR": scratch.name}
    procs = {
        part: subprocess.Popen(
            [sys.executable, str(script), part],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for part in warm_kernels.PARTS
    }
    config._frictionride_warm_up = (procs, scratch, time.perf_counter())


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_runtestloop(session):
    """The controller waits for the warm-up (:func:`pytest_configure`) before it hands out
    any test; the workers have started and collected meanwhile."""
    warm = getattr(session.config, "_frictionride_warm_up", None)
    if warm is not None:
        import subprocess
        import time

        procs, scratch, started = warm
        failed = []
        for part, proc in procs.items():
            try:
                _, err = proc.communicate(timeout=WARM_UP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()
                err = f"still running after {WARM_UP_TIMEOUT_S} s"
            if proc.returncode:
                failed.append(f"part {part}: {err.strip().splitlines()[-1:]}")
        scratch.cleanup()
        note = f"numba's cache warmed in {time.perf_counter() - started:.0f} s"
        if failed:  # the tests compile for themselves, and say what fails
            note += "; the warm-up failed (" + "; ".join(failed) + ")"
        session.config.get_terminal_writer().line(note)
    return (yield)
