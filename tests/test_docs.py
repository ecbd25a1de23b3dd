"""The documentation: the README and the site under ``docs/``.

- The site builds with Sphinx, warnings as errors, nitpicky (``-W --keep-going -n``): a broken
  link, a reference that does not resolve, a page outside the table of contents all fail it.
  It renders the notebooks from the session's one quick-mode execution, the one
  ``tests/test_notebooks.py`` checks (the ``executed_notebooks`` fixture of conftest.py).
- The built pages answer what a new user asks, without reading code.
- Every code block of the README and of the pages runs here, in order, page by page, or says
  in its first line why not (``bash no-run: the reason``).
- The notebooks and presets the pages list are the repository's.
"""

import html.parser
import os
import re
import shlex
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
README = ROOT / "README.md"
# folders of docs/ that the build writes (copies and generated pages), not sources
BUILT_HERE = ("_generated", "notebooks", "_build")
PAGES = sorted(
    p
    for p in DOCS.rglob("*.md")
    if p.relative_to(DOCS).parts[0] not in BUILT_HERE and p.parent != DOCS / "_ext"
)
MARKDOWN = [README, *PAGES]
NOTEBOOKS = sorted(p.name for p in (ROOT / "notebooks").glob("*.ipynb"))
README_MAX_LINES = 200

# a block of one of these languages runs here; "text" holds equations, not code
RUNNABLE = ("bash", "python", "toml")
NOT_CODE = ("text",)
NO_RUN = re.compile(r"^no-run:\s*\S")


def _name(path: Path) -> str:
    return str(path.relative_to(ROOT))


# --- code blocks ---------------------------------------------------------------------------


def code_blocks(path: Path):
    """(line, language, info after the language, source) of every fenced block of a page.
    MyST directives (```{toctree}, ```{include}, ...) are not code blocks."""
    blocks, lines = [], path.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        m = re.match(r"^(\s*)(`{3,})(.*)$", lines[i])
        if not m:
            i += 1
            continue
        indent, fence, info = m.groups()
        start, body = i + 1, []
        i += 1
        while i < len(lines) and not re.match(rf"^\s*{fence}\s*$", lines[i]):
            body.append(lines[i][len(indent) :] if lines[i].startswith(indent) else lines[i])
            i += 1
        i += 1
        info = info.strip()
        if info.startswith("{"):
            continue
        language, _, rest = info.partition(" ")
        blocks.append((start, language, rest.strip(), "\n".join(body) + "\n"))
    return blocks


def _blocks_to_run(path: Path):
    return [b for b in code_blocks(path) if b[1] in RUNNABLE and not NO_RUN.match(b[2])]


def test_code_blocks_are_found():
    """The parser sees the blocks (a parser that found none would make the tests below pass
    on anything)."""
    found = {path: code_blocks(path) for path in MARKDOWN}
    assert sum(len(b) for b in found.values()) > 40
    assert [b[1] for b in found[DOCS / "guide" / "sweeps.md"]].count("toml") >= 1
    assert any(_blocks_to_run(path) for path in MARKDOWN)


@pytest.mark.parametrize("path", MARKDOWN, ids=_name)
def test_every_code_block_runs_or_says_why_not(path):
    wrong = [
        f"{_name(path)}:{line}: ```{language} {info}".rstrip()
        for line, language, info, _ in code_blocks(path)
        if not (language in NOT_CODE or NO_RUN.match(info) or (language in RUNNABLE and not info))
    ]
    assert not wrong, (
        f"each code block is one of {RUNNABLE} (run by tests/test_docs.py), or {NOT_CODE}, or "
        "says after its language why it is not run ('```bash no-run: the reason'): "
        + "; ".join(wrong)
    )


def _run_bash(source: str, where: str):
    """Each line of a bash block: frictionride commands, joined by && at most, run in this
    process through the command line's own entry point."""
    from frictionride.cli import main

    for line in source.splitlines():
        words = shlex.split(line, comments=True)
        if not words:
            continue
        commands = [[]]
        for word in words:
            if word == "&&":
                commands.append([])
            else:
                commands[-1].append(word)
        for command in commands:
            assert command and command[0] == "frictionride", (
                f"{where}: only frictionride commands run here; mark the block "
                f"'no-run: the reason' to show {line!r} without running it"
            )
            status = main(command[1:])
            assert status in (0, None), f"{where}: {line!r} exited with {status}"


def _run_toml(source: str, where: str):
    """A spec: written as ``<its name>.toml`` (the page's later blocks may run it) and loaded
    as frictionride loads a spec file."""
    import frictionride

    name = tomllib.loads(source).get("name")
    assert name, f"{where}: a spec block names itself (name = ...), the file it is saved as"
    path = Path(f"{name}.toml")
    path.write_text(source)
    frictionride.load_spec(path)


@pytest.mark.parametrize("path", [p for p in MARKDOWN if _blocks_to_run(p)], ids=lambda p: _name(p))
def test_the_code_blocks_of_a_page_run(path, tmp_path, monkeypatch, capsys):
    """The blocks of one page, in the page's order, in a fresh folder holding the
    repository's examples/ (Python blocks share one namespace, as a reader's session would)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    namespace = {"__name__": "__docs__"}
    for line, language, _, source in _blocks_to_run(path):
        where = f"{_name(path)}:{line}"
        if language == "python":
            exec(compile(source, where, "exec"), namespace)
        elif language == "bash":
            _run_bash(source, where)
        else:
            _run_toml(source, where)


# --- the README -----------------------------------------------------------------------------


def _links(path: Path):
    text = path.read_text(encoding="utf-8")
    return re.findall(r"\]\(([^)\s]+)\)", text)


def test_the_readme_is_short():
    assert len(README.read_text(encoding="utf-8").splitlines()) <= README_MAX_LINES


def test_the_readme_links_resolve_and_lead_into_the_docs():
    links = [link for link in _links(README) if "://" not in link]
    missing = [link for link in links if not (ROOT / link.split("#")[0]).exists()]
    assert not missing, missing
    assert sum(link.startswith("docs/") and link.endswith(".md") for link in links) >= 5
    assert any(link.endswith(".png") for link in links)  # its one figure


def test_the_readme_says_which_docs_tool():
    text = README.read_text(encoding="utf-8")
    assert "Sphinx" in text and "MyST" in text and "myst-nb" in text


# --- lists that must match the repository ---------------------------------------------------


def _bullet(text: str, label: str) -> str:
    """The README's bullet ``- **label**: ...`` under "What is in the box", all its lines."""
    box = text[text.index("## What is in the box") :]
    start = box.index(f"- **{label}**")
    ends = [i for i in (box.find("\n- ", start), box.find("\n\n", start)) if i >= 0]
    return box[start : min(ends)]


def _bulleted_names(text: str, pattern: str):
    return sorted(set(re.findall(pattern, text, re.M)))


def test_the_notebooks_listed_are_the_repositorys():
    stems = sorted(Path(n).stem for n in NOTEBOOKS)
    page = (DOCS / "reproducing" / "index.md").read_text(encoding="utf-8")
    assert _bulleted_names(page, r"^- `(\d\d_\w+)`") == stems
    assert _bulleted_names(page, r"^\.\./notebooks/(\d\d_\w+)$") == stems
    readme = README.read_text(encoding="utf-8")
    assert _bulleted_names(readme, r"`notebooks/(\d\d_\w+)\.ipynb`") == stems
    counts = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7}
    for text in (page, readme):
        said = re.findall(r"\b(\w+) notebooks\b", text, re.I)
        stated = [counts[w.lower()] for w in said if w.lower() in counts]
        assert stated and set(stated) == {len(stems)}, said


def test_the_presets_listed_are_the_repositorys():
    import frictionride

    presets = sorted(frictionride.PRESETS)
    page = (DOCS / "guide" / "presets.md").read_text(encoding="utf-8")
    assert _bulleted_names(page, r"^\| `([\w-]+)` \|") == presets
    in_the_box = _bullet(README.read_text(encoding="utf-8"), "Presets")
    assert sorted(set(re.findall(r"`([\w-]+)`", in_the_box))) == presets


def test_the_verbs_listed_are_the_command_lines():
    from frictionride.cli import build_parser

    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
    in_the_box = _bullet(README.read_text(encoding="utf-8"), "Commands")
    assert sorted(re.findall(r"`frictionride (\w+)`", in_the_box)) == sorted(sub.choices)


# --- the site -------------------------------------------------------------------------------


class _Text(html.parser.HTMLParser):
    """The visible text of a page, and the text of each table row."""

    def __init__(self):
        super().__init__()
        self.parts, self.rows, self._row, self._skip = [], [], None, 0

    def handle_starttag(self, tag, attrs):
        if tag in ("script", "style"):
            self._skip += 1
        elif tag == "tr":
            self._row = []

    def handle_endtag(self, tag):
        if tag in ("script", "style"):
            self._skip -= 1
        elif tag == "tr" and self._row is not None:
            self.rows.append(" ".join(" ".join(self._row).split()))
            self._row = None

    def handle_data(self, data):
        if not self._skip:
            self.parts.append(data)
            if self._row is not None:
                self._row.append(data)


class Site:
    def __init__(self, folder: Path, result: subprocess.CompletedProcess):
        self.folder, self.result = folder, result

    def page(self, name: str) -> _Text:
        parser = _Text()
        parser.feed((self.folder / name).read_text(encoding="utf-8"))
        parser.text = " ".join(" ".join(parser.parts).split())
        return parser


@pytest.fixture(scope="session")
def site(executed_notebooks, tmp_path_factory):
    """The site built as a reader gets it, from a copy of docs/ (nothing is written into the
    repository), with the notebooks as this session executed them."""
    for name in NOTEBOOKS:
        executed_notebooks.run(name)  # a notebook that fails fails the site too, saying why
    work = tmp_path_factory.mktemp("site")
    source = work / "docs"
    shutil.copytree(DOCS, source, ignore=shutil.ignore_patterns(*BUILT_HERE, "__pycache__"))
    env = {
        **os.environ,
        "FRICTIONRIDE_REPO_ROOT": str(ROOT),
        "FRICTIONRIDE_NOTEBOOKS_DIR": str(executed_notebooks.executed),
    }
    out = work / "html"
    command = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-n", "-q", "-b", "html"]
    command += ["-d", str(work / "doctrees"), str(source), str(out)]
    result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=900)
    return Site(out, result)


def test_the_site_builds_with_warnings_as_errors(site):
    assert site.result.returncode == 0, site.result.stdout + site.result.stderr
    assert "WARNING" not in site.result.stderr and "ERROR" not in site.result.stderr
    for page in PAGES:
        built = site.folder / page.relative_to(DOCS).with_suffix(".html")
        assert built.exists(), built


def test_the_site_renders_the_executed_notebooks(site):
    for name in NOTEBOOKS:
        page = (site.folder / "notebooks" / name).with_suffix(".html").read_text()
        assert page.count("<img") >= 5, name  # the figures of the quick-mode execution


def test_the_site_says_the_command_for_fig12_on_the_wagon(site):
    text = site.page("guide/vehicles.html").text
    assert "frictionride sweep examples/fig12_wagon.toml" in text


def test_the_site_says_what_dq_rms_n_2_means_with_its_unit(site):
    rows = [row for row in site.page("guide/outputs.html").rows if "dq_rms_n_2" in row]
    assert rows, "no row of the output tables names dq_rms_n_2"
    assert any("RMS" in row and "dynamic contact force" in row and "(N)" in row for row in rows)


def test_the_site_says_which_wb_weighting_the_optimum_uses(site):
    text = site.page("guide/comfort.html").text
    assert re.search(r"optimum[^.]*\bEN 12299\b", text), "the optimum's Wb weighting"


def test_the_site_says_how_long_the_surface_takes_when_and_where(site):
    page = site.page("performance.html")
    rows = [row for row in page.rows if "examples/surface.toml" in row]
    assert rows and re.search(r"\d+ min \d+ s", rows[0]), rows
    section = page.text[page.text.index("How long the examples take") :]
    section = section[: section.index("examples/surface.toml")]
    assert re.search(r"measured (on )?20\d\d-\d\d-\d\d", section), "the date of that figure"
    assert "2-core" in section and "x86_64" in section, "the machine of that figure"


def test_the_docs_pages_named_in_the_repository_exist():
    """A page named by its path (``docs/theory/green.md``) in the README, the pages, the
    notebooks, the tests or the benchmarks exists: a page renamed or split leaves no pointer
    to nothing behind. The changelog may name what was."""
    places = [README, *(p for p in PAGES if p.name != "changelog.md")]
    for folder, pattern in (
        ("notebooks", "*.ipynb"),
        ("tests", "*.py"),
        ("benchmarks", "*.py"),
        ("src/frictionride", "*.py"),
    ):
        places += sorted((ROOT / folder).glob(pattern))
    missing = [
        f"{_name(path)}: {page}"
        for path in places
        for page in re.findall(r"\bdocs/[\w./-]*?\.md\b", path.read_text(encoding="utf-8"))
        if not (ROOT / page).exists() and "PAGE" not in page
    ]
    assert not missing, missing


def test_the_parameter_reference_lists_every_key(site):
    from frictionride.parameters import keys_table

    text = site.page("reference/parameters.html").text
    missing = [row["key"] for row in keys_table() if row["key"] not in text]
    assert not missing, missing
