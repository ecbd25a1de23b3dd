"""``run.dt_s = auto``: the step the rule chooses, and the accuracy it gives on cases the rule
was not derived from (each against the same runs at an eighth of that step)."""

import math

import numpy as np
import pytest

import frictionride as fr
from frictionride import track
from frictionride.parameters import (
    MAX_ACCURACY,
    auto_dt_s,
    dt_limits_s,
    resolve,
    wheel_track_frequency_rad_s,
)
from frictionride.spec import SpecError


def test_the_wheel_track_frequency_uses_the_beams_static_stiffness(paper):
    """The beam's point stiffness in the rule against the track's own Green's function at
    standstill: Int g dt is the static deflection under a unit force (m/N)."""
    p = paper.to_dict()
    g = track.compute_green_function(
        p["track.bending_stiffness_nm2"],
        p["track.mass_per_length_kg_per_m"],
        p["track.foundation_stiffness_n_per_m2"],
        p["track.foundation_damping_ns_per_m2"],
        0.0,
        2e-5,
        cache=False,
    )
    k_track = 1.0 / g.integral_m_per_n
    kh = p["vehicle.contact_stiffness_n_per_m"]
    want = math.sqrt(1.0 / (1.0 / kh + 1.0 / k_track) / p["vehicle.wheel_mass_kg"])
    assert wheel_track_frequency_rad_s(p) == pytest.approx(want, rel=1e-6)
    rigid = resolve("paper", {"track.model": "rigid"}).to_dict()
    assert wheel_track_frequency_rad_s(rigid) == pytest.approx(
        math.sqrt(kh / p["vehicle.wheel_mass_kg"]), rel=1e-12
    )


@pytest.mark.parametrize("accuracy", [1e-5, 1e-4, 1e-3, 1e-2, MAX_ACCURACY])
def test_the_step_is_the_second_order_bound_within_the_limits(accuracy):
    p = resolve("paper", {"run.dt_s": "auto", "run.accuracy": accuracy})
    v = p.to_dict()
    omega = max(
        2 * math.pi * p.speed_ms / v["irregularity.wavelength_min_m"],
        wheel_track_frequency_rad_s(v),
    )
    bound = min(math.sqrt(12 * accuracy) / omega, *dt_limits_s(v))
    assert 0.9 * bound <= p.dt_s <= bound  # two significant digits, rounded down
    assert p.dt_s == float(f"{p.dt_s:.2g}")
    assert p.dt_s == auto_dt_s(v)


def test_the_paper_keeps_its_step_and_the_summary_says_how_it_was_chosen():
    paper = fr.simulate("paper", {"run.distance_m": 20.0}, series=False).summary
    assert paper["dt_s"] == 5e-5 and math.isnan(paper["dt_accuracy"])
    auto = fr.simulate("paper", {"run.distance_m": 20.0, "run.dt_s": "auto"}, series=False).summary
    assert auto["dt_accuracy"] == 1e-3
    assert auto["dt_s"] == resolve("paper", {"run.dt_s": "auto"}).dt_s
    assert auto["steps"] < paper["steps"] / 4


def test_a_short_wave_at_speed_sets_the_step():
    """Where V / wavelength_min is above the wheel-track resonance, it sets the step."""
    slow = resolve("paper", {"run.dt_s": "auto", "run.speed_kmh": 160.0})
    short = resolve(
        "paper", {"run.dt_s": "auto", "run.speed_kmh": 160.0, "irregularity.wavelength_min_m": 0.4}
    )
    omega = 2 * math.pi * short.speed_ms / 0.4
    assert omega > wheel_track_frequency_rad_s(short.to_dict())
    assert short.dt_s < slow.dt_s
    assert short.dt_s == pytest.approx(math.sqrt(12e-3) / omega, rel=0.1)


def test_a_stribeck_limit_caps_the_step_instead_of_refusing_it():
    over = {"vehicle.friction_law": "stribeck", "vehicle.stribeck_velocity_ms": 1e-4}
    _, stribeck = dt_limits_s(resolve("paper", {**over, "run.dt_s": 1e-6}).to_dict())
    p = resolve("paper", {**over, "run.dt_s": "auto"})
    assert p.dt_s <= stribeck < math.sqrt(12e-3) / wheel_track_frequency_rad_s(p.to_dict())


def test_a_vehicle_axis_that_changes_the_auto_step_is_refused():
    spec = {
        "name": "t",
        "preset": "paper",
        "set": {"run.dt_s": "auto", "run.distance_m": 20.0},
        "axes": {"vehicle.wheel_mass_kg": [650.0, 1300.0]},
    }
    with pytest.raises(SpecError, match="run.dt_s") as err:
        fr.sweep(spec)
    assert "share one time step" in str(err.value)
    # one that leaves it alone runs
    spec["axes"] = {"static_friction_kn": [1.0, 3.0]}
    assert len(fr.sweep(spec)) == 2


#: cases the rule was not derived from (its measurements were the paper vehicle on the paper
#: track at 40-250 km/h): another vehicle, a softer track, the other laws, a short wave
UNSEEN = {
    "empty wagon, 100 km/h": ("y25-empty", {"run.speed_kmh": 100.0}),
    "soft track, 140 km/h": (
        "paper",
        {
            "run.speed_kmh": 140.0,
            "track.foundation_stiffness_n_per_m2": 2.5e7,
            "track.foundation_damping_ns_per_m2": 3.3e4,
        },
    ),
    "Lenoir and Hertz, 200 km/h": (
        "paper",
        {"run.speed_kmh": 200.0, "vehicle.friction_law": "lenoir", "contact.law": "hertz"},
    ),
    "0.5 m waves, 120 km/h": (
        "paper",
        {"run.speed_kmh": 120.0, "irregularity.wavelength_min_m": 0.5},
    ),
}


@pytest.mark.parametrize("accuracy", [1e-3, 1e-4])
@pytest.mark.parametrize("case", sorted(UNSEEN))
def test_the_auto_step_meets_its_accuracy_on_unseen_cases(case, accuracy):
    """a_eff at the automatic step against the same runs (stick and slip, four friction
    levels, two profiles) at an eighth of it, whose own error is 64 times smaller."""
    preset, over = UNSEEN[case]
    fixed = {
        **over,
        "irregularity.rms_mm": 2.19,
        "run.distance_m": 150.0,
        "run.accuracy": accuracy,
        "run.lead_in_m": 30.0,
    }
    dt = resolve(preset, {**fixed, "run.dt_s": "auto"}).dt_s
    axes = {
        "static_friction_kn": [0.5, 1.5, 2.6, 5.0],
        "irregularity.seed": [0, 1],
        "run.dt_s": ["auto"],
    }
    spec = {"name": "auto", "preset": preset, "set": fixed, "axes": axes}
    auto = fr.sweep(spec)
    spec["axes"] = {**axes, "run.dt_s": [dt / 8]}
    fine = fr.sweep(spec)
    assert (auto["dt_s"] == dt).all() and (fine["dt_s"] == dt / 8).all()
    assert 0 < auto["stick_fraction"].mean() < 1  # stick and slip, not a locked case
    rel = np.abs(auto["a_eff_ms2"].to_numpy() / fine["a_eff_ms2"].to_numpy() - 1.0)
    assert rel.max() <= accuracy, (case, dt, rel)


def test_a_group_whose_lanes_would_get_different_auto_steps_is_refused_before_it_runs(tmp_path):
    """The first group's lanes agree here (the short waves at 200 km/h set the step for both
    wheel masses) but at 60 km/h the wheel-track resonance sets it, and differs: the plan
    refuses that group, naming it, before anything is written (rather than run it at its
    first lane's step)."""
    spec = {
        "name": "t",
        "preset": "paper",
        "set": {
            "run.dt_s": "auto",
            "run.distance_m": 5.0,
            "run.lead_in_m": 0.0,
            "irregularity.wavelength_min_m": 0.3,
        },
        "axes": {"run.speed_kmh": [200.0, 60.0], "vehicle.wheel_mass_kg": [650.0, 1300.0]},
    }
    fast = [
        resolve("paper", {**spec["set"], "run.speed_kmh": 200.0, "vehicle.wheel_mass_kg": m}).dt_s
        for m in spec["axes"]["vehicle.wheel_mass_kg"]
    ]
    slow = [
        resolve("paper", {**spec["set"], "run.speed_kmh": 60.0, "vehicle.wheel_mass_kg": m}).dt_s
        for m in spec["axes"]["vehicle.wheel_mass_kg"]
    ]
    assert fast[0] == fast[1] and slow[0] != slow[1]  # the case is what it says
    with pytest.raises(SpecError, match="share one time step") as err:
        fr.sweep(spec, out=tmp_path / "out", jobs=1)
    assert "60" in str(err.value) and not (tmp_path / "out").exists()
