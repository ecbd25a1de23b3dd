"""The parameter set through the Python API: the paper preset, the derived static friction
key, the validation of every kind of bad input, immutability, and string parsing."""

import math
import re

import numpy as np
import pytest

import frictionride
from frictionride import ParameterError, ProfileError, resolve, simulate
from frictionride.track import critical_speed_ms

#: A run long enough to exercise the whole chain and short enough to be cheap.
SHORT = {"run.distance_m": 5.0, "run.lead_in_m": 0.0}

PAPER_VALUES = {
    "vehicle.carbody_mass_kg": 9350.0,
    "vehicle.wheel_mass_kg": 650.0,
    "vehicle.suspension_stiffness_n_per_m": 2.5e6,
    "vehicle.suspension_damping_ns_per_m": 0.0,
    "vehicle.normal_force_n": 36699.0,
    "vehicle.mu_static": 0.18,
    "vehicle.mu_kinetic": 0.15,
    "vehicle.contact_stiffness_n_per_m": 1.68e9,
    "vehicle.static_load_n": None,  # derived: (Mc + Mw) g, the paper's "Qo 100 kN" rounded
    "vehicle.preload_n": 0.0,
    "track.bending_stiffness_nm2": 6.4e6,
    "track.mass_per_length_kg_per_m": 268.0,
    "track.foundation_stiffness_n_per_m2": 70e6,
    "track.foundation_damping_ns_per_m2": 54.821e3,
    "irregularity.level": "low",
    "irregularity.wavelength_min_m": 3.0,
    "irregularity.wavelength_max_m": 120.0,
    "irregularity.seed": 0,
    "run.speed_kmh": 60.0,
    "run.distance_m": 500.0,
    "run.lead_in_m": "auto",
    "run.dt_s": 5e-5,
}

PAPER_CRITICAL_KMH = 3.6 * critical_speed_ms(6.4e6, 268.0, 70e6)


def assert_names(exc: ParameterError, key: str, value, allowed: str) -> None:
    """The error names ``key``, shows ``value`` and says what is allowed."""
    msg = str(exc)
    assert exc.key == key
    assert msg.startswith(f"{key} = "), msg
    shown = msg[len(key) + 3 :]
    assert shown.startswith((repr(value), str(value))), msg
    assert allowed.lower() in msg.lower(), msg


def write_profile(path, x, r, columns=("x_m", "r_m")):
    import pandas as pd

    frame = pd.DataFrame({columns[0]: x, columns[1]: r})
    if str(path).endswith(".csv"):
        frame.to_csv(path, index=False)
    else:
        frame.to_parquet(path, index=False)
    return path


# ---------------------------------------------------------------------------------------
# the paper preset


def test_paper_preset_holds_the_seed_papers_values():
    p = resolve("paper")
    for key, expected in PAPER_VALUES.items():
        assert p[key] == expected, key
        assert type(p[key]) is type(expected), key
    assert p["vehicle.friction"] is True
    assert resolve() == p  # "paper" is the default
    assert dict(frictionride.PRESETS["paper"]).items() >= PAPER_VALUES.items()
    # the SI views
    assert p.speed_ms == pytest.approx(60 / 3.6, rel=1e-15)
    assert p.static_friction_n == pytest.approx(0.18 * 36699.0, rel=1e-15)
    assert p.kinetic_friction_n == pytest.approx(0.15 * 36699.0, rel=1e-15)
    assert p.static_load_n == pytest.approx(10000.0 * 9.81, rel=1e-15)
    # the auto lead-in: the Wb filter's 0.4 Hz high pass (poles at -w1/sqrt2 +- i w1/sqrt2)
    # decays to 1e-3 in ln(1000) sqrt2 / (2 pi 0.4 Hz) = 3.887 s, covered at 60 km/h
    settle_s = math.log(1000.0) * math.sqrt(2.0) / (2.0 * math.pi * 0.4)
    assert p.lead_in_m == pytest.approx(60 / 3.6 * settle_s, rel=1e-12)
    assert p.total_length_m == pytest.approx(500.0 + 60 / 3.6 * settle_s, rel=1e-12)
    # the paper track's critical speed, about 1430 km/h
    assert PAPER_CRITICAL_KMH == pytest.approx(1430.77, abs=0.01)


def test_unknown_preset_is_an_error():
    with pytest.raises(ParameterError) as info:
        resolve("papr")
    assert_names(info.value, "preset", "papr", "must be one of paper")


# ---------------------------------------------------------------------------------------
# static_friction_kn


@pytest.mark.parametrize("fs_kn", [0.0, 2.6, 4.0, 12.5])
def test_static_friction_kn_sets_the_normal_force_with_mu_fixed(fs_kn):
    p = resolve("paper", {"static_friction_kn": fs_kn})
    assert p["vehicle.mu_static"] == 0.18
    assert p["vehicle.mu_kinetic"] == 0.15
    assert p["vehicle.normal_force_n"] == pytest.approx(fs_kn * 1e3 / 0.18, rel=1e-14)
    assert p.static_friction_n == pytest.approx(fs_kn * 1e3, rel=1e-14, abs=1e-12)
    assert p.kinetic_friction_n == pytest.approx(fs_kn * 1e3 * 0.15 / 0.18, rel=1e-14, abs=1e-12)
    assert "static_friction_kn" not in p  # derived, not stored


def test_static_friction_kn_keeps_other_mu_values_fixed_too():
    p = resolve(
        "paper", {"static_friction_kn": 3.0, "vehicle.mu_static": 0.3, "vehicle.mu_kinetic": 0.1}
    )
    assert p.static_friction_n == pytest.approx(3000.0, rel=1e-14)
    assert p.kinetic_friction_n == pytest.approx(1000.0, rel=1e-14)
    assert p["vehicle.normal_force_n"] == pytest.approx(10000.0, rel=1e-14)


def test_static_friction_kn_reaches_the_run_summary():
    run = simulate("paper", {**SHORT, "static_friction_kn": 2.6}, series=False)
    # the summary may round to 12 significant digits
    assert run.summary["static_friction_kn"] == pytest.approx(2.6, rel=1e-11)
    assert run.summary["kinetic_friction_kn"] == pytest.approx(2.6 * 0.15 / 0.18, rel=1e-11)
    assert run.series is None


def test_static_friction_kn_with_the_normal_force_is_an_error():
    with pytest.raises(ParameterError) as info:
        resolve("paper", {"static_friction_kn": 5.0, "vehicle.normal_force_n": 1000.0})
    assert_names(info.value, "static_friction_kn", 5.0, "vehicle.normal_force_n")


def test_static_friction_kn_needs_a_positive_static_coefficient():
    with pytest.raises(ParameterError) as info:
        resolve(
            "paper",
            {"static_friction_kn": 5.0, "vehicle.mu_static": 0.0, "vehicle.mu_kinetic": 0.0},
        )
    assert_names(info.value, "static_friction_kn", 5.0, "mu_static > 0")


# ---------------------------------------------------------------------------------------
# bad input: (overrides, key named, value shown, what is allowed)

BAD = {
    "typo suggests": ({"run.sped_kmh": 80}, "run.sped_kmh", 80, "did you mean run.speed_kmh"),
    "typo suggests derived": (
        {"static_friction_k": 2},
        "static_friction_k",
        2,
        "did you mean static_friction_kn",
    ),
    "unknown lists keys": ({"xyzzy": 1}, "xyzzy", 1, "known keys are vehicle.carbody_mass_kg"),
    "non-numeric str": (
        {"vehicle.carbody_mass_kg": "heavy"},
        "vehicle.carbody_mass_kg",
        "heavy",
        "must be a number",
    ),
    "non-numeric None": (
        {"vehicle.wheel_mass_kg": None},
        "vehicle.wheel_mass_kg",
        None,
        "must be a number",
    ),
    "non-numeric list": ({"run.dt_s": [1e-5]}, "run.dt_s", [1e-5], "must be a number"),
    "boolean number": ({"run.speed_kmh": True}, "run.speed_kmh", True, "not a boolean"),
    "nan": (
        {"vehicle.carbody_mass_kg": float("nan")},
        "vehicle.carbody_mass_kg",
        float("nan"),
        "finite",
    ),
    "nan string": (
        {"track.foundation_stiffness_n_per_m2": "nan"},
        "track.foundation_stiffness_n_per_m2",
        "nan",
        "finite",
    ),
    "inf": (
        {"track.bending_stiffness_nm2": float("inf")},
        "track.bending_stiffness_nm2",
        float("inf"),
        "finite",
    ),
    "-inf string": ({"run.distance_m": "-inf"}, "run.distance_m", "-inf", "finite"),
    "zero carbody mass": (
        {"vehicle.carbody_mass_kg": 0.0},
        "vehicle.carbody_mass_kg",
        0.0,
        "must be > 0",
    ),
    "negative wheel mass": (
        {"vehicle.wheel_mass_kg": -650.0},
        "vehicle.wheel_mass_kg",
        -650.0,
        "must be > 0",
    ),
    "zero beam mass": (
        {"track.mass_per_length_kg_per_m": 0},
        "track.mass_per_length_kg_per_m",
        0,
        "must be > 0",
    ),
    "zero suspension stiffness": (
        {"vehicle.suspension_stiffness_n_per_m": 0},
        "vehicle.suspension_stiffness_n_per_m",
        0,
        "must be > 0",
    ),
    "negative contact stiffness": (
        {"vehicle.contact_stiffness_n_per_m": -1.0},
        "vehicle.contact_stiffness_n_per_m",
        -1.0,
        "must be > 0",
    ),
    "zero EI": (
        {"track.bending_stiffness_nm2": 0.0},
        "track.bending_stiffness_nm2",
        0.0,
        "must be > 0",
    ),
    "negative foundation": (
        {"track.foundation_stiffness_n_per_m2": -70e6},
        "track.foundation_stiffness_n_per_m2",
        -70e6,
        "must be > 0",
    ),
    "zero dt": ({"run.dt_s": 0.0}, "run.dt_s", 0.0, "must be > 0"),
    "negative dt": ({"run.dt_s": -5e-5}, "run.dt_s", -5e-5, "must be > 0"),
    "zero distance": ({"run.distance_m": 0}, "run.distance_m", 0, "must be > 0"),
    "negative distance": ({"run.distance_m": "-5"}, "run.distance_m", "-5", "must be > 0"),
    "negative suspension damping": (
        {"vehicle.suspension_damping_ns_per_m": -1.0},
        "vehicle.suspension_damping_ns_per_m",
        -1.0,
        "must be >= 0",
    ),
    "negative foundation damping": (
        {"track.foundation_damping_ns_per_m2": -54.821e3},
        "track.foundation_damping_ns_per_m2",
        -54.821e3,
        "must be >= 0",
    ),
    "negative lead-in": ({"run.lead_in_m": -1.0}, "run.lead_in_m", -1.0, "must be >= 0"),
    "negative normal force": (
        {"vehicle.normal_force_n": -1.0},
        "vehicle.normal_force_n",
        -1.0,
        "must be >= 0",
    ),
    "negative static friction kn": (
        {"static_friction_kn": -2.0},
        "static_friction_kn",
        -2.0,
        "must be >= 0",
    ),
    "mu_kinetic above mu_static": (
        {"vehicle.mu_kinetic": 0.2},
        "vehicle.mu_kinetic",
        0.2,
        "must be <= vehicle.mu_static = 0.18",
    ),
    "mu_static below mu_kinetic": (
        {"vehicle.mu_static": 0.1},
        "vehicle.mu_kinetic",
        0.15,
        "must be <= vehicle.mu_static = 0.1",
    ),
    "negative mu_static": (
        {"vehicle.mu_static": -0.18},
        "vehicle.mu_static",
        -0.18,
        "must be >= 0",
    ),
    "negative mu_kinetic": (
        {"vehicle.mu_kinetic": -0.15},
        "vehicle.mu_kinetic",
        -0.15,
        "must be >= 0",
    ),
    "zero speed": ({"run.speed_kmh": 0.0}, "run.speed_kmh", 0.0, "must be > 0"),
    "negative speed": ({"run.speed_kmh": -60.0}, "run.speed_kmh", -60.0, "must be > 0"),
    "speed above critical": (
        {"run.speed_kmh": 1500.0},
        "run.speed_kmh",
        1500.0,
        "critical speed (4 k EI / m^2)^(1/4) on a beam track, here 1430.77 km/h",
    ),
    "critical speed of a softer track": (
        {"run.speed_kmh": 1000.0, "track.foundation_stiffness_n_per_m2": 10e6},
        "run.speed_kmh",
        1000.0,
        "here 879.62 km/h",
    ),
    "dt too large": (
        {"run.dt_s": 1e-3},
        "run.dt_s",
        1e-3,
        "must be <= 1 / sqrt((kH + ko) / Mw) for the explicit step to be stable, "
        "here 0.000621554 s",
    ),
    "dt too large for a stiffer contact": (
        {"run.dt_s": 5e-5, "vehicle.contact_stiffness_n_per_m": 1e12},
        "run.dt_s",
        5e-5,
        "stable",
    ),
    "wavelengths equal": (
        {"irregularity.wavelength_min_m": 120.0},
        "irregularity.wavelength_min_m",
        120.0,
        "must be < irregularity.wavelength_max_m = 120.0",
    ),
    "wavelengths reversed": (
        {"irregularity.wavelength_min_m": 50.0, "irregularity.wavelength_max_m": 10.0},
        "irregularity.wavelength_min_m",
        50.0,
        "must be < irregularity.wavelength_max_m = 10.0",
    ),
    "bad level": (
        {"irregularity.level": "medium"},
        "irregularity.level",
        "medium",
        "must be one of low | high",
    ),
    "bad quadrature": (
        {"run.convolution_quadrature": "simpson"},
        "run.convolution_quadrature",
        "simpson",
        "must be one of trapezoid | sqrt",
    ),
    "negative seed": ({"irregularity.seed": -1}, "irregularity.seed", -1, "integer >= 0"),
    "negative seed string": (
        {"irregularity.seed": "-3"},
        "irregularity.seed",
        "-3",
        "integer >= 0",
    ),
    "fractional seed": ({"irregularity.seed": 1.5}, "irregularity.seed", 1.5, "integer >= 0"),
    "fractional seed string": (
        {"irregularity.seed": "1.5"},
        "irregularity.seed",
        "1.5",
        "integer >= 0",
    ),
    "nan seed": (
        {"irregularity.seed": float("nan")},
        "irregularity.seed",
        float("nan"),
        "integer >= 0",
    ),
    "boolean seed": ({"irregularity.seed": True}, "irregularity.seed", True, "integer >= 0"),
    "bad boolean": (
        {"vehicle.friction": "maybe"},
        "vehicle.friction",
        "maybe",
        "must be true or false",
    ),
    "bad boolean number": ({"vehicle.friction": 2}, "vehicle.friction", 2, "must be true or false"),
    "non-positive rms": ({"irregularity.rms_mm": 0.0}, "irregularity.rms_mm", 0.0, "must be > 0"),
    "non-positive amplitude": (
        {"irregularity.amplitude_m_rad": -1e-7},
        "irregularity.amplitude_m_rad",
        -1e-7,
        "must be > 0",
    ),
    "green tolerance too large": (
        {"track.green_tolerance": 0.5},
        "track.green_tolerance",
        0.5,
        "must be in (0, 1e-2]",
    ),
}


@pytest.mark.parametrize("overrides, key, value, allowed", BAD.values(), ids=BAD.keys())
def test_bad_input_names_key_value_and_what_is_allowed(overrides, key, value, allowed):
    with pytest.raises(ParameterError) as info:
        resolve("paper", overrides)
    assert isinstance(info.value, ValueError)
    assert_names(info.value, key, value, allowed)


@pytest.mark.parametrize(
    "overrides, key, value, allowed",
    [
        BAD[k]
        for k in ("typo suggests", "nan", "speed above critical", "dt too large", "bad boolean")
    ],
    ids=["typo", "nan", "critical", "dt", "boolean"],
)
def test_simulate_rejects_bad_input_before_running(overrides, key, value, allowed):
    with pytest.raises(ParameterError) as info:
        simulate("paper", {**SHORT, **overrides})
    assert_names(info.value, key, value, allowed)


def test_parameter_error_is_a_value_error():
    assert issubclass(ParameterError, ValueError)
    assert issubclass(ProfileError, ParameterError)
    assert issubclass(ParameterError, frictionride.FrictionRideError)


def test_speed_at_the_critical_speed_is_an_error_and_just_below_is_not():
    v_cr = critical_speed_ms(6.4e6, 268.0, 70e6)
    at_kmh = v_cr * 3.6
    while at_kmh / 3.6 < v_cr:  # the smallest km/h that is not below the critical speed
        at_kmh = math.nextafter(at_kmh, math.inf)
    with pytest.raises(ParameterError) as info:
        resolve("paper", {"run.speed_kmh": at_kmh})
    assert_names(info.value, "run.speed_kmh", at_kmh, "critical speed")
    shown = float(re.search(r"critical speed .*, here ([0-9.]+) km/h", str(info.value)).group(1))
    assert shown == pytest.approx(1430.8, abs=0.05)
    assert resolve("paper", {"run.speed_kmh": 1430.0})["run.speed_kmh"] == 1430.0


def test_stability_limit_sits_at_one_over_the_wheels_contact_frequency():
    omega_max = math.sqrt((1.68e9 + 2.5e6) / 650.0)
    below = 0.999 / omega_max
    above = 1.001 / omega_max
    assert resolve("paper", {"run.dt_s": below})["run.dt_s"] == below
    with pytest.raises(ParameterError) as info:
        resolve("paper", {"run.dt_s": above})
    assert_names(info.value, "run.dt_s", above, "stable")


def test_numpy_scalars_are_accepted_like_python_numbers():
    p = resolve(
        "paper",
        {
            "irregularity.seed": np.int64(3),
            "run.speed_kmh": np.float64(80),
            "run.distance_m": np.float32(5.0),
        },
    )
    assert p["irregularity.seed"] == 3 and type(p["irregularity.seed"]) is int
    assert p == resolve(
        "paper", {"irregularity.seed": 3, "run.speed_kmh": 80.0, "run.distance_m": 5.0}
    )
    with pytest.raises(ParameterError):
        resolve("paper", {"irregularity.seed": np.int64(-1)})


# ---------------------------------------------------------------------------------------
# profile files, through simulate


@pytest.fixture
def good_x():
    return np.linspace(0.0, 10.0, 101)


def _profile_error(path):
    with pytest.raises(ProfileError) as info:
        simulate("paper", {**SHORT, "irregularity.profile_path": str(path)}, series=False)
    assert isinstance(info.value, ParameterError)
    return info.value


def test_a_good_profile_file_is_used(tmp_path, good_x):
    # a linear profile is reproduced exactly by the spline: rms and peak in closed form
    path = write_profile(tmp_path / "ramp.parquet", good_x, 1e-3 * good_x)
    run = simulate("paper", {**SHORT, "irregularity.profile_path": str(path)})
    assert run.summary["irregularity_rms_mm"] == pytest.approx(5.0 / math.sqrt(3.0), rel=1e-9)
    assert run.summary["irregularity_peak_mm"] == pytest.approx(5.0, rel=1e-9)
    np.testing.assert_allclose(run.series["r_m"], 1e-3 * run.series["x_m"], rtol=0, atol=1e-12)


def test_profile_missing_file(tmp_path):
    path = tmp_path / "nowhere.csv"
    assert_names(_profile_error(path), "irregularity.profile_path", str(path), "does not exist")


def test_profile_unsupported_extension(tmp_path, good_x):
    path = tmp_path / "profile.txt"
    path.write_text("x_m,r_m\n0,0\n")
    assert_names(
        _profile_error(path), "irregularity.profile_path", str(path), "use .csv, .parquet or .pq"
    )


def test_profile_missing_column(tmp_path, good_x):
    path = write_profile(tmp_path / "p.csv", good_x, 0 * good_x, columns=("x_m", "z_m"))
    exc = _profile_error(path)
    assert_names(exc, "irregularity.profile_path", str(path), "missing column")
    assert "r_m" in str(exc)


def test_profile_nan(tmp_path, good_x):
    r = 1e-3 * np.sin(good_x)
    r[17] = np.nan
    path = write_profile(tmp_path / "p.csv", good_x, r)
    exc = _profile_error(path)
    assert_names(exc, "irregularity.profile_path", str(path), "NaN")
    assert "row 17" in str(exc)


def test_profile_non_numeric(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("x_m,r_m\n0,0\n1,abc\n2,0\n3,0\n4,0\n5,0\n6,0\n")
    assert_names(_profile_error(path), "irregularity.profile_path", str(path), "not numeric")


def test_profile_x_not_increasing(tmp_path, good_x):
    x = good_x.copy()
    x[40] = x[39]
    path = write_profile(tmp_path / "p.parquet", x, 0 * x)
    assert_names(
        _profile_error(path),
        "irregularity.profile_path",
        str(path),
        "x_m is not strictly increasing: row 40",
    )


def test_profile_too_short_for_the_run(tmp_path):
    x = np.linspace(0.0, 4.0, 41)  # the run needs [0, 5 m + a step]
    path = write_profile(tmp_path / "p.csv", x, 1e-3 * x)
    assert_names(_profile_error(path), "irregularity.profile_path", str(path), "too short")


def test_profile_just_short_of_the_section_end(tmp_path):
    # a micrometre short of the 5 m run: beyond the 1e-9 rounding a written x may carry
    # (a profile covering exactly [0, 5 m] is used: tests/test_edges.py)
    x = np.linspace(0.0, 5.0 - 1e-6, 51)
    path = write_profile(tmp_path / "p.csv", x, 1e-3 * x)
    assert_names(_profile_error(path), "irregularity.profile_path", str(path), "too short")


def test_profile_starting_after_zero(tmp_path):
    x = np.linspace(0.5, 10.0, 96)
    path = write_profile(tmp_path / "p.csv", x, 1e-3 * x)
    assert_names(_profile_error(path), "irregularity.profile_path", str(path), "too short")


def test_profile_too_few_points(tmp_path):
    path = write_profile(tmp_path / "p.csv", [0.0, 5.0, 10.0], [0.0, 0.0, 0.0])
    assert_names(_profile_error(path), "irregularity.profile_path", str(path), "at least 4")


# ---------------------------------------------------------------------------------------
# immutability and replace()


def test_parameters_are_immutable():
    p = resolve("paper")
    with pytest.raises(AttributeError):
        p.speed_ms = 3.0
    with pytest.raises(AttributeError):
        p._values = {}
    with pytest.raises(TypeError):
        p["run.speed_kmh"] = 120.0
    with pytest.raises(TypeError):
        p._values["run.speed_kmh"] = 120.0
    d = p.to_dict()
    d["run.speed_kmh"] = 120.0  # a copy: changing it leaves p alone
    assert p["run.speed_kmh"] == 60.0
    assert hash(p) == hash(resolve("paper"))


def test_replace_returns_a_new_validated_set():
    p = resolve("paper")
    q = p.replace({"run.speed_kmh": 120, "irregularity.seed": "4"})
    assert q["run.speed_kmh"] == 120.0 and q["irregularity.seed"] == 4
    assert p["run.speed_kmh"] == 60.0 and p["irregularity.seed"] == 0
    assert q == resolve("paper", {"run.speed_kmh": 120, "irregularity.seed": 4})
    assert q != p
    assert p.replace({}) == p
    r = p.replace({"static_friction_kn": 3.0})
    assert r.static_friction_n == pytest.approx(3000.0, rel=1e-14)


@pytest.mark.parametrize(
    "overrides, key, value, allowed",
    [
        BAD["negative speed"],
        BAD["mu_kinetic above mu_static"],
        BAD["typo suggests"],
        BAD["dt too large"],
        BAD["wavelengths equal"],
    ],
    ids=["range", "consistency", "unknown", "stability", "wavelengths"],
)
def test_replace_revalidates(overrides, key, value, allowed):
    p = resolve("paper")
    with pytest.raises(ParameterError) as info:
        p.replace(overrides)
    assert_names(info.value, key, value, allowed)


def test_replace_revalidates_against_the_replaced_values():
    # each change alone is fine; the pair is inconsistent
    p = resolve("paper", {"vehicle.mu_kinetic": 0.1})
    with pytest.raises(ParameterError) as info:
        p.replace({"vehicle.mu_static": 0.05})
    assert_names(info.value, "vehicle.mu_kinetic", 0.1, "must be <= vehicle.mu_static = 0.05")


# ---------------------------------------------------------------------------------------
# strings (as from the command line) parse like numbers


def test_every_paper_value_as_a_string_gives_the_paper_set():
    p = resolve("paper")
    as_strings = {key: str(value) for key, value in p.items()}
    q = resolve("paper", as_strings)
    assert q == p
    for key in p:
        assert type(q[key]) is type(p[key]), key


def test_strings_parse_to_the_same_parameters_as_numbers():
    numbers = {
        "run.speed_kmh": 120,
        "run.distance_m": 5.0,
        "run.lead_in_m": 2.5,
        "run.dt_s": 2.5e-5,
        "irregularity.seed": 7,
        "irregularity.level": "high",
        "irregularity.rms_mm": 1.5,
        "irregularity.amplitude_m_rad": 2e-7,
        "irregularity.wavelength_min_m": 1.0,
        "vehicle.friction": False,
        "vehicle.suspension_damping_ns_per_m": 1e3,
        "vehicle.mu_kinetic": 0.12,
        "static_friction_kn": 2.6,
    }
    strings = {
        "run.speed_kmh": "120",
        "run.distance_m": " 5 ",
        "run.lead_in_m": "2.5",
        "run.dt_s": "2.5e-5",
        "irregularity.seed": " 7",
        "irregularity.level": "HIGH",
        "irregularity.rms_mm": "1.5",
        "irregularity.amplitude_m_rad": "2e-07",
        "irregularity.wavelength_min_m": "1",
        "vehicle.friction": "false",
        "vehicle.suspension_damping_ns_per_m": "1000",
        "vehicle.mu_kinetic": "0.12",
        "static_friction_kn": "2.6",
    }
    p, q = resolve("paper", numbers), resolve("paper", strings)
    assert p == q
    assert hash(p) == hash(q)
    assert q["irregularity.seed"] == 7 and q["vehicle.friction"] is False
    assert q["irregularity.level"] == "high"


@pytest.mark.parametrize(
    "text, expected",
    [
        ("true", True),
        ("1", True),
        ("yes", True),
        ("On", True),
        ("false", False),
        ("0", False),
        ("no", False),
        ("OFF", False),
    ],
)
def test_boolean_strings(text, expected):
    assert resolve("paper", {"vehicle.friction": text})["vehicle.friction"] is expected


@pytest.mark.parametrize("text", ["none", "None", "null", ""])
def test_optional_strings_mean_none(text):
    p = resolve(
        "paper",
        {
            "irregularity.rms_mm": text,
            "irregularity.amplitude_m_rad": text,
            "irregularity.profile_path": text,
        },
    )
    assert p["irregularity.rms_mm"] is None
    assert p["irregularity.amplitude_m_rad"] is None
    assert p["irregularity.profile_path"] is None


def test_a_run_from_strings_equals_the_run_from_numbers():
    a = simulate(
        "paper", {"run.distance_m": 5, "run.speed_kmh": 90, "irregularity.seed": 2}, series=False
    )
    b = simulate(
        "paper",
        {"run.distance_m": "5", "run.speed_kmh": "90", "irregularity.seed": "2"},
        series=False,
    )
    assert a.parameters == b.parameters
    drop = lambda s: {k: v for k, v in s.items() if k != "elapsed_s"}  # noqa: E731
    assert drop(a.summary) == drop(b.summary)
