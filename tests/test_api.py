"""The Python API: frictionride.sweep and frictionride.load_spec against the CLI's files."""

import pandas as pd
import pytest

import frictionride
from frictionride import cli, sweep
from frictionride.spec import SpecError, SweepSpec

DOC = {
    "name": "api",
    "set": {"run.distance_m": 8.0, "run.lead_in_m": 0.0},
    "axes": {
        "run.speed_kmh": [80, 120],
        "static_friction_kn": [1.5, 4.0],
        "irregularity.seed": [0, 1],
    },
}
TOML = """name = "api"
[set]
"run.distance_m" = 8.0
"run.lead_in_m" = 0.0
[axes]
"run.speed_kmh" = [80, 120]
static_friction_kn = [1.5, 4.0]
"irregularity.seed" = [0, 1]
"""


def test_load_spec_takes_a_path_a_document_or_a_spec(tmp_path):
    path = tmp_path / "api.toml"
    path.write_text(TOML)
    from_path = frictionride.load_spec(path)
    from_str = frictionride.load_spec(str(path))
    from_doc = frictionride.load_spec(DOC)
    assert isinstance(from_doc, SweepSpec)
    assert from_path.to_toml() == from_doc.to_toml() == from_str.to_toml()
    assert frictionride.load_spec(from_doc) is from_doc
    with pytest.raises(SpecError, match="spec"):
        frictionride.load_spec(42)
    with pytest.raises(SpecError, match="run.sped_kmh"):
        frictionride.load_spec({"axes": {"run.sped_kmh": [80]}})


def test_the_sweep_module_is_callable_and_still_a_module():
    assert callable(frictionride.sweep) and frictionride.sweep is sweep
    assert hasattr(frictionride.sweep, "plan")


def test_in_memory_sweep_equals_the_cli_folder(tmp_path, capsys):
    spec_path = tmp_path / "api.toml"
    spec_path.write_text(TOML)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec_path), "--out", str(out), "--jobs", "1", "--quiet"]) == 0
    capsys.readouterr()
    from_files = sweep.read_runs(out)
    in_memory = frictionride.sweep(DOC, jobs=1)
    pd.testing.assert_frame_equal(in_memory, from_files)
    assert not (tmp_path / "results").exists()
    # through a folder, the same table again, and the folder is the CLI's
    other = tmp_path / "other"
    through = frictionride.sweep(spec_path, out=other, jobs=1)
    pd.testing.assert_frame_equal(through, from_files)
    assert sorted(p.name for p in (other / "runs").iterdir()) == sorted(
        p.name for p in (out / "runs").iterdir()
    )
    assert len(in_memory) == 8 and in_memory["run_id"].is_unique


def test_in_memory_sweep_refuses_bad_input_before_work():
    with pytest.raises(SpecError, match="jobs"):
        frictionride.sweep(DOC, jobs=0)
    with pytest.raises(SpecError, match="max-runs"):
        frictionride.sweep(DOC, max_runs=3)


def _docs_block(marker):
    import re
    from pathlib import Path

    text = (Path(__file__).parent.parent / "docs" / "guide" / "reading-outputs.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    (block,) = [b for b in blocks if marker in b]
    return block


def test_the_docs_duckdb_query_runs_over_two_sweeps(tmp_path, monkeypatch, capsys):
    duckdb = pytest.importorskip("duckdb")
    monkeypatch.chdir(tmp_path)
    for name, speeds in (("fig12", [80, 120]), ("surface", [80, 100, 120])):
        doc = {**DOC, "name": name, "axes": {**DOC["axes"], "run.speed_kmh": speeds}}
        frictionride.sweep(doc, out=tmp_path / "results" / name, jobs=1)
    namespace = {}
    exec(_docs_block("import duckdb"), namespace)
    best = namespace["best"]
    assert duckdb is namespace["duckdb"]
    runs = pd.concat([sweep.read_runs(tmp_path / "results" / n) for n in ("fig12", "surface")])
    runs = runs[runs.speed_kmh.isin([80, 120])]
    expected = (
        runs.groupby(["speed_kmh", "static_friction_kn"])["a_eff_ms2"]
        .agg(["mean", "count"])
        .reset_index()
    )
    got = best.sort_values(["speed_kmh", "static_friction_kn"]).reset_index(drop=True)
    assert (got["n_runs"] == expected["count"]).all() and (got["n_runs"] == 4).all()
    assert got["a_eff_mean_ms2"].to_numpy() == pytest.approx(expected["mean"].to_numpy(), rel=1e-12)


def test_report_returns_the_tables_the_cli_prints(tmp_path, capsys):
    import json

    out = tmp_path / "out"
    frictionride.sweep(DOC, out=out, jobs=1)
    tables = frictionride.report(out)
    assert not (out / "report.md").exists()  # the API writes nothing
    assert cli.main(["report", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    for metric, measure in printed["measures"].items():
        frame = tables[metric]
        assert list(frame["speed_kmh"]) == [r["speed_kmh"] for r in measure["rows"]]
        assert frame["static_friction_opt_kn"].to_numpy() == pytest.approx(
            [r["static_friction_opt_kn"] for r in measure["rows"]], rel=1e-12
        )
        assert len(tables[f"window_{metric}"]) == len(measure["window"])
    assert callable(frictionride.report) and hasattr(frictionride.report, "build_report")
