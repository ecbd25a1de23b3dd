"""The pages generated at build time, so that they cannot drift from the code:

- ``_generated/parameters.md``: every parameter key, from :func:`frictionride.parameters.keys_table`,
  the rows ``frictionride keys`` prints;
- ``_generated/benchmarks.md``: ``benchmarks/results.json`` through the harness's own
  ``markdown()`` (the text of ``benchmarks/results.md``), under what the file says of its
  machine and date.

Both are written when the build starts and included by ``reference/parameters.md`` and
``performance.md``.

The build is nitpicky (``-n``): every cross-reference must resolve. The docstrings also name
frictionride's internal functions and constants, which the API reference does not document;
such a reference is accepted, as plain code, when the name exists in the package (looked up
from the module the docstring belongs to, as Python would), and stays a warning when it does
not, so a docstring naming a function that was renamed or removed fails the build.
"""

import importlib
import importlib.util
import json
import re
from pathlib import Path

_SPECIAL = re.compile(r"([\\`*_\[\]<>|#{}$])")


def _escape(text: str) -> str:
    """Plain text as Markdown that renders it as it is."""
    return _SPECIAL.sub(r"\\\1", str(text))


def _value(value) -> str:
    from frictionride.parameters import _plain

    return _plain(value)


def parameters_markdown() -> str:
    from frictionride.parameters import keys_table

    lines = []
    for row in keys_table():
        lines += [
            f"`{row['key']}`",
            f": **unit** {_escape(row['unit'])} · **paper value** `{_value(row['paper_value'])}`",
            f": **allowed:** {_escape(row['allowed'])}",
            f": {_escape(row['doc'])}",
            "",
        ]
    return "\n".join(lines)


def _harness(root: Path):
    spec = importlib.util.spec_from_file_location(
        "_frictionride_bench", root / "benchmarks" / "run.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def benchmarks_markdown(root: Path) -> str:
    res = json.loads((root / "benchmarks" / "results.json").read_text())
    said = [
        f"- **date (UTC):** {res.get('date_utc') or 'not recorded in the file'}",
        f"- **CPU:** {res.get('cpu_model') or 'not recorded in the file'}",
        f"- **vector width:** {res.get('vector_isa') or 'not recorded in the file'}",
        f"- **machine:** {res.get('machine', 'not recorded')}",
        "",
    ]
    return "\n".join(said) + "\n" + _harness(root).markdown(res) + "\n"


def _write(app, config):
    root = Path(config.frictionride_root)
    out = Path(app.confdir) / "_generated"
    out.mkdir(exist_ok=True)
    for name, text in (
        ("parameters.md", parameters_markdown()),
        ("benchmarks.md", benchmarks_markdown(root)),
    ):
        path = out / name
        if not path.exists() or path.read_text() != text:
            path.write_text(text)


def _exists(dotted: str) -> bool:
    """Whether ``dotted`` names a module, or an attribute reached from one by getattr."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def _internal_name(target: str, module: str | None) -> str | None:
    """The frictionride name a docstring's reference ``target`` means, or None."""
    scopes = []
    if module:
        parts = module.split(".")
        scopes = [".".join(parts[:i]) for i in range(len(parts), 0, -1)]
    for scope in [*scopes, "frictionride", ""]:
        name = f"{scope}.{target}" if scope else target
        if name.split(".")[0] == "frictionride" and _exists(name):
            return name
    # a docstring written in one module and documented under another name (the functions
    # that ``frictionride._callable`` puts on the package) names its own module's objects
    import sys

    for module_name in sorted(sys.modules):
        if module_name.startswith("frictionride.") and _exists(f"{module_name}.{target}"):
            return f"{module_name}.{target}"
    return None


def _missing_reference(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "").lstrip("~.")
    if _internal_name(target, node.get("py:module")) is not None:
        return contnode  # an existing internal name: shown as code, not linked
    return None


def setup(app):
    app.add_config_value("frictionride_root", "", "env")
    app.connect("config-inited", _write)
    app.connect("missing-reference", _missing_reference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
