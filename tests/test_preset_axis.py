"""The preset axis of a sweep spec: a lane axis over named presets, each run resolved with its
own preset, a ``preset`` column in every runs table, and the refusals (an unknown name, two
presets that would not share a track)."""

import subprocess
import sys
import tomllib
from types import MappingProxyType

import pytest

import frictionride
from frictionride import parameters, report as report_mod, spec as spec_mod, sweep
from frictionride.aggregate import optimum, surface
from frictionride.plotting import plot_sweep
from frictionride.spec import SpecError

HEAVY_MASS_KG = 12000.0
SOFT_FOUNDATION = 60e6
#: tiny runs: 30 m from the start, a coarse step
TINY = {
    "run.distance_m": 30.0,
    "run.lead_in_m": 0.0,
    "run.dt_s": 2e-4,
    "irregularity.wavelength_min_m": 3.0,
}
SPEEDS = [80, 120]
FRICTIONS = [1.0, 3.0]


@pytest.fixture
def presets(monkeypatch):
    """``PRESETS`` with two presets registered for the test: ``heavy`` differs from
    ``paper`` in a vehicle key only, ``soft`` in a track key only."""
    paper = parameters.PRESETS["paper"]
    extra = {
        "heavy": MappingProxyType({**paper, "vehicle.carbody_mass_kg": HEAVY_MASS_KG}),
        "soft": MappingProxyType({**paper, "track.foundation_stiffness_n_per_m2": SOFT_FOUNDATION}),
    }
    monkeypatch.setattr(parameters, "PRESETS", MappingProxyType({**parameters.PRESETS, **extra}))
    return parameters.PRESETS


def _doc(presets=("paper", "heavy"), **axes):
    return {
        "name": "presets",
        "set": dict(TINY),
        "axes": {
            "preset": list(presets),
            "run.speed_kmh": SPEEDS,
            "static_friction_kn": FRICTIONS,
            **axes,
        },
    }


def test_each_preset_runs_as_simulate_runs_it(presets, tmp_path):
    s = spec_mod.parse(_doc())
    assert s.preset == "paper" and s.axes["preset"] == ["paper", "heavy"]
    assert s.axis_columns == ["preset", "speed_kmh", "static_friction_kn"]
    tasks = sweep.plan(s)
    # a lane axis: one group per speed, each with both presets' vehicles
    assert len(tasks) == 2 and [t.n_runs for t in tasks] == [4, 4]
    assert [tasks[0].axis_values(i)["preset"] for i in range(4)] == ["paper"] * 2 + ["heavy"] * 2
    assert tasks[0].lane_parameters()[2]["vehicle.carbody_mass_kg"] == HEAVY_MASS_KG

    d = tmp_path / "sweep"
    runs = sweep.sweep(s, out=d, jobs=1)
    assert len(runs) == 8 and runs["run_id"].is_unique
    assert runs["preset"].tolist() == ["heavy"] * 4 + ["paper"] * 4  # sorted by the axes
    assert all(isinstance(v, str) for v in runs["preset"])
    assert runs.groupby("preset")["carbody_mass_kg"].unique().to_dict() == {
        "heavy": [HEAVY_MASS_KG],
        "paper": [presets["paper"]["vehicle.carbody_mass_kg"]],
    }
    # the two presets' runs at one speed share a group (only vehicle keys differ)
    assert runs.groupby("speed_kmh")["group_id"].nunique().tolist() == [1, 1]
    assert runs["group_id"].nunique() == 2
    for row in runs.itertuples():
        one = frictionride.simulate(
            row.preset,
            {**TINY, "run.speed_kmh": row.speed_kmh, "static_friction_kn": row.static_friction_kn},
            series=False,
        ).summary
        assert row.a_eff_ms2 == pytest.approx(one["a_eff_ms2"], rel=1e-12, abs=0.0)
        assert row.carbody_mass_kg == presets[row.preset]["vehicle.carbody_mass_kg"]
    # the heavier car body rides differently: the preset reached the kernel
    by = runs.set_index(["preset", "speed_kmh", "static_friction_kn"])["a_eff_ms2"]
    assert by.loc[("heavy", 120, 1.0)] != by.loc[("paper", 120, 1.0)]

    # the aggregates group by the string axis like any other
    surf = surface(runs, s.axis_columns)
    assert len(surf) == 8 and set(surf["preset"]) == {"paper", "heavy"}
    opt = optimum(runs, s.axis_columns)
    assert sorted(zip(opt["preset"], opt["speed_kmh"])) == [
        ("heavy", 80),
        ("heavy", 120),
        ("paper", 80),
        ("paper", 120),
    ]
    for preset in ("paper", "heavy"):
        for speed in SPEEDS:
            rows = runs[(runs.preset == preset) & (runs.speed_kmh == speed)]
            best = rows.loc[rows["a_eff_ms2"].idxmin(), "static_friction_kn"]
            got = opt[(opt.preset == preset) & (opt.speed_kmh == speed)]
            assert got["static_friction_opt_kn"].item() == best  # two points: the lower one
    # and so do the report and the figures
    doc = report_mod.build_report(d, bootstrap_samples=10)
    assert doc["group_axes"] == ["preset", "speed_kmh"]
    rows = doc["measures"]["a_eff_ms2"]["rows"]
    assert sorted((r["preset"], r["speed_kmh"]) for r in rows) == sorted(
        zip(opt["preset"], opt["speed_kmh"])
    )
    assert {w["preset"] for w in doc["measures"]["a_eff_ms2"]["window"]} == {"paper", "heavy"}
    text = report_mod.markdown_text(doc)
    assert "| preset " in text and "| heavy " in text
    report_mod.html_text(doc, figures={})
    assert [p.name for p in plot_sweep(d)] == ["presets_a_eff.png", "presets_stick_fraction.png"]


def test_every_runs_table_has_the_preset_column(presets):
    runs = sweep.sweep(
        {
            "preset": "heavy",
            "set": dict(TINY, **{"run.speed_kmh": 80}),
            "axes": {"static_friction_kn": FRICTIONS},
        },
        jobs=1,
    )
    assert runs["preset"].tolist() == ["heavy", "heavy"]
    assert (runs["carbody_mass_kg"] == HEAVY_MASS_KG).all()


def test_run_ids_differ_between_presets_and_group_ids_agree(presets):
    point = {**TINY, "static_friction_kn": 2.0}
    paper = sweep.resolve_point("paper", point)
    heavy = sweep.resolve_point("paper", {**point, "preset": "heavy"})
    assert heavy["vehicle.carbody_mass_kg"] == HEAVY_MASS_KG
    assert sweep.run_id(paper) != sweep.run_id(heavy)
    assert sweep.group_id(paper) == sweep.group_id(heavy)
    soft = sweep.resolve_point("soft", point)  # the spec's preset where the point has none
    assert sweep.group_id(soft) != sweep.group_id(paper)


def test_presets_differing_in_a_track_key_are_refused(presets, tmp_path):
    s = spec_mod.parse(_doc(("paper", "heavy", "soft")))
    out = tmp_path / "out"
    with pytest.raises(SpecError) as info:
        sweep.run_sweep(s, out, progress=False)
    assert info.value.key == "axes.preset"
    message = str(info.value)
    assert "track.foundation_stiffness_n_per_m2" in message
    assert "70000000.0 in 'paper'" in message and "60000000.0 in 'soft'" in message
    assert not out.exists()
    # set in [set], or swept on a group axis, the key no longer differs
    fixed = _doc(("heavy", "soft"))
    fixed["set"]["track.foundation_stiffness_n_per_m2"] = 65e6
    assert len(sweep.plan(spec_mod.parse(fixed))) == 2
    swept = _doc(("heavy", "soft"), **{"track.foundation_stiffness_n_per_m2": [65e6, 75e6]})
    assert [t.n_runs for t in sweep.plan(spec_mod.parse(swept))] == [4] * 4


def test_presets_that_resolve_alike_are_refused(presets):
    doc = _doc(("paper", "heavy"))
    doc["set"]["vehicle.carbody_mass_kg"] = 5000.0  # the one difference, overridden
    with pytest.raises(SpecError, match="gives the same runs"):
        sweep.plan(spec_mod.parse(doc))


@pytest.mark.parametrize(
    "axis, value",
    [
        (["paper", "y25-nowhere"], "'y25-nowhere'"),
        (["paper", 3], "3"),
        (["paper", "paper"], "'paper'"),
        ("paper", "'paper'"),
        ([], "[]"),
    ],
)
def test_bad_preset_axes_are_refused(presets, axis, value):
    with pytest.raises(SpecError) as info:
        spec_mod.parse({"axes": {"preset": axis, "static_friction_kn": [1.0]}})
    assert info.value.key == "axes.preset"
    assert str(info.value).startswith(f"axes.preset = {value}:")
    if axis == ["paper", "y25-nowhere"]:
        assert str(info.value).endswith("must be one of " + ", ".join(presets))
        assert "heavy" in str(info.value)  # the names registered at call time


def test_a_top_level_preset_must_be_on_the_axis(presets):
    with pytest.raises(SpecError) as info:
        spec_mod.parse({"preset": "soft", "axes": {"preset": ["paper", "heavy"]}})
    assert info.value.key == "preset" and "axes.preset" in str(info.value)
    s = spec_mod.parse({"preset": "heavy", "axes": {"preset": ["paper", "heavy"]}})
    assert s.preset == "heavy"


def test_an_unknown_preset_on_the_command_line_exits_2(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text('[axes]\npreset = ["paper", "y25-nowhere"]\nstatic_friction_kn = [1.0]\n')
    out = tmp_path / "out"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "frictionride.cli",
            "sweep",
            str(path),
            "--out",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2, res.stderr
    assert "axes.preset = 'y25-nowhere': must be one of" in res.stderr
    assert "paper" in res.stderr and "Traceback" not in res.stderr
    assert not out.exists()


def test_the_preset_axis_round_trips(presets):
    s = spec_mod.parse(
        {
            "name": "rt",
            "set": dict(TINY),
            "axes": {
                "run.speed_kmh": SPEEDS,
                "preset": ["heavy", "paper"],
                "static_friction_kn": {"start": 0.5, "stop": 1.5, "step": 0.5},
            },
        }
    )
    assert s.preset == "heavy"  # the axis's first where no top-level preset is given
    text = s.to_toml()
    assert 'preset = "heavy"' in text and '"preset" = ["heavy", "paper"]' in text
    again = spec_mod.parse(tomllib.loads(text), source="rt.toml")
    assert again == s and again.to_toml() == text
    assert list(again.axes) == ["run.speed_kmh", "preset", "static_friction_kn"]
    assert spec_mod.parse(s.to_dict()) == s
