"""Adaptive sweeps: the spec's [adaptive] table, the decision rules, the stopping rule on
synthetic curves whose optimum is known, uneven seeds in the aggregates, and a real
adaptive sweep killed and resumed."""

import json
import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

import synthetic_curves as sc
from frictionride import adaptive, aggregate, folder, report, spec as spec_mod, sweep
from frictionride.spec import SpecError

SMALL = """
name = "small_adaptive"
preset = "paper"

[set]
"run.distance_m" = 25.0
"run.lead_in_m" = 0.0

[axes]
"run.speed_kmh" = [80]
static_friction_kn = { start = 0.5, stop = 4.0, step = 0.5 }
"irregularity.seed" = { start = 0, count = 4 }

[adaptive]
target_ci_kn = 0.3
budget_runs = 600
"""


def _doc(**adaptive_table):
    return {
        "axes": {
            "run.speed_kmh": [80, 120],
            "static_friction_kn": {"start": 0.5, "stop": 5.0, "step": 0.5},
            "irregularity.seed": {"start": 0, "count": 4},
        },
        "adaptive": adaptive_table,
    }


# --------------------------------------------------------------------------------------
# the spec


def test_adaptive_table_and_rounds_round_trip():
    s = spec_mod.parse(_doc(target_ci_kn=0.2, budget_runs=900, measure="sperling_wz"))
    assert s.adaptive.target_ci_kn == 0.2 and s.adaptive.budget_runs == 900
    assert s.adaptive.step_kn == pytest.approx(0.5)  # 2.5 x the target by default
    block = spec_mod.Block((("run.speed_kmh", 80),), (1.25, 1.375), (4, 5, 6), "refine")
    with_rounds = replace(s, rounds=(spec_mod.Round(1, (block,)),))
    again = spec_mod.parse(__import__("tomllib").loads(with_rounds.to_toml()))
    assert again == with_rounds
    assert again.without_rounds().to_toml() == s.to_toml()


@pytest.mark.parametrize(
    "table, key",
    [
        ({}, "adaptive.target_ci_kn"),
        ({"target_ci_kn": -0.1}, "adaptive.target_ci_kn"),
        ({"target_ci_kn": 0.1, "measure": "a_max_ms2"}, "adaptive.measure"),
        ({"target_ci_kn": 0.1, "confidence": 1.0}, "adaptive.confidence"),
        ({"target_ci_kn": 0.1, "budget_runs": 2.5}, "adaptive.budget_runs"),
        ({"target_ci_kn": 0.1, "max_rounds": 0}, "adaptive.max_rounds"),
        ({"target_ci_kn": 0.1, "rounds": 3}, "adaptive.rounds"),
    ],
)
def test_adaptive_table_refusals_name_the_key(table, key):
    with pytest.raises(SpecError) as info:
        spec_mod.parse(_doc(**table))
    assert info.value.key == key


def test_adaptive_sweep_refuses_grids_it_cannot_adapt():
    doc = _doc(target_ci_kn=0.1)
    doc["axes"]["irregularity.seed"] = [0]
    with pytest.raises(SpecError, match="at least 2 seeds"):
        spec_mod.parse(doc)
    doc = _doc(target_ci_kn=0.1)
    doc["axes"]["static_friction_kn"] = [1.0, 2.0]
    with pytest.raises(SpecError, match="at least 3 levels"):
        spec_mod.parse(doc)
    doc = _doc(target_ci_kn=0.1)
    doc["axes"]["vehicle.carbody_mass_kg"] = [3000.0, 6000.0]
    with pytest.raises(SpecError, match="one vehicle"):
        spec_mod.parse(doc)


# --------------------------------------------------------------------------------------
# uneven seeds in the aggregates


def _uneven_runs():
    """A point whose levels 1-3 kN hold 12 seeds and the others 4: a_eff from a smooth
    curve times each seed's own smooth factor, but for the 4 seeds' value at 4.5 kN, below
    every other (an ensemble over those 4 alone, taken as if it were the others' kind)."""
    rng = np.random.default_rng(7)
    rows = []
    for seed in range(12):
        u, v = rng.normal(size=2)
        levels = np.arange(0.5, 5.01, 0.5) if seed < 4 else np.arange(1.0, 3.01, 0.5)
        for f in levels:
            a = (0.2 + 0.03 * (f - 2.2) ** 2) * (1.0 + 0.1 * u + 0.02 * v * (f - 2.0))
            rows.append((80.0, float(f), seed, 0.1 if f == 4.5 else a))
    return pd.DataFrame(rows, columns=["speed_kmh", "static_friction_kn", "seed", "a_eff_ms2"])


def test_optimum_of_uneven_seeds_is_that_of_the_levels_with_the_most():
    runs = _uneven_runs()
    axes = ["speed_kmh", "static_friction_kn", "seed"]
    block = runs[runs.static_friction_kn.between(1.0, 3.0)]
    whole = aggregate.optimum(runs, axes)
    alone = aggregate.optimum(block.reset_index(drop=True), axes)
    pd.testing.assert_frame_equal(whole, alone)
    assert int(whole.n_seeds.iloc[0]) == 12
    assert 2.0 < whole.static_friction_opt_kn.iloc[0] < 2.5
    # every level's ensemble over its own seeds, and their count, in the surface
    surf = aggregate.surface(runs, axes).set_index("static_friction_kn")
    assert surf.loc[0.5, "n_seeds"] == 4 and surf.loc[2.0, "n_seeds"] == 12
    mine = np.sqrt((runs[runs.static_friction_kn == 0.5].a_eff_ms2 ** 2).mean())
    assert surf.loc[0.5, "a_eff_ens_rms_ms2"] == pytest.approx(mine, rel=1e-15)
    # the figure says the counts differ
    from frictionride import plotting

    fig = plotting.fig12_figure(aggregate.surface(runs, axes), whole, axes)
    assert "4 to 12 seeds a level" in fig.axes[0].get_title()


# --------------------------------------------------------------------------------------
# the decision rules, on curves whose answer is known


def _evaluator(curve, sweep_spec):
    return sc.curve_evaluator(curve, sweep_spec)


def _bowl(v, f, seed, x0=3.3):
    """A smooth bowl about x0 kN whose seeds differ by a level and a tilt."""
    u, w = np.random.default_rng([seed, 5]).normal(size=2)
    return (0.2 + 0.02 * (f - x0) ** 2) * (1.0 + 0.1 * u) * np.exp(0.02 * w * (f - x0))


def test_a_monotone_curve_stops_at_the_range_edge():
    s = sc.spec(0.1, speeds=(80.0,))
    outcome = adaptive.run_rounds(s, _evaluator(lambda v, f, k: _bowl(v, f, k, x0=-2.0), s))
    assert [st.state for st in outcome.statuses] == ["at range edge"]
    assert outcome.statuses[0].optimum_kn == 0.25


def test_a_flat_curve_stops_as_too_flat():
    """A plateau: a bowl 1 % deep over the whole range under each seed's 1 % noise at every
    level. Its interval shrinks too slowly with seeds, and the point stops once the seeds
    it would take pass max_seeds."""
    s = sc.spec(0.1, speeds=(80.0,))

    def plateau(v, f, k):
        rng = np.random.default_rng([k, 9])
        bowl = 1.0 + 0.0005 * (f - 5.0) ** 2
        return 0.3 * bowl * (1.0 + 0.1 * rng.normal()) * (1.0 + 0.01 * rng.normal(size=f.size))

    outcome = adaptive.run_rounds(s, _evaluator(plateau, s))
    (status,) = outcome.statuses
    assert status.state.startswith("too flat"), status.state
    assert status.n_seeds >= adaptive.MIN_SEEDS and status.n_seeds <= s.adaptive.max_seeds


def test_the_curve_is_resolved_to_the_step_and_seeds_added_near_the_optimum():
    s = sc.spec(0.1, speeds=(80.0,), step_kn=1.0, max_step_kn=0.25)
    evaluate = _evaluator(_bowl, s)
    outcome = adaptive.run_rounds(s, evaluate)
    (status,) = outcome.statuses
    assert status.state == "met"
    assert status.spacing_kn <= 0.25
    assert status.n_seeds >= adaptive.MIN_SEEDS
    assert status.half_width_kn <= adaptive.STOP_SHARE * 0.1
    runs = evaluate(None).drop_duplicates(["static_friction_kn", "seed"])
    counts = runs.groupby("static_friction_kn").seed.nunique()
    block = counts[counts == counts.max()].index
    # the seeds went to a window about the optimum, not to the whole range
    assert block.min() > 1.5 and block.max() < 5.5 and len(block) < 15
    assert status.ci_lo_kn < 3.3 < status.ci_hi_kn
    assert outcome.runs < adaptive.uniform_runs(s, status) / 3


def test_widening_takes_levels_run_before_first():
    """A block whose optimum sits at its lower end widens with the levels below it that
    hold fewer seeds (their missing seeds only), not with new levels."""
    s = sc.spec(0.1, speeds=(80.0,), step_kn=0.5)
    rows = []
    for k in range(40):
        levels = np.arange(0.5, 5.01, 0.5) if k < 4 else np.arange(2.5, 4.01, 0.5)
        for f, a in zip(levels, _bowl(80.0, levels, k, x0=2.55)):
            rows.append((80.0, float(f), k, float(a)))
    runs = pd.DataFrame(rows, columns=["speed_kmh", "static_friction_kn", "seed", "a_eff_ms2"])
    new, (status,) = adaptive.next_round(s, runs, 1)
    assert status.state == "widen"
    (block,) = new.blocks
    assert block.action == "widen"
    assert block.friction_kn == (1.5, 2.0)
    assert block.seeds == tuple(range(4, 40))


def test_the_budget_is_never_passed():
    s = sc.spec(0.05, speeds=(80.0, 120.0), budget=700)
    model = sc.SyntheticCurves(3)
    outcome = adaptive.run_rounds(s, sc.evaluator(model, s))
    assert outcome.reason.startswith("budget")
    assert outcome.runs <= 700


def test_a_folder_recording_other_rounds_is_refused():
    s = sc.spec(0.1, speeds=(80.0,))
    other = spec_mod.Round(1, (spec_mod.Block((("run.speed_kmh", 80.0),), (9.5,), (50,), "seeds"),))
    with pytest.raises(adaptive.AdaptiveError, match="another round"):
        adaptive.run_rounds(replace(s, rounds=(other,)), sc.evaluator(sc.SyntheticCurves(0), s))


def test_stopping_rule_covers_the_true_optimum_on_calibrated_curves():
    """Independent sets of tracks from the real runs' calibration: each adaptive sweep
    stops only where its interval is narrow enough and resolved, and the intervals cover
    the known optimum about as often as they say. (A coverage study of 400 sweeps is in
    docs/guide/adaptive.md; with the stop taken at the first look under the target, or at
    4 seeds, this one drops to about 60 %.)"""
    table = sc.study(12, 0.15, first_rep=1000)
    met = table[table.state == "met"]
    assert len(met) == len(table)
    assert (met.n_seeds >= adaptive.MIN_SEEDS).all()
    assert (met.half_width_kn <= adaptive.STOP_SHARE * 0.15 + 1e-12).all()
    assert table.covered.mean() >= 0.75
    assert (table.runs < table.uniform_runs).all()


# --------------------------------------------------------------------------------------
# a real adaptive sweep


def _spec_file(tmp_path, text=SMALL):
    path = tmp_path / "small.toml"
    path.write_text(text)
    return path


def test_killed_adaptive_sweep_resumes_to_the_same_bits(tmp_path, monkeypatch):
    path = _spec_file(tmp_path)
    whole = tmp_path / "whole"
    report_whole = sweep.run_sweep(spec_mod.load(path), whole, jobs=2, progress=False)
    assert report_whole.adaptive["stopped"] == "every point met the target or stopped"
    assert report_whole.adaptive["rounds"] >= 2

    killed = tmp_path / "killed"
    written = []
    real_write = folder.write_group

    def write_then_die(*args, **kw):
        if len(written) == 12:  # in the middle of a later round
            raise KeyboardInterrupt
        written.append(args[2])
        return real_write(*args, **kw)

    monkeypatch.setattr(folder, "write_group", write_then_die)
    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(spec_mod.load(path), killed, jobs=1, progress=False)
    monkeypatch.setattr(folder, "write_group", real_write)
    recorded = spec_mod.load(killed / "spec.toml").rounds
    assert 1 <= len(recorded) < report_whole.adaptive["rounds"] + 1
    resumed = sweep.run_sweep(spec_mod.load(path), killed, jobs=2, progress=False)
    assert resumed.groups_skipped == 12
    assert (killed / "spec.toml").read_text() == (whole / "spec.toml").read_text()
    cols = ["speed_kmh", "static_friction_kn", "seed"]
    a = sweep.read_runs(whole).sort_values(cols).reset_index(drop=True)
    b = sweep.read_runs(killed).sort_values(cols).reset_index(drop=True)
    pd.testing.assert_frame_equal(
        a.drop(columns="elapsed_s", errors="ignore"), b.drop(columns="elapsed_s", errors="ignore")
    )
    for name in (aggregate.OPTIMUM_FILE, aggregate.SURFACE_FILE):
        pd.testing.assert_frame_equal(pd.read_parquet(whole / name), pd.read_parquet(killed / name))
    assert resumed.adaptive == report_whole.adaptive

    # the same from memory, on one worker
    table = sweep.sweep(spec_mod.load(path), jobs=1)
    assert table.attrs["adaptive"] == report_whole.adaptive
    assert len(table) == len(a)

    # the report says how it got there
    doc = report.build_report(whole)
    part = doc["adaptive"]
    assert [r["round"] for r in part["rounds"]] == list(range(report_whole.adaptive["rounds"] + 1))
    assert part["stopped"] == report_whole.adaptive["stopped"]
    assert part["runs_total"] == len(a)
    (point,) = part["points"]
    assert point["state"] == "met" and point["half_width_kn"] <= 0.3
    assert point["uniform_grid_runs"] >= point["n_seeds"] * 8
    assert "## Adaptive sweep" in report.markdown_text(doc)


def test_cli_target_and_budget(tmp_path, capsys):
    from frictionride import cli

    plain = SMALL.split("[adaptive]")[0]
    path = _spec_file(tmp_path, plain)
    out = tmp_path / "out"
    flags = ["sweep", str(path), "--out", str(out), "--quiet", "--target-ci-kn", "0.3"]
    assert cli.main([*flags, "--budget-runs", "100"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["adaptive"]["stopped"].startswith("budget")
    assert result["runs_total"] <= 100
    assert "[adaptive]" in (out / "spec.toml").read_text()
    # a larger budget resumes the same folder and goes on
    assert cli.main([*flags, "--budget-runs", "150"]) == 0
    more = json.loads(capsys.readouterr().out)
    assert result["runs_total"] < more["runs_total"] <= 150
    for bad_flags, named in (
        (["--target-ci-kn", "-1"], "--target-ci-kn"),
        (["--target-ci-kn", "x"], "--target-ci-kn"),
        (["--budget-runs", "50"], "--budget-runs"),
        (["--target-ci-kn", "0.3", "--budget-runs", "0"], "--budget-runs"),
    ):
        bad = tmp_path / "bad"
        assert cli.main(["sweep", str(path), "--out", str(bad), "--quiet", *bad_flags]) == 2
        err = capsys.readouterr().err
        assert named in err and "Traceback" not in err, err
        assert not bad.exists()
    assert math.isfinite(result["elapsed_s"])


def test_the_example_is_adaptive():
    from pathlib import Path

    s = spec_mod.load(Path(__file__).parent.parent / "examples" / "fig12_adaptive.toml")
    assert s.adaptive.target_ci_kn == 0.1 and s.adaptive.measure == "a_eff_ms2"
    assert s.n_runs == 2 * 10 * 4 and s.rounds == ()
