"""`frictionride report`: the per-speed tables (optimum, bootstrap interval, band, flat and
edge flags), the robust window and its minimax fallback, on synthetic sweep folders with
hand-computed answers and on one small real sweep; the bootstrap against a naive one; the
HTML's structure, the JSON round trip and bad input.

At the end, `frictionride simulate --every N` (anti-alias decimation, spectra checked against
the full series) and `--lead-in-m`."""

import base64
import json
import math
from html.parser import HTMLParser

import numpy as np
import pandas as pd
import pytest
from scipy import signal

from frictionride import aggregate, report
from frictionride.cli import main
from frictionride.storage import read_metadata, write_table

AXES = ["speed_kmh", "static_friction_kn", "seed"]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------------------------------
# synthetic sweep folders, written as a sweep writes them


def runs_from_curves(curves, seed_factors=(1.0,), extra=None):
    """Runs of the curves ``{speed: (friction_kn, a_eff)}``, every seed's value the curve
    times its factor: the ensemble RMS is the curve times rms(factors), so every excess over
    the minimum is the curve's own. ``extra``: ``{column: factor}`` more measures, the same
    curve scaled."""
    rows = []
    for speed, (friction, values) in curves.items():
        for fs, a in zip(friction, values):
            for seed, factor in enumerate(seed_factors):
                row = {
                    "run_id": f"r{len(rows)}",
                    "group_id": f"g{speed:g}",
                    "speed_kmh": float(speed),
                    "static_friction_kn": float(fs),
                    "seed": seed,
                    "a_eff_ms2": a * factor,
                }
                for column, scale in (extra or {}).items():
                    row[column] = scale * a * factor
                rows.append(row)
    return pd.DataFrame(rows)


def write_sweep(directory, runs, axes=AXES, name="synthetic"):
    """``spec.toml`` with ``axes`` (their values from ``runs``) and one group file per
    ``group_id``, as a sweep writes them."""
    keys = {
        "speed_kmh": "run.speed_kmh",
        "seed": "irregularity.seed",
        "static_friction_kn": "static_friction_kn",
        "carbody_mass_kg": "vehicle.carbody_mass_kg",
    }
    lines = [f'name = "{name}"', 'preset = "paper"', "[axes]"]
    for axis in axes:
        values = sorted(runs[axis].unique().tolist())
        lines.append(f'"{keys[axis]}" = [{", ".join(str(v) for v in values)}]')
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "spec.toml").write_text("\n".join(lines) + "\n")
    for gid, group in runs.groupby("group_id"):
        write_table(
            group,
            directory / "runs" / f"group-{gid}.parquet",
            {"kind": "sweep_runs", "group_id": gid, "axes": axes},
            checksum=True,
        )
    return directory


def noisy_runs(seeds=6, speeds=(80.0, 120.0), rng_seed=7, friction=np.linspace(1.0, 4.0, 7)):
    """A parabola per seed with its own vertex and level, and noise: an interior minimum in
    every bootstrap replicate."""
    rng = np.random.default_rng(rng_seed)
    shift = rng.normal(0.0, 0.25, seeds)
    rows = []
    for speed in speeds:
        vertex = 2.3 + speed / 400.0
        for fs in friction:
            for s in range(seeds):
                a = (
                    0.4
                    + speed / 300.0
                    + 0.3 * (fs - vertex - shift[s]) ** 2
                    + rng.normal(0.0, 0.01)
                )
                rows.append(
                    {
                        "run_id": f"r{len(rows)}",
                        "group_id": f"g{speed:g}",
                        "speed_kmh": speed,
                        "static_friction_kn": float(fs),
                        "seed": s,
                        "a_eff_ms2": a,
                        "a_wb_rms_ms2": 0.7 * a + 0.02 * fs,
                        "sperling_wz": 2.0 + a - 0.03 * fs,
                    }
                )
    return pd.DataFrame(rows)


def rows_by_speed(doc, metric="a_eff_ms2"):
    return {row["speed_kmh"]: row for row in doc["measures"][metric]["rows"]}


def run_cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


# ---------------------------------------------------------------------------------------
# the tables: flat, edge, interior


FRICTION = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]


def test_flat_curve_is_flagged_flat_above_its_plateau(tmp_path, capsys):
    # from 4 kN on every value lies within 5 % of the minimum, which is among them (at 5 kN)
    flat = [2.0, 1.5, 1.2, 1.01, 1.0, 1.005]
    interior = [1.6, 1.1, 1.0, 1.2, 1.5, 1.9]
    d = write_sweep(
        tmp_path,
        runs_from_curves(
            {80: (FRICTION, flat), 120: (FRICTION, interior)}, seed_factors=(0.95, 1.0, 1.05)
        ),
    )
    doc = report.build_report(d)
    rows = rows_by_speed(doc)
    assert rows[80]["flat"] and rows[80]["flat_above_kn"] == 4.0
    assert not rows[80]["minimum_at_grid_edge"] and rows[80]["grid_edge"] is None
    assert (rows[80]["static_friction_band_lo_kn"], rows[80]["static_friction_band_hi_kn"]) == (
        4.0,
        6.0,
    )
    assert rows[80]["n_seeds_needed"] is None  # a plateau's optimum is noise: no estimate
    assert "flat: any friction above 4.00 kN" in rows[80]["note"]
    # the interior minimum: neither flag, the band around it
    assert not rows[120]["flat"] and not rows[120]["minimum_at_grid_edge"]
    assert (rows[120]["static_friction_band_lo_kn"], rows[120]["static_friction_band_hi_kn"]) == (
        3.0,
        3.0,
    )
    assert rows[120]["note"] == ""
    # the table printed says so
    code, out, _ = run_cli(capsys, "report", d)
    assert code == 0
    line_80 = next(line for line in out.splitlines() if line.startswith("| 80 "))
    assert "flat above 4.00 kN" in line_80 and "4.00–6.00" in line_80
    # 10 %: 1.1 (2 kN) joins the band at 120 km/h, 10 % on the dot
    doc10 = report.build_report(d, within_pct=10.0)
    assert rows_by_speed(doc10)[120]["static_friction_band_lo_kn"] == 2.0


def test_minimum_at_the_grid_edge_is_flagged_apart_from_flat(tmp_path):
    falling = [2.0, 1.8, 1.6, 1.4, 1.2, 1.0]  # still falling steeply at the top: edge
    rising = [1.0, 1.2, 1.4, 1.6, 1.8, 2.0]  # the minimum at the first friction: edge
    levelling = [2.0, 1.8, 1.6, 1.4, 1.04, 1.0]  # the neighbour within 5 %: flat, not edge
    d = write_sweep(
        tmp_path,
        runs_from_curves(
            {80: (FRICTION, falling), 100: (FRICTION, rising), 120: (FRICTION, levelling)},
            seed_factors=(0.9, 1.1),
        ),
    )
    rows = rows_by_speed(report.build_report(d))
    assert rows[80]["minimum_at_grid_edge"] and rows[80]["grid_edge"] == "high"
    assert not rows[80]["flat"] and rows[80]["flat_above_kn"] is None
    assert rows[80]["static_friction_opt_kn"] == 6.0
    assert (
        "at the high edge of the grid (6.00 kN): the optimum may lie above it" in rows[80]["note"]
    )
    assert rows[100]["minimum_at_grid_edge"] and rows[100]["grid_edge"] == "low"
    assert "low edge" in rows[100]["note"]
    assert rows[120]["flat"] and rows[120]["flat_above_kn"] == 5.0
    assert not rows[120]["minimum_at_grid_edge"]
    for speed in (80, 100, 120):
        assert rows[speed]["n_seeds_needed"] is None
    # aggregate's own flag (not refined) agrees on the edges
    opt = aggregate.optimum(aggregate.read_runs(d), AXES).set_index("speed_kmh")
    assert opt.loc[80.0, "at_grid_edge"] and opt.loc[100.0, "at_grid_edge"]


def test_classify_cases():
    fs = [1.0, 2.0, 3.0]
    assert report.classify(fs, [1.0, 1.0, 1.0], 5.0)["flat_above_kn"] == 1.0  # all flat
    one = report.classify([2.0], [1.0], 5.0)
    assert one["minimum_at_grid_edge"] and not one["flat"]
    nan = report.classify(fs, [np.nan, 1.0, 1.5], 5.0)  # the undefined point left out
    assert nan["grid_edge"] == "low" and nan["static_friction_band_lo_kn"] == 2.0
    assert report.classify(fs, [np.nan] * 3, 5.0)["static_friction_band_lo_kn"] is None


# ---------------------------------------------------------------------------------------
# the robust window and its minimax fallback


# excess over each speed's own minimum, %: 80 km/h [20, 0, 6, 20, 40], 120 km/h [50, 25, 8, 0, 10]
CURVES_NO_WINDOW = {
    80: ([1.0, 2.0, 3.0, 4.0, 5.0], [1.20, 1.00, 1.06, 1.20, 1.40]),
    120: ([1.0, 2.0, 3.0, 4.0, 5.0], [1.50, 1.25, 1.08, 1.00, 1.10]),
}


def test_no_common_window_gives_the_minimax_setting(tmp_path, capsys):
    d = write_sweep(tmp_path, runs_from_curves(CURVES_NO_WINDOW, seed_factors=(0.9, 1.0, 1.1)))
    doc = report.build_report(d)
    (window,) = doc["measures"]["a_eff_ms2"]["window"]
    # by hand: within 5 % only 2 kN at 80 km/h and only 4 kN at 120 km/h, no friction shared;
    # worst excess per friction max(20, 50), max(0, 25), max(6, 8), max(20, 0), max(40, 10)
    # = 50, 25, 8, 20, 40 %: the least is 8 % at 3 kN, at 120 km/h
    assert window["static_friction_window_lo_kn"] is None
    assert window["window_ranges_kn"] == []
    assert window["minimax_static_friction_kn"] == 3.0
    assert window["minimax_excess_pct"] == pytest.approx(8.0, rel=1e-9)
    assert window["minimax_worst_speed_kmh"] == 120
    assert window["speeds_kmh"] == [80, 120]
    assert "no common window within 5 %" in window["note"]
    code, out, _ = run_cli(capsys, "report", d)
    assert code == 0
    assert "least worst-case excess is 8.0 % at 3.00 kN (worst: at 120 km/h)" in out
    # 10 %: 3 kN is within at both speeds (6 and 8 %), and only 3 kN (2 kN: 25 % at 120)
    (window,) = report.build_report(d, within_pct=10.0)["measures"]["a_eff_ms2"]["window"]
    assert (window["static_friction_window_lo_kn"], window["static_friction_window_hi_kn"]) == (
        3.0,
        3.0,
    )
    assert window["minimax_static_friction_kn"] == 3.0
    # one speed alone: its own band, 2 kN at 80 km/h
    (window,) = report.build_report(d, speeds_kmh=(0.0, 100.0))["measures"]["a_eff_ms2"]["window"]
    assert window["speeds_kmh"] == [80]
    assert (window["static_friction_window_lo_kn"], window["minimax_excess_pct"]) == (2.0, 0.0)


def test_window_of_all_measures_together(tmp_path):
    """The second measure moves the 120 km/h curve's minimum; together the least worst
    excess is taken over both measures and both speeds."""
    runs = runs_from_curves(CURVES_NO_WINDOW, seed_factors=(1.0, 1.0))
    shifted = {80: [1.00, 1.02, 1.20, 1.40, 1.60], 120: [1.30, 1.10, 1.00, 1.04, 1.30]}
    runs["a_wb_rms_ms2"] = [
        shifted[v][int(f) - 1] for v, f in zip(runs.speed_kmh, runs.static_friction_kn)
    ]
    d = write_sweep(tmp_path, runs)
    doc = report.build_report(d)
    wb = doc["measures"]["a_wb_rms_ms2"]["window"][0]
    # Wb alone: 80 km/h within 5 % at 1, 2 kN; 120 km/h at 3, 4 kN: no common window;
    # worst 30, 10, 20, 40, 60 %: 2 kN, 10 % at 120 km/h
    assert wb["static_friction_window_lo_kn"] is None
    assert (wb["minimax_static_friction_kn"], wb["minimax_worst_speed_kmh"]) == (2.0, 120)
    assert wb["minimax_excess_pct"] == pytest.approx(10.0, rel=1e-9)
    # together, worst of a_eff (50, 25, 8, 20, 40) and Wb (30, 10, 20, 40, 60): 50, 25, 20,
    # 40, 60 %: 3 kN, 20 % from Wb at 80 km/h
    (both,) = doc["window_all_measures"]
    assert both["minimax_static_friction_kn"] == 3.0
    assert both["minimax_excess_pct"] == pytest.approx(20.0, rel=1e-9)
    assert (both["minimax_worst_measure"], both["minimax_worst_speed_kmh"]) == ("a_wb_rms_ms2", 80)
    assert doc["omitted_measures"] == {"sperling_wz": "not in the runs table"}


def test_robust_window_takes_the_widest_run():
    fs = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    excess = [[0.0, 9.0, 1.0, 2.0, 3.0, 9.0], [1.0, 1.0, 0.0, 4.0, 0.0, 0.0]]
    out = report.robust_window(fs, excess, 5.0, labels=["a", "b"])
    assert out["window_ranges_kn"] == [[1.0, 1.0], [3.0, 5.0]]
    assert (out["static_friction_window_lo_kn"], out["static_friction_window_hi_kn"]) == (3.0, 5.0)
    assert (out["minimax_static_friction_kn"], out["minimax_excess_pct"]) == (1.0, 1.0)
    assert out["minimax_worst"] == "b"


# ---------------------------------------------------------------------------------------
# the bootstrap


def naive_optimum(friction, curve):
    """The vertex of the parabola through the lowest point and its neighbours (polyfit), the
    grid point at an end or where they do not bend upward."""
    i = int(np.argmin(curve))
    if i in (0, len(curve) - 1):
        return friction[i]
    c2, c1, _ = np.polyfit(friction[i - 1 : i + 2], curve[i - 1 : i + 2], 2)
    return -c1 / (2.0 * c2) if c2 > 0 else friction[i]


def naive_bootstrap_ci(runs, speed, samples, generator_seed):
    """Seeds drawn with replacement (the draw documented by aggregate.bootstrap_indices),
    the ensemble RMS recomputed by hand at every friction, the optimum by polyfit, the 5th
    and 95th percentiles of the replicates."""
    one = runs[runs.speed_kmh == speed]
    value = {(f, s): a for f, s, a in zip(one.static_friction_kn, one.seed, one.a_eff_ms2)}
    seeds = sorted(one.seed.unique())
    friction = np.array(sorted(one.static_friction_kn.unique()))
    draws = np.random.default_rng(generator_seed).integers(
        0, len(seeds), size=(samples, len(seeds))
    )
    optima = []
    for draw in draws:
        curve = np.array(
            [math.sqrt(sum(value[(f, seeds[j])] ** 2 for j in draw) / len(draw)) for f in friction]
        )
        optima.append(naive_optimum(friction, curve))
    return np.percentile(optima, [5, 95])


def test_bootstrap_against_a_naive_one():
    runs = noisy_runs()
    opt = aggregate.optimum(runs, AXES, bootstrap_samples=300).set_index("speed_kmh")
    for speed in (80.0, 120.0):
        lo, hi = naive_bootstrap_ci(runs, speed, 300, 0)
        assert opt.loc[speed, "static_friction_opt_ci_lo_kn"] == pytest.approx(lo, rel=1e-9)
        assert opt.loc[speed, "static_friction_opt_ci_hi_kn"] == pytest.approx(hi, rel=1e-9)
        assert lo < opt.loc[speed, "static_friction_opt_kn"] < hi
    # the other measures carry their own intervals under their tags
    both = aggregate.optima(runs, AXES, bootstrap_samples=50)
    for tag in ("a_wb_rms", "sperling_wz"):
        assert (
            both[f"static_friction_opt_{tag}_ci_lo_kn"]
            < both[f"static_friction_opt_{tag}_ci_hi_kn"]
        ).all()


def test_bootstrap_is_reproducible_and_its_seed_matters(tmp_path):
    d = write_sweep(tmp_path, noisy_runs())
    first = rows_by_speed(report.build_report(d))
    again = rows_by_speed(report.build_report(d))
    other = rows_by_speed(report.build_report(d, bootstrap_seed=1))
    keys = ("static_friction_opt_ci_lo_kn", "static_friction_opt_ci_hi_kn")
    for speed in (80.0, 120.0):
        a, b, c = ([r[speed][k] for k in keys] for r in (first, again, other))
        assert a == b  # the same numbers, bit for bit
        assert a != c  # another draw
        assert c[0] <= a[1] and a[0] <= c[1]  # that overlaps
        assert first[speed]["static_friction_opt_kn"] == other[speed]["static_friction_opt_kn"]
    # optimum.parquet holds the same interval (the default generator seed)
    aggregate.write_aggregates(d, AXES)
    written = pd.read_parquet(d / "optimum.parquet").set_index("speed_kmh")
    for speed in (80.0, 120.0):
        assert written.loc[speed, "static_friction_opt_ci_lo_kn"] == first[speed][keys[0]]
        assert (
            written.loc[speed, "static_friction_opt_a_wb_rms_ci_hi_kn"]
            == rows_by_speed(report.build_report(d), "a_wb_rms_ms2")[speed][keys[1]]
        )
    meta = read_metadata(d / "optimum.parquet")
    assert meta["average"] == "ensemble" and meta["bootstrap"]["generator_seed"] == 0


def test_seeds_needed_for_the_target_half_width(tmp_path):
    assert report.seeds_needed(8, 0.2) == 32  # 8 (0.2 / 0.1)^2
    assert report.seeds_needed(3, 0.1) == 3
    assert report.seeds_needed(4, 0.01) == 2  # at least two for an interval at all
    assert report.seeds_needed(1, 0.3) is None
    assert report.seeds_needed(5, float("nan")) is None
    d = write_sweep(tmp_path, noisy_runs())
    doc = report.build_report(d)
    for row in doc["measures"]["a_eff_ms2"]["rows"]:
        half = row["static_friction_opt_ci_half_width_kn"]
        assert half == pytest.approx(
            0.5 * (row["static_friction_opt_ci_hi_kn"] - row["static_friction_opt_ci_lo_kn"])
        )
        assert row["n_seeds_needed"] == max(2, math.ceil(6 * (half / 0.1) ** 2))
    text = report.markdown_text(doc)
    worst = max(r["n_seeds_needed"] for r in doc["measures"]["a_eff_ms2"]["rows"])
    assert f"Seeds for a 90 % half-width of 0.1 kN: {worst} " in text


def test_one_seed_has_no_interval_and_says_so(tmp_path):
    d = write_sweep(tmp_path, noisy_runs(seeds=1))
    doc = report.build_report(d)
    for row in doc["measures"]["a_eff_ms2"]["rows"]:
        assert row["static_friction_opt_ci_lo_kn"] is None
        assert row["static_friction_opt_ci_hi_kn"] is None
        assert row["n_seeds_needed"] is None
        assert "one seed: no confidence interval" in row["note"]
    json.loads(report.report_json(doc), parse_constant=_no_constant)  # null, not NaN


# ---------------------------------------------------------------------------------------
# the files: HTML structure, Markdown, JSON round trip


class _Structure(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.images, self.references, self.captions = [], [], [], []
        self._caption = None

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs.get("src", ""))
        for name in ("href", "src", "action", "data"):
            if name in attrs and not attrs[name].startswith("data:"):
                self.references.append((tag, name, attrs[name]))
        if tag == "caption":
            self._caption = ""

    def handle_data(self, data):
        if self._caption is not None:
            self._caption += data

    def handle_endtag(self, tag):
        if tag == "caption":
            self.captions.append(self._caption)
            self._caption = None


def _no_constant(name):
    raise ValueError(f"not strict JSON: {name}")


def test_html_is_self_contained_with_a_table_per_measure(tmp_path, capsys):
    d = write_sweep(tmp_path, noisy_runs(seeds=3))
    code, out, _ = run_cli(capsys, "report", d)
    assert code == 0
    page = (d / "report.html").read_text(encoding="utf-8")
    parsed = _Structure()
    parsed.feed(page)
    parsed.close()
    metrics = ["a_eff_ms2", "a_wb_rms_ms2", "sperling_wz"]
    for metric in metrics:
        assert f"{metric}: optimum, confidence interval, band and flags" in parsed.captions
        assert f"{metric}: robust window" in parsed.captions
    assert "all measures: robust window" in parsed.captions
    assert parsed.tags.count("table") == 2 * len(metrics) + 1
    assert len(parsed.images) == 2 * len(metrics)
    for src in parsed.images:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == PNG_SIGNATURE
    assert parsed.references == []  # nothing outside the page
    assert not {"link", "script", "iframe"} & set(parsed.tags)
    assert "http" not in page.replace("data:", "")
    # report.md is what was printed; nothing else, no temporary, was left
    assert (d / "report.md").read_text(encoding="utf-8") == out
    assert sorted(p.name for p in d.iterdir()) == ["report.html", "report.md", "runs", "spec.toml"]


def test_json_round_trip(tmp_path, capsys):
    d = write_sweep(tmp_path, runs_from_curves(CURVES_NO_WINDOW, seed_factors=(0.9, 1.0, 1.1)))
    code, out, err = run_cli(
        capsys, "report", d, "--json", "--within-pct", "7.5", "--speeds", "80:"
    )
    assert code == 0 and err == ""
    (line,) = out.strip().splitlines()  # one JSON object
    doc = json.loads(line, parse_constant=_no_constant)
    assert doc["written"] == [str(d / "report.md"), str(d / "report.html")]
    expected = report.build_report(d, within_pct=7.5, speeds_kmh=(80.0, math.inf))
    assert doc == json.loads(report.report_json(expected, [d / "report.md", d / "report.html"]))
    assert doc["within_pct"] == 7.5 and doc["speeds_kmh"] == [80.0, None]  # inf: no bound
    row = doc["measures"]["a_eff_ms2"]["rows"][0]
    for key in (
        "static_friction_opt_kn",
        "static_friction_opt_ci_lo_kn",
        "static_friction_opt_ci_hi_kn",
        "a_eff_min_ms2",
        "static_friction_band_lo_kn",
        "n_seeds_needed",
    ):
        assert key in row
    assert set(row["curve"]) == {"static_friction_kn", "a_eff_ens_rms_ms2", "excess_pct"}
    assert row["curve"]["excess_pct"] == pytest.approx([20.0, 0.0, 6.0, 20.0, 40.0])


# ---------------------------------------------------------------------------------------
# bad input: exit 2, one line naming the flag, nothing written


def _no_friction_sweep(directory):
    runs = noisy_runs(seeds=2)
    runs = runs[runs.static_friction_kn == 2.5]
    return write_sweep(directory, runs, axes=["speed_kmh", "seed"])


BAD = {
    "not a sweep folder": (None, [], "DIR", "is not a sweep folder"),
    "no friction axis": (_no_friction_sweep, [], "DIR", "has no static_friction_kn axis"),
    "within 0": ("sweep", ["--within-pct", "0"], "--within-pct", "above 0"),
    "within negative": ("sweep", ["--within-pct", "-5"], "--within-pct", "'-5'"),
    "within text": ("sweep", ["--within-pct", "five"], "--within-pct", "'five'"),
    "within nan": ("sweep", ["--within-pct", "nan"], "--within-pct", "at most 100"),
    "within 150": ("sweep", ["--within-pct", "150"], "--within-pct", "at most 100"),
    "speeds reversed": ("sweep", ["--speeds", "120:80"], "--speeds", "LO <= HI"),
    "speeds text": ("sweep", ["--speeds", "fast"], "--speeds", "LO:HI"),
    "speeds outside": ("sweep", ["--speeds", "200:300"], "--speeds", "80, 120 km/h"),
}


@pytest.mark.parametrize("make, args, key, detail", BAD.values(), ids=BAD.keys())
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, make, args, key, detail):
    d = tmp_path / "d"
    if make is None:
        d.mkdir()
    elif make == "sweep":
        write_sweep(d, noisy_runs(seeds=2))
    else:
        make(d)
    before = sorted(p.name for p in d.iterdir())
    code, out, err = run_cli(capsys, "report", d, *args)
    assert code == 2 and out == ""
    (line,) = err.strip().splitlines()
    assert line.startswith(f"frictionride: error: {key} = ")
    assert detail in line
    assert sorted(p.name for p in d.iterdir()) == before


def test_speeds_without_a_speed_axis(tmp_path):
    runs = noisy_runs(seeds=2, speeds=(80.0,)).drop(columns="speed_kmh")
    d = write_sweep(tmp_path, runs, axes=["static_friction_kn", "seed"])
    doc = report.build_report(d)  # one curve: its window is its band
    (row,) = doc["measures"]["a_eff_ms2"]["rows"]
    (window,) = doc["measures"]["a_eff_ms2"]["window"]
    assert window["speeds_kmh"] is None
    assert window["static_friction_window_lo_kn"] == row["static_friction_band_lo_kn"]
    with pytest.raises(report.ParameterError, match="--speeds.*needs a speed_kmh axis"):
        report.build_report(d, speeds_kmh=(0.0, 100.0))


# ---------------------------------------------------------------------------------------
# one small real sweep


SMALL_SPEC = """\
name = "report_small"
preset = "paper"

[set]
"run.distance_m" = 10.0
"run.lead_in_m" = 0.0

[axes]
"run.speed_kmh" = [80, 120]
static_friction_kn = [1.0, 2.0, 3.0, 4.0, 5.0]
"irregularity.seed" = { start = 0, count = 3 }
"""


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    base = tmp_path_factory.mktemp("small")
    (base / "small.toml").write_text(SMALL_SPEC)
    d = base / "sweep"
    assert main(["sweep", str(base / "small.toml"), "--out", str(d), "--jobs", "1", "--quiet"]) == 0
    return d


def test_report_of_a_real_sweep(small_sweep, capsys):
    code, out, _ = run_cli(capsys, "report", small_sweep)
    assert code == 0
    assert out.startswith("# Ride report: report_small\n")
    assert "## effective acceleration a_eff (`a_eff_ms2`)" in out
    assert (small_sweep / "report.md").read_text(encoding="utf-8") == out
    assert (small_sweep / "report.html").is_file()
    code, out, _ = run_cli(capsys, "report", small_sweep, "--json")
    doc = json.loads(out, parse_constant=_no_constant)
    # 10 m with no lead-in: no Wb (its filter's 3.9 s) and no Sperling (4 s)
    assert list(doc["measures"]) == ["a_eff_ms2"]
    assert set(doc["omitted_measures"]) == {"a_wb_rms_ms2", "sperling_wz"}
    assert doc["n_runs"] == 30 and doc["n_seeds"] == 3
    rows = rows_by_speed(doc)
    assert sorted(rows) == [80, 120]
    # the sweep's optimum.parquet holds the same optimum and interval
    written = pd.read_parquet(small_sweep / "optimum.parquet").set_index("speed_kmh")
    for speed, row in rows.items():
        for key in (
            "static_friction_opt_kn",
            "static_friction_opt_ci_lo_kn",
            "static_friction_opt_ci_hi_kn",
        ):
            value = written.loc[speed, key]
            assert (row[key] is None and np.isnan(value)) or row[key] == value
        assert 1.0 <= row["static_friction_opt_kn"] <= 5.0
    surface = pd.read_parquet(small_sweep / "surface.parquet")
    assert "a_eff_ens_rms_ms2" in surface and "a_eff_mean_ms2" in surface


# ---------------------------------------------------------------------------------------
# simulate --every N: anti-alias decimation; --lead-in-m

EVERY = 40
RUN = [
    "--speed-kmh",
    "120",
    "--static-friction-kn",
    "2.6",
    "--seed",
    "3",
    "--distance-m",
    "60",
    "--lead-in-m",
    "0",
]


@pytest.fixture(scope="module")
def full_and_decimated(tmp_path_factory):
    base = tmp_path_factory.mktemp("every")
    for name, every in (("full", 1), ("decimated", EVERY)):
        assert (
            main(["simulate", *RUN, "--out", str(base / f"{name}.parquet"), "--every", str(every)])
            == 0
        )
    return (
        pd.read_parquet(base / "full.parquet"),
        pd.read_parquet(base / "decimated.parquet"),
        read_metadata(base / "decimated.parquet"),
    )


def _psd(x, dt_s, segment_s=0.512):
    return signal.welch(x, fs=1.0 / dt_s, nperseg=int(round(segment_s / dt_s)))


@pytest.mark.parametrize("column", ["ac_ms2", "aw_ms2", "dq_n"])
def test_decimated_spectrum_matches_the_full_one_below_the_new_nyquist(full_and_decimated, column):
    full, decimated, _ = full_and_decimated
    dt = full["t_s"].iloc[1] - full["t_s"].iloc[0]
    f_full, p_full = _psd(full[column].to_numpy(), dt)
    f_dec, p_dec = _psd(decimated[column].to_numpy(), EVERY * dt)
    f_cut, p_cut = _psd(full[column].to_numpy()[::EVERY], EVERY * dt)
    nyquist = 0.5 / (EVERY * dt)
    band = (f_dec > 5.0) & (f_dec < 0.8 * nyquist)  # below the filter's transition band
    reference = np.interp(f_dec[band], f_full, p_full)
    np.testing.assert_allclose(p_dec[band], reference, rtol=0.02)
    # plain slicing folds what lies above the new Nyquist frequency into the band
    assert np.max(p_cut[band] / reference) > 1.3
    np.testing.assert_array_equal(f_cut, f_dec)


def test_decimation_picks_the_other_columns_and_keeps_dq_identity(full_and_decimated):
    full, decimated, meta = full_and_decimated
    assert len(decimated) == (len(full) - 1) // EVERY + 1
    filtered = ["ac_ms2", "aw_ms2", "dq_n"]
    assert meta["every"] == EVERY
    assert meta["decimation"]["filtered_columns"] == filtered
    picked = [c for c in full.columns if c not in filtered]
    assert meta["decimation"]["picked_columns"] == picked
    sliced = full.iloc[::EVERY].reset_index(drop=True)
    pd.testing.assert_frame_equal(decimated[picked], sliced[picked], check_exact=True)
    assert decimated["stick"].dtype == bool
    # dQ = -(Mc ac + Mw aw) holds in the full series; one linear filter keeps it
    mc, mw = (meta["parameters"][k] for k in ("vehicle.carbody_mass_kg", "vehicle.wheel_mass_kg"))
    for frame in (full, decimated):
        residual = frame["dq_n"] + mc * frame["ac_ms2"] + mw * frame["aw_ms2"]
        assert np.max(np.abs(residual)) < 1e-9 * np.max(np.abs(frame["dq_n"]))
    # the filtered columns are not the sliced ones (it did filter), but close at low frequency
    assert not np.array_equal(decimated["ac_ms2"], sliced["ac_ms2"])


def test_lead_in_flag(capsys):
    step_m = 120 / 3.6 * 5e-5
    short = ["--speed-kmh", "120", "--distance-m", "2"]
    code, out, _ = run_cli(capsys, "simulate", *short, "--lead-in-m", "3")
    assert code == 0
    assert json.loads(out)["lead_in_steps"] == math.ceil(3.0 / step_m - 1e-9)
    code, out, _ = run_cli(capsys, "simulate", *short, "--lead-in-m", "auto")
    auto = json.loads(out)["lead_in_steps"]
    code, out, _ = run_cli(capsys, "simulate", *short)
    assert code == 0 and json.loads(out)["lead_in_steps"] == auto > 0
    code, out, err = run_cli(capsys, "simulate", *short, "--lead-in-m", "-1")
    assert code == 2 and out == ""
    assert err.startswith("frictionride: error: run.lead_in_m = ")
    code, _, err = run_cli(
        capsys, "simulate", *short, "--lead-in-m", "1", "--set", "run.lead_in_m=2"
    )
    assert code == 2 and "given twice" in err
