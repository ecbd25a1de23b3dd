"""The pages generated at build time, so that they cannot drift from the code:

- ``_generated/parameters.md``: every parameter key, from :func:`frictionride.parameters.keys_table`,
  the rows ``frictionride keys`` prints;
- ``_generated/benchmarks.md``: ``benchmarks/results.json`` through the harness's own
  ``markdown()`` (the text of ``benchmarks/results.md``), under what the file says of its
  machine and date.

Both are written when the build starts and included by ``reference/parameters.md`` and
``performance.md``.
"""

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
            f": **unit** {_escape(row['unit'])} · **paper value** "
            f"`{_value(row['paper_value'])}`",
            f": **allowed:** {_escape(row['allowed'])}",
            f": {_escape(row['doc'])}",
            "",
        ]
    return "\n".join(lines)


def _harness(root: Path):
    spec = importlib.util.spec_from_file_location("_frictionride_bench", root / "benchmarks" / "run.py")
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


def setup(app):
    app.add_config_value("frictionride_root", "", "env")
    app.connect("config-inited", _write)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
