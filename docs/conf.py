"""Sphinx configuration of frictionride's documentation (MyST Markdown, myst-nb, pydata theme).

Build it from the repository root (offline: nothing is fetched):

    sphinx-build -W --keep-going -n -b html docs build/html

``tests/test_docs.py`` builds a copy of this folder the same way, with the notebooks as the
notebook tests executed them (``FRICTIONRIDE_NOTEBOOKS_DIR``); without that variable the
committed notebooks, which carry no outputs, are rendered as they are. Generated pages and
copies land in ``_generated/`` and ``notebooks/`` beside this file (neither is committed).
"""

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
# the repository this folder belongs to (the docs test builds a copy of docs/ elsewhere)
ROOT = Path(os.environ.get("FRICTIONRIDE_REPO_ROOT", HERE.parent)).resolve()
sys.path.insert(0, str(HERE / "_ext"))
frictionride_root = str(ROOT)

project = "frictionride"
author = "the frictionride authors"
copyright = "the frictionride authors"

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "frictionride_docs",
]
# every page is Markdown (MyST) or a notebook; no intersphinx, no fetch at build time
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "**.ipynb_checkpoints", "_generated"]
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
# the notebooks are executed once, by tests/test_notebooks.py; the build only renders them
nb_execution_mode = "off"
nb_merge_streams = True

autodoc_member_order = "bysource"
autodoc_typehints = "description"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
nitpicky = True
# types from libraries this offline build has no inventory for
nitpick_ignore_regex = [
    (r"py:.*", r"(numpy|np|pandas|pd|pathlib|typing|collections|os|types|concurrent)\..*"),
    (r"py:.*", r"(Any|Mapping|Sequence|Iterable|Callable|Path|DataFrame|ndarray|NDArray)"),
]

html_theme = "pydata_sphinx_theme"
html_title = "frictionride"
html_static_path = []
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    # the theme's defaults reach no network at build time; no version switcher, no icons
    "icon_links": [],
}
html_sidebars = {"changelog": [], "reproducibility": []}


def _copy_notebooks():
    """The notebooks into notebooks/ beside this file: as executed by the notebook tests
    (FRICTIONRIDE_NOTEBOOKS_DIR) or, without them, as committed (no outputs).

    A notebook in the repository's notebooks/ links to a page as ``../docs/PAGE.md``; its copy
    sits in docs/notebooks/, where the same page is ``../PAGE.md``. The links are rewritten
    so, and the build then checks every one (a page that does not exist is a warning)."""
    source = Path(os.environ.get("FRICTIONRIDE_NOTEBOOKS_DIR", ROOT / "notebooks"))
    target = HERE / "notebooks"
    target.mkdir(exist_ok=True)
    for old in target.glob("*.ipynb"):
        old.unlink()
    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        text = (source / path.name).read_text(encoding="utf-8")
        (target / path.name).write_text(text.replace("](../docs/", "](../"), encoding="utf-8")


_copy_notebooks()
