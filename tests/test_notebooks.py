"""The notebooks: each runs clean from top to bottom in quick mode (``FRICTIONRIDE_QUICK=1``),
making its own inputs in a fresh results folder, on a kernel that is this test session's
Python; and the committed notebooks carry no outputs (the test makes them).

"Clean" means no cell raises and none writes to stderr (where warnings go).
"""

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK_DIR = ROOT / "notebooks"
NOTEBOOKS = [
    "01_paper_figures.ipynb",
    "02_friction_speed_surface.ipynb",
    "03_validation.ipynb",
    "04_vehicles.ipynb",
]
KERNEL_NAME = "frictionride-tests"
CELL_TIMEOUT_S = 600


def _read(path):
    import nbformat

    return nbformat.read(path, as_version=4)


def test_the_notebooks_are_all_here():
    assert sorted(p.name for p in NOTEBOOK_DIR.glob("*.ipynb")) == NOTEBOOKS


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_committed_notebook_has_no_outputs(name):
    nb = _read(NOTEBOOK_DIR / name)
    code = [cell for cell in nb.cells if cell.cell_type == "code"]
    assert code
    for cell in code:
        assert cell.outputs == [] and cell.execution_count is None, cell.source[:80]


@pytest.fixture(scope="session")
def jupyter_path(tmp_path_factory):
    """A folder holding one kernelspec whose argv is this interpreter. Put first on
    JUPYTER_PATH, it needs nothing installed beyond ipykernel and cannot be shadowed by a
    user's or the system's ``python3`` kernelspec pointing at another Python."""
    folder = tmp_path_factory.mktemp("jupyter")
    spec = folder / "kernels" / KERNEL_NAME
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(
        json.dumps(
            {
                "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                "display_name": "frictionride tests",
                "language": "python",
            }
        )
    )
    return folder


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_clean_in_quick_mode(name, jupyter_path, tmp_path, monkeypatch):
    from nbclient import NotebookClient

    monkeypatch.setenv("FRICTIONRIDE_QUICK", "1")
    monkeypatch.setenv("FRICTIONRIDE_RESULTS_DIR", str(tmp_path / "results"))
    monkeypatch.setenv("JUPYTER_PATH", str(jupyter_path))
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(tmp_path / "runtime"))
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")  # debugpy's frozen-modules note
    nb = _read(NOTEBOOK_DIR / name)
    client = NotebookClient(
        nb,
        kernel_name=KERNEL_NAME,
        timeout=CELL_TIMEOUT_S,
        resources={"metadata": {"path": str(NOTEBOOK_DIR)}},
    )
    client.execute()  # raises CellExecutionError naming the cell on any error

    stderr = [
        (i, out.text)
        for i, cell in enumerate(nb.cells)
        if cell.cell_type == "code"
        for out in cell.outputs
        if out.output_type == "stream" and out.name == "stderr"
    ]
    assert not stderr, stderr
    images = sum(
        "image/png" in out.get("data", {})
        for cell in nb.cells
        if cell.cell_type == "code"
        for out in cell.outputs
    )
    assert images >= 5
    # everything it made went to the results folder it was given
    if name != "03_validation.ipynb":
        assert any((tmp_path / "results" / "quick").rglob("*.parquet"))
