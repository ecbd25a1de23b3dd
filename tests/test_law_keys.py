"""The friction and contact laws' keys, presets and flags: what resolve() derives from them,
what it refuses, and the command line (the laws' dynamics are tested in test_laws.py)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from frictionride.errors import ParameterError
from frictionride.parameters import GRAVITY_MS2, KEYS, PRESETS, resolve

CLI = [sys.executable, "-m", "frictionride.cli"]
SHORT = ["--distance-m", "5", "--set", "run.lead_in_m=0", "--set", "run.dt_s=2e-4"]


def test_y25_presets_hold_the_values_their_sources_give():
    laden, empty = resolve("y25-laden"), resolve("y25-empty")
    paper = resolve("paper")
    for p in (laden, empty):
        assert p["vehicle.friction_law"] == "lenoir"
        assert p["vehicle.lenoir_base_force_n"] == 0.0  # a pure Lenoir link
        assert p["vehicle.wheel_mass_kg"] == 650.0
        assert p["vehicle.mu_static"] == 0.18 and p["vehicle.mu_kinetic"] == 0.15
        # the constant-force damper is the paper's whatever the load
        assert p["vehicle.normal_force_n"] == 36699.0
    # laden: the paper's eighth; its damper a pure Lenoir link of the paper's friction
    for key in (
        "vehicle.carbody_mass_kg",
        "vehicle.suspension_stiffness_n_per_m",
        "vehicle.contact_stiffness_n_per_m",
    ):
        assert laden[key] == paper[key]
    assert laden.static_friction_n == pytest.approx(0.18 * 36699.0, rel=1e-12)
    # empty: tare 22.4 t over eight wheels, less the wheel
    assert empty["vehicle.carbody_mass_kg"] == pytest.approx(2800.0 - 650.0, rel=1e-15)
    assert empty["vehicle.suspension_stiffness_n_per_m"] == pytest.approx(
        2.5e6 * 1017.0 / 2280.0, rel=1e-12
    )
    q_ratio = (2150.0 + 650.0) / 10000.0
    assert empty["vehicle.contact_stiffness_n_per_m"] == pytest.approx(
        1.68e9 * q_ratio ** (1 / 3), rel=1e-12
    )
    # the same link: its friction follows the load
    assert empty["vehicle.lenoir_factor"] == laden["vehicle.lenoir_factor"]
    assert empty.static_friction_n / laden.static_friction_n == pytest.approx(
        2150 / 9350, rel=1e-12
    )

    # the Hertz constant C_H = Q0 / (1.5 Q0/kH)^1.5 is the same wheel and rail at both loads
    def c_h(p):
        q0 = p.static_load_n
        return q0 / (1.5 * q0 / p["vehicle.contact_stiffness_n_per_m"]) ** 1.5

    assert c_h(empty) == pytest.approx(c_h(laden), rel=1e-12)


def test_static_friction_sets_the_lenoir_link_and_keeps_its_meaning():
    p = resolve("paper", {"vehicle.friction_law": "lenoir", "static_friction_kn": 3.0})
    assert p.static_friction_n == pytest.approx(3000.0, rel=1e-12)
    assert p["vehicle.lenoir_factor"] == pytest.approx(
        3000.0 / (0.18 * 9350 * GRAVITY_MS2), rel=1e-12
    )
    assert p["vehicle.normal_force_n"] == PRESETS["paper"]["vehicle.normal_force_n"]
    # with a base force: kappa covers the rest
    p = resolve(
        "paper",
        {
            "vehicle.friction_law": "lenoir",
            "static_friction_kn": 3.0,
            "vehicle.lenoir_base_force_n": 5000.0,
        },
    )
    assert 0.18 * (5000.0 + p["vehicle.lenoir_factor"] * 9350 * GRAVITY_MS2) == pytest.approx(
        3000.0, rel=1e-12
    )
    # the constant law: the normal force, as before
    p = resolve("paper", {"static_friction_kn": 3.0})
    assert p["vehicle.normal_force_n"] == pytest.approx(3000.0 / 0.18, rel=1e-15)
    assert p.static_friction_n == pytest.approx(3000.0, rel=1e-12)


@pytest.mark.parametrize(
    "overrides, key, words",
    [
        (
            {
                "vehicle.friction_law": "lenoir",
                "static_friction_kn": 2.0,
                "vehicle.lenoir_factor": 0.3,
            },
            "static_friction_kn",
            "lenoir_factor",
        ),
        (
            {
                "vehicle.friction_law": "lenoir",
                "static_friction_kn": 0.5,
                "vehicle.lenoir_base_force_n": 5000.0,
            },
            "static_friction_kn",
            "0.9 kN",
        ),
        (
            {"vehicle.friction_law": "coulomb"},
            "vehicle.friction_law",
            "constant | lenoir | stribeck",
        ),
        ({"contact.law": "nonlinear"}, "contact.law", "linear | hertz"),
        ({"vehicle.stribeck_exponent": 0.5}, "vehicle.stribeck_exponent", "[1, 10]"),
        ({"vehicle.lenoir_factor": -0.1}, "vehicle.lenoir_factor", "[0, 10]"),
        (
            {"vehicle.friction_law": "stribeck", "vehicle.stribeck_velocity_ms": 1e-6},
            "run.dt_s",
            "stribeck_velocity_ms = 1e-06",
        ),
    ],
)
def test_law_keys_refuse_what_they_cannot_take(overrides, key, words):
    with pytest.raises(ParameterError) as info:
        resolve("paper", overrides)
    assert info.value.key == key
    assert words in str(info.value), str(info.value)


def test_stribeck_step_limit_is_the_resolution_of_the_falling_friction():
    """dt <= mu v_s / ((Fs - Fk) max|e'|): refused just above, accepted just below; max|e'|
    for delta = 2 is sqrt(2) e^(-1/2) (the maximum of 2x exp(-x^2), at x = 1/sqrt 2)."""
    mu = 9350.0 * 650.0 / 10000.0
    drop = (0.18 - 0.15) * 36699.0
    v_s = 1e-4
    limit = mu * v_s / (drop * math.sqrt(2.0) * math.exp(-0.5))
    base = {"vehicle.friction_law": "stribeck", "vehicle.stribeck_velocity_ms": v_s}
    resolve("paper", {**base, "run.dt_s": limit * (1 - 1e-9)})
    with pytest.raises(ParameterError) as info:
        resolve("paper", {**base, "run.dt_s": limit * (1 + 1e-9)})
    assert info.value.key == "run.dt_s"
    # the limit is the Stribeck law's alone: the constant law takes that step
    resolve("paper", {"run.dt_s": limit * (1 + 1e-9)})


def test_every_law_key_is_listed_with_what_it_accepts():
    out = subprocess.run([*CLI, "keys", "--json"], capture_output=True, text=True, check=True)
    rows = {row["key"]: row for row in json.loads(out.stdout)}
    for key in (
        "vehicle.friction_law",
        "vehicle.lenoir_factor",
        "vehicle.lenoir_base_force_n",
        "vehicle.stribeck_velocity_ms",
        "vehicle.stribeck_exponent",
        "contact.law",
    ):
        assert rows[key]["allowed"] and rows[key]["doc"], key
        assert rows[key]["paper_value"] == PRESETS["paper"][key]
    assert set(KEYS) <= set(rows)


def test_simulate_takes_the_law_flags():
    out = subprocess.run(
        [*CLI, "simulate", "--friction-law", "lenoir", "--contact-law", "hertz", *SHORT],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert (summary["friction_law"], summary["contact_law"]) == ("lenoir", "hertz")
    assert summary["dq_min_n"] >= -summary["static_load_kn"] * 1e3


@pytest.mark.parametrize(
    "args",
    [
        ["--friction-law", "viscous"],
        ["--contact-law", "hertzian"],
        ["--friction-law", "lenoir", "--set", "vehicle.friction_law=stribeck"],
    ],
)
def test_simulate_refuses_a_bad_law_with_exit_2(args):
    out = subprocess.run([*CLI, "simulate", *args, *SHORT], capture_output=True, text=True)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert out.stderr.startswith(
        "frictionride: error: vehicle.friction_law"
        if "friction" in args[0]
        else "frictionride: error: contact.law"
    ), out.stderr


def test_a_reader_that_stops_early_is_no_error():
    """`frictionride keys | head -0`: the pipe is closed before the command writes; it ends
    quietly with exit 0, as coreutils do, instead of a BrokenPipeError traceback."""
    with subprocess.Popen([*CLI, "keys"], stdout=subprocess.PIPE, stderr=subprocess.PIPE) as proc:
        proc.stdout.close()  # before the interpreter has started: its first write breaks
        stderr = proc.stderr.read().decode()
        assert proc.wait(timeout=60) == 0
    assert "Traceback" not in stderr and "BrokenPipe" not in stderr, stderr


@pytest.mark.parametrize("argv", [["--help"], ["keys"], ["keys", "--json"]])
def test_the_cli_lists_keys_without_loading_the_numerical_stack(argv):
    """`frictionride --help` and `frictionride keys` load neither numba nor scipy, pandas,
    pyarrow, matplotlib or dask (what takes the seconds of a start): a count of modules, not a
    time."""
    heavy = ("numba", "scipy", "pandas", "pyarrow", "matplotlib", "dask")
    code = (
        "import sys, contextlib, io\n"
        "from frictionride.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        f"        main({argv!r})\n"
        "    except SystemExit:\n"
        "        pass\n"
        f"print([m for m in {heavy!r} if m in sys.modules])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
