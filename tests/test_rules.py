"""Every refusal a run could raise, raised while planning: by simulate before it computes
anything worth keeping, and by a sweep before it creates or touches its folder."""

import math
import subprocess
import sys

import pytest

import frictionride
from frictionride import spec, sweep
from frictionride.errors import ParameterError

SHORT = {"run.distance_m": 5.0, "run.lead_in_m": 0.0}
C_CRIT = 2.0 * math.sqrt(70e6 * 268.0)

#: (overrides, the key the error must name): one case per rule of the parameters module
#: that needs more than one key or the track's, the irregularity's or the convolution's
#: algorithms to judge.
RULES = {
    "undamped foundation": (
        {"track.foundation_damping_ns_per_m2": 0.0},
        "track.foundation_damping_ns_per_m2",
    ),
    "overdamped foundation": (
        {"track.foundation_damping_ns_per_m2": 1.01 * C_CRIT},
        "track.foundation_damping_ns_per_m2",
    ),
    "at the critical speed": ({"run.speed_kmh": 1431.0}, "run.speed_kmh"),
    "Green's function tolerance": ({"track.green_tolerance": 0.02}, "track.green_tolerance"),
    "Green's function too long": ({"run.dt_s": 1e-9}, "run.dt_s"),
    "unstable step": ({"run.dt_s": 7e-4}, "run.dt_s"),
    "band upside down": ({"irregularity.wavelength_min_m": 130.0}, "irregularity.wavelength_min_m"),
    "band beyond the period": (
        {"irregularity.wavelength_max_m": 1e4},
        "irregularity.wavelength_max_m",
    ),
    "synthesis grid too large": (
        {"irregularity.wavelength_min_m": 1e-4},
        "irregularity.wavelength_min_m",
    ),
    "negative seed": ({"irregularity.seed": -1}, "irregularity.seed"),
    "seed beyond 64 bits": ({"irregularity.seed": 2**63}, "irregularity.seed"),
    "seed far beyond 64 bits": ({"irregularity.seed": 2**70}, "irregularity.seed"),
    "seed as a string beyond 64 bits": ({"irregularity.seed": str(2**70)}, "irregularity.seed"),
    "fractional seed": ({"irregularity.seed": 1.5}, "irregularity.seed"),
    "fit tolerance too fine": ({"run.convolution_tolerance": 1e-12}, "run.convolution_tolerance"),
    "fit tolerance too coarse": ({"run.convolution_tolerance": 1e-3}, "run.convolution_tolerance"),
    "kinetic above static friction": ({"vehicle.mu_kinetic": 0.2}, "vehicle.mu_kinetic"),
    "static load not the weight": ({"vehicle.static_load_n": 100e3}, "vehicle.static_load_n"),
    "missing profile file": (
        {"irregularity.profile_path": "/nonexistent/profile.csv"},
        "irregularity.profile_path",
    ),
}


@pytest.mark.parametrize("case", list(RULES))
def test_simulate_refuses(case):
    over, key = RULES[case]
    with pytest.raises(ParameterError) as info:
        frictionride.simulate("paper", {**SHORT, **over}, series=False)
    assert info.value.key == key, str(info.value)


@pytest.mark.parametrize("case", list(RULES))
def test_a_sweep_refuses_before_its_folder_exists(case, tmp_path):
    """The bad value on an axis beside good ones: the sweep names it and writes nothing."""
    over, key = RULES[case]
    ((bad_key, bad_value),) = over.items()
    good = (
        frictionride.PRESETS["paper"][bad_key] if bad_key in frictionride.PRESETS["paper"] else None
    )
    values = [v for v in (good, bad_value) if v is not None]
    s = spec.parse(
        {"name": "bad", "set": SHORT, "axes": {bad_key: values, "static_friction_kn": [1.0, 2.0]}}
    )
    out = tmp_path / "out"
    with pytest.raises(ParameterError) as info:
        sweep.run_sweep(s, out, jobs=1, progress=False)
    assert info.value.key == key, str(info.value)
    assert not out.exists()


def test_the_cli_refuses_with_exit_2_and_writes_nothing(tmp_path):
    spec_file = tmp_path / "bad.toml"
    spec_file.write_text(
        'name = "bad"\n[set]\n"run.distance_m" = 5.0\n'
        '"track.foundation_damping_ns_per_m2" = 0.0\n'
        "[axes]\nstatic_friction_kn = [1.0, 2.0]\n"
    )
    out = tmp_path / "out"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "frictionride.cli",
            "sweep",
            str(spec_file),
            "--out",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2, proc.stderr
    assert "track.foundation_damping_ns_per_m2" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def test_a_rigid_track_takes_no_track_rules():
    """The beam's rules are the beam's: a rigid track runs whatever its damping says."""
    run = frictionride.simulate(
        "paper",
        {**SHORT, "track.model": "rigid", "track.foundation_damping_ns_per_m2": 0.0},
        series=False,
    )
    assert run.summary["convolution_method"] == "rigid"
    assert run.summary["green_cut_time_s"] == 0.0
