"""Vehicles with several wheels from the outside: their keys and presets, the flags that act
on every friction element, the refusals, the command line and sweeps over their geometry."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from frictionride import parameters, resolve, simulate, vehicle
from frictionride.errors import ParameterError
from frictionride.spec import SweepSpec, is_vehicle_key
from frictionride.sweep import plan, sweep

SHORT = {"run.distance_m": 8.0, "run.lead_in_m": 0.0}


@pytest.mark.parametrize("preset, wheels", [("paper", 1), ("bogie", 2), ("wagon", 4)])
def test_every_spring_carries_the_papers_load(preset, wheels):
    """The presets are one side of the paper's 80 t wagon: the static equilibrium of the
    assembled bodies (solved here, not read from the formula the parameters use) puts the
    paper's 9350 kg on every spring and 10 t on every wheel."""
    p = resolve(preset)
    v = vehicle.build(p)
    assert len(v.contacts) == wheels
    g = parameters.GRAVITY_MS2
    weight = np.zeros(v.n_coordinates)
    for body in v.bodies:
        weight += body.mass_kg * g * body.bounce
    b, pc = v.element_rows(), v.contact_rows()
    k = np.array([e.stiffness_n_per_m for e in v.elements])
    kh = np.array([c.stiffness_n_per_m for c in v.contacts])
    stiffness = (b.T * k) @ b + (pc.T * kh) @ pc
    q = np.linalg.solve(stiffness, weight)
    np.testing.assert_allclose(k * (b @ q), 9350.0 * g, rtol=1e-9)
    np.testing.assert_allclose(kh * (pc @ q), 10000.0 * g, rtol=1e-9)
    np.testing.assert_allclose([c.static_load_n for c in v.contacts], 10000.0 * g, rtol=1e-12)
    assert p.spring_static_force_n == pytest.approx(9350.0 * g, rel=1e-12)


def test_wagon_geometry_and_mass():
    """Wheels at +-s/2 +-L/2, front first; the mass matrix holds 40 t of bounce and the
    car body's and frames' pitch about the centre (parallel axes for the frames' mass)."""
    p = resolve("wagon", {"vehicle.wheelbase_m": 2.0, "vehicle.bogie_spacing_m": 10.0})
    v = vehicle.build(p)
    np.testing.assert_allclose(v.contact_positions_m, [6.0, 4.0, -4.0, -6.0])
    m = v.mass_matrix()
    bounce = np.zeros(v.n_coordinates)
    bounce[0] = 1.0
    bounce[4:] = 1.0  # everything moves down together
    assert bounce @ m @ bounce == pytest.approx(40000.0)
    pitch = np.zeros(v.n_coordinates)
    pitch[1] = 1.0  # the car body pitches: the frames ride along at +-5 m
    assert pitch @ m @ pitch == pytest.approx(4.8e5 + 2 * 800.0 * 5.0**2)
    v.check()


def test_static_friction_and_no_friction_act_on_every_element():
    p = resolve("wagon", {"static_friction_kn": 3.5})
    limits = {e.friction.static_n for e in vehicle.build(p).elements}
    assert limits == {3500.0}
    p = resolve("wagon", {"static_friction_kn": 3.5, "vehicle.friction_law": "lenoir"})
    assert [e.friction.static_n for e in vehicle.build(p).elements] == [pytest.approx(3500.0)] * 4
    p = resolve("bogie", {"vehicle.friction": False})
    assert all(e.friction is None for e in vehicle.build(p).elements)


def test_geometry_keys_split_groups_and_masses_stay_lanes():
    assert not is_vehicle_key("vehicle.wheelbase_m")
    assert not is_vehicle_key("vehicle.layout")
    assert is_vehicle_key("vehicle.carbody_pitch_inertia_kg_m2")
    spec = SweepSpec(
        "g", "bogie", SHORT, {"vehicle.wheelbase_m": [1.8, 2.0], "static_friction_kn": [1.0, 2.0]}
    )
    tasks = plan(spec)
    assert len(tasks) == 2 and all(t.n_runs == 2 for t in tasks)


@pytest.mark.parametrize(
    "overrides, key",
    [
        ({"vehicle.wheelbase_m": 9.0}, "vehicle.wheelbase_m"),
        ({"vehicle.layout": "tram"}, "vehicle.layout"),
        ({"vehicle.bogie_pitch_inertia_kg_m2": 0.0}, "vehicle.bogie_pitch_inertia_kg_m2"),
        ({"run.coupling_tolerance": 2.0}, "run.coupling_tolerance"),
    ],
)
def test_refusals_name_the_key(overrides, key):
    with pytest.raises(ParameterError) as err:
        resolve("wagon", overrides)
    assert err.value.key == key


def test_a_wagon_sweep_table_has_the_pivots_and_wheels(tmp_path):
    """A small wagon sweep through a folder: every run's row has the pivots' metrics and the
    wheels' forces, the aggregates hold the pivots' statistics, and the table reads back."""
    spec = SweepSpec(
        "w",
        "wagon",
        {**SHORT, "run.speed_kmh": 100.0},
        {"static_friction_kn": [1.0, 3.0], "irregularity.seed": [0, 1]},
    )
    runs = sweep(spec, out=tmp_path / "w")
    assert len(runs) == 4
    for column in (
        "a_eff_ms2",
        "a_eff_pivot_front_ms2",
        "sperling_wz_pivot_rear",
        "dq_max_n_4",
        "stick_fraction_3",
        "coupled_pairs",
        "switch_order",
    ):
        assert column in runs.columns, column
    assert (runs["a_eff_pivot_front_ms2"] > 0).all()
    surface = pd.read_parquet(tmp_path / "w" / "surface.parquet")
    assert "a_eff_pivot_front_ens_rms_ms2" in surface.columns
    # the car body's centre lies between its pivots: its RMS is below the larger
    assert (
        runs["a_eff_ms2"] < runs[["a_eff_pivot_front_ms2", "a_eff_pivot_rear_ms2"]].max(axis=1)
    ).all()


def test_simulate_wagon_from_the_command_line(tmp_path):
    out = tmp_path / "wagon.parquet"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "frictionride.cli",
            "simulate",
            "--preset",
            "wagon",
            "--distance-m",
            "6",
            "--speed-kmh",
            "100",
            "--set",
            "run.lead_in_m=0",
            "--no-friction",
            "--out",
            str(out),
            "--every",
            "4",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["stick_fraction"] == 0.0 and summary["layout"] == "wagon"
    series = pd.read_parquet(out)
    for column in (
        "carbody_pitch_rad",
        "ac_pivot_rear_ms2",
        "dq_n_4",
        "w_m_1",
        "friction_n_2",
        "stick_4",
        "r_m_3",
    ):
        assert column in series.columns, column
    assert (series["friction_n_1"] == 0.0).all()
    # the front wheel rides the profile the vehicle's length ahead of the rear one
    # (at the sweep's speed above: the cross Green's functions are computed once)
    run = simulate(
        "wagon", {"run.distance_m": 12.0, "run.lead_in_m": 0.0, "run.speed_kmh": 100.0}, series=True
    )
    s = run.series
    shift = round(10.8 / (run.parameters.speed_ms * run.parameters.dt_s))
    np.testing.assert_allclose(
        s["r_m_4"].to_numpy()[shift : shift + 50], s["r_m_1"].to_numpy()[:50], rtol=0, atol=1e-6
    )


def test_wagon_refused_on_the_command_line_says_the_key():
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "frictionride.cli",
            "simulate",
            "--preset",
            "wagon",
            "--set",
            "vehicle.bogie_spacing_m=1.0",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2
    assert "vehicle.wheelbase_m" in proc.stderr and "Traceback" not in proc.stderr
