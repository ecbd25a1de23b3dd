"""Boundary checks, run with the test suite from the repository root.

- the import contracts of pyproject.toml's ``[tool.importlinter]`` (``lint-imports``): the
  compiled kernel imports numpy and numba only, the numerical modules never import pandas,
  pyarrow, matplotlib or dask (imports inside functions count, and so do chains through other
  frictionride modules);
- the same for the kernel read from its source: every ``import`` in kernel.py, at the top or
  inside a function, is of numpy, numba, ``__future__``, frictionride._jit or
  frictionride._vector;
- ``ruff check`` and ``ruff format --check`` over src, tests and benchmarks (``[tool.ruff]``).

The tools run on the working tree (``PYTHONPATH=src``), not on an installed copy of the
package, and write no cache into the repository.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "src"
KERNEL = SRC / "frictionride" / "kernel.py"
RUFF_PATHS = ("src", "tests", "benchmarks")

#: what kernel.py may import: these packages (and their submodules) ...
KERNEL_PACKAGES = ("numpy", "numba", "__future__")
#: ... and these frictionride modules: the one place owning numba's flags, and the kernels'
#: vector intrinsics
KERNEL_MODULES = ("frictionride._jit", "frictionride._vector")

#: ``python -m importlinter.cli`` runs nothing and exits 0; call the console script's function
LINT_IMPORTS = (
    "-c",
    "import sys; from importlinter.cli import lint_imports_command; "
    "sys.exit(lint_imports_command())",
)


def _run(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """``python *args`` from the repository root, with the test session's Python."""
    return subprocess.run(
        [sys.executable, *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def _require_success(result: subprocess.CompletedProcess, what: str) -> None:
    if result.returncode != 0:
        pytest.fail(
            f"{what} exited with {result.returncode}\n"
            f"--- stdout\n{result.stdout}\n--- stderr\n{result.stderr}",
            pytrace=False,
        )


def test_import_contracts():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(SRC), env.get("PYTHONPATH")]))
    result = _run(*LINT_IMPORTS, "--no-cache", "--no-logo", "pyproject.toml", env=env)
    _require_success(result, "lint-imports")
    # every contract of the configuration was checked (not a run that checked nothing)
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    n_contracts = len(config["tool"]["importlinter"]["contracts"])
    assert f"Contracts: {n_contracts} kept, 0 broken." in result.stdout, result.stdout


def test_ruff_check():
    result = _run("-m", "ruff", "check", "--no-cache", *RUFF_PATHS)
    _require_success(result, "ruff check " + " ".join(RUFF_PATHS))


def test_ruff_format():
    # one line per file (the full format prints every file's diff)
    result = _run(
        "-m", "ruff", "format", "--check", "--no-cache", "--output-format", "concise", *RUFF_PATHS
    )
    paths = " ".join(RUFF_PATHS)
    _require_success(
        result,
        f"ruff format --check {paths} (see the changes: ruff format --diff {paths}; make "
        f"them: ruff format {paths})",
    )


def imported_modules(source: str, package: str = "frictionride") -> list[tuple[int, str]]:
    """(line, module) of every import in ``source``, a module of ``package``, wherever it
    stands (module level, functions, classes, branches). Relative imports are resolved
    against ``package``; ``from package import name`` gives ``package.name``; a call of
    ``__import__`` or ``import_module`` gives ``<dynamic import>``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level > 1:
                found.append((node.lineno, "." * node.level + (node.module or "")))
                continue
            base = package if node.level == 1 else node.module
            if node.level == 1 and node.module:
                base = f"{package}.{node.module}"
            if base == package:  # from . import x / from frictionride import x
                found.extend((node.lineno, f"{package}.{alias.name}") for alias in node.names)
            else:
                found.append((node.lineno, base))
        elif isinstance(node, ast.Call):
            func = node.func
            name = func.id if isinstance(func, ast.Name) else getattr(func, "attr", None)
            if name in ("__import__", "import_module"):
                found.append((node.lineno, "<dynamic import>"))
    return sorted(found)


def _allowed_in_kernel(module: str) -> bool:
    return module.split(".")[0] in KERNEL_PACKAGES or any(
        module == allowed or module.startswith(allowed + ".") for allowed in KERNEL_MODULES
    )


def test_kernel_imports_numpy_and_numba_only():
    found = imported_modules(KERNEL.read_text())
    bad = [
        f"kernel.py:{line}: {module}" for line, module in found if not _allowed_in_kernel(module)
    ]
    assert not bad, (
        "frictionride.kernel may import only numpy, numba, __future__, frictionride._jit and "
        "frictionride._vector:\n" + "\n".join(bad)
    )


@pytest.mark.parametrize(
    "source, allowed",
    [
        ("import numpy as np", True),
        ("from numba import njit, prange", True),
        ("import numba.core.types", True),
        ("from __future__ import annotations", True),
        ("from ._jit import FASTMATH_MODE, kernel", True),
        ("from . import _jit", True),
        ("from frictionride._jit import kernel", True),
        ("from ._vector import WIDTH as VECTOR_WIDTH, head_block4", True),
        ("from ._vectors import head_block4", False),
        ("import scipy.signal", False),
        ("def f():\n    import pandas as pd", False),
        ("class C:\n    def f(self):\n        if True:\n            from math import pi", False),
        ("from . import errors", False),
        ("from .errors import ParameterError", False),
        ("from frictionride import ParameterError", False),
        ("import frictionride", False),
        ("from .. import something", False),
        ("from ._jitx import kernel", False),
        ("import typing", False),
        ("try:\n    import tqdm\nexcept ImportError:\n    pass", False),
        ("mod = __import__('scipy')", False),
        ("import numpy\nnumpy.lib.utils.import_module('scipy')", False),
    ],
)
def test_kernel_import_check_sees(source, allowed):
    """The check above catches an import wherever it stands (its own test)."""
    found = imported_modules(source)
    assert found
    assert all(_allowed_in_kernel(module) for _, module in found) == allowed, found
