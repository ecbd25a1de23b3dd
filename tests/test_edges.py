"""Edge cases a new user found (issue 15): keys matched exactly, no negative zero, numbers in
messages as numbers, a measured profile exactly as long as the run, the keys' stated ranges
being the applied ones, and seeds judged alike by simulate and by a sweep."""

import json
import math
import re

import numpy as np
import pandas as pd
import pytest

import frictionride
from frictionride import ParameterError, ProfileError, resolve, spec, sweep
from frictionride.cli import main
from frictionride.errors import shown
from frictionride.parameters import DERIVED, KEYS, PRESETS, parse_assignment
from frictionride.profile_file import read_profile
from frictionride.track import MAX_GREEN_SAMPLES

SHORT = ["--distance-m", "5", "--set", "run.lead_in_m=0"]
SEED_RULE = "must be an integer >= 0 and <= 2^63 - 1"


def refused(capsys, args, work) -> str:
    """``frictionride ARGS`` in this process: exit 2, nothing on stdout, one line on stderr
    and no traceback, nothing written in ``work``; returns that line."""
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    assert code == 2, err
    assert out == ""
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("frictionride: error: ")
    assert list(work.iterdir()) == []
    return lines[0].removeprefix("frictionride: error: ")


def summary_of(capsys, args) -> tuple[dict, str]:
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out), out


@pytest.fixture
def work(tmp_path):
    folder = tmp_path / "work"
    folder.mkdir()
    return folder


def write_csv(path, x, r=None):
    x = np.asarray(x, dtype=float)
    r = 1e-3 * np.sin(2 * np.pi * x / 7.0) if r is None else r
    pd.DataFrame({"x_m": x, "r_m": r}).to_csv(path, index=False)
    return path


# ---------------------------------------------------------------------------------------
# 1. keys are matched exactly


@pytest.mark.parametrize(
    "text, typed",
    [
        ("run.speed_kmh =80", "run.speed_kmh "),
        (" run.speed_kmh=80", " run.speed_kmh"),
        ("run.speed_kmh\t= 80", "run.speed_kmh\t"),
    ],
)
def test_a_key_with_a_stray_space_is_refused_on_the_command_line(capsys, work, text, typed):
    line = refused(capsys, ["simulate", *SHORT, "--set", text, "--out", work / "run.parquet"], work)
    assert line.startswith(f"{typed!r} = '80': unknown key"), line  # quoted: the space shows
    assert "matched exactly" in line and "did you mean run.speed_kmh?" in line


def test_a_key_with_a_stray_space_is_refused_by_the_api_and_a_sweep_spec():
    with pytest.raises(ParameterError) as info:
        resolve("paper", {"run.speed_kmh ": 80})
    assert info.value.key == "run.speed_kmh "
    assert str(info.value).startswith("'run.speed_kmh ' = 80: unknown key")
    for table in ("set", "axes"):
        doc = {"name": "s", "set": {"run.distance_m": 5.0}, "axes": {"irregularity.seed": [0]}}
        doc[table] = {**doc[table], "static_friction_kn ": [1.0]}
        with pytest.raises(spec.SpecError) as info:
            spec.parse(doc)
        assert info.value.key == f"{table}.static_friction_kn "
        assert str(info.value).startswith(f"'{table}.static_friction_kn ' = [1.0]: unknown key")
        assert "did you mean static_friction_kn?" in str(info.value)


def test_values_keep_their_surrounding_spaces_stripped():
    assert parse_assignment("run.speed_kmh= 80 ") == ("run.speed_kmh", "80")
    assert resolve("paper", dict([parse_assignment("run.speed_kmh= 80")]))["run.speed_kmh"] == 80.0
    with pytest.raises(ParameterError) as info:
        parse_assignment(" =80")
    assert info.value.key == "--set"


# ---------------------------------------------------------------------------------------
# 2. no negative zero


def positive_zero(x) -> bool:
    return x == 0.0 and math.copysign(1.0, x) == 1.0


@pytest.mark.parametrize("value", ["-0", "-0.0", -0.0, np.float64(-0.0)])
def test_static_friction_of_minus_zero_is_zero(value):
    p = resolve("paper", {"static_friction_kn": value})
    assert positive_zero(p["vehicle.normal_force_n"])
    assert positive_zero(p.static_friction_n)


def test_every_number_rule_stores_minus_zero_as_zero_or_refuses_it():
    for name, key in [*KEYS.items(), *DERIVED.items()]:
        rule = getattr(key.parse, "rule", key.parse)
        if not hasattr(rule, "contains"):
            continue  # not a real number (choices, booleans, seeds, paths)
        if rule.contains(0.0):
            assert positive_zero(key.parse(name, -0.0)), name
            assert positive_zero(key.parse(name, "-0")), name
        else:
            with pytest.raises(ParameterError):
                key.parse(name, -0.0)


def test_no_negative_zero_reaches_the_summary(capsys):
    s, text = summary_of(capsys, ["simulate", *SHORT, "--static-friction-kn", "-0"])
    assert positive_zero(s["static_friction_kn"]) and positive_zero(s["kinetic_friction_kn"])
    assert "-0.0" not in text


# ---------------------------------------------------------------------------------------
# 3. numbers in messages are plain numbers


@pytest.mark.parametrize(
    "value, text",
    [
        (np.float64("nan"), "nan"),
        (np.float64(0.1), "0.1"),
        (np.float32(0.5), "0.5"),
        (np.int64(3), "3"),
        (np.bool_(True), "True"),
        (float("inf"), "inf"),
        (-0.0, "-0.0"),
        ("80 ", "'80 '"),
        ([np.float64(1.0), 2], "[1.0, 2]"),
        ((np.int64(1),), "(1,)"),
    ],
)
def test_error_messages_show_numbers_plainly_and_strings_quoted(value, text):
    assert shown(value) == text
    assert str(ParameterError("some.key", value, "what is allowed")) == (
        f"some.key = {text}: what is allowed"
    )


def test_a_numpy_nan_is_shown_as_nan():
    with pytest.raises(ParameterError) as info:
        resolve("paper", {"vehicle.carbody_mass_kg": np.float64("nan")})
    assert str(info.value) == (
        "vehicle.carbody_mass_kg = nan: must be a finite number > 0 (not NaN or infinity)"
    )


def test_profile_messages_show_plain_numbers(tmp_path):
    path = write_csv(tmp_path / "p.csv", np.linspace(0.0, 4.0, 41))
    with pytest.raises(ProfileError) as info:
        read_profile(path, 5.0)
    assert "np." not in str(info.value)
    assert "x_m spans [0.0, 4.0] m" in str(info.value)


# ---------------------------------------------------------------------------------------
# 4. a measured profile exactly as long as the run


def test_a_profile_covering_exactly_the_run_is_read_and_reaches_the_last_step(tmp_path):
    step_m = 60 / 3.6 * 5e-5
    path = write_csv(tmp_path / "p.csv", np.linspace(0.0, 500.0, 5001))
    prof = read_profile(path, 500.0, lead_in_m=0.0, reach_m=500.0 + 2 * step_m)
    assert (prof.x_min_m, prof.x_max_m) == (0.0, 500.0 + 2 * step_m)
    # past the file's end the spline's last piece continues, smoothly
    ends = read_profile(path, 500.0)
    x = np.linspace(499.0, 500.0, 11)
    np.testing.assert_array_equal(prof(x), ends(x))
    h = 1e-6
    assert prof.slope(500.0 + h) == pytest.approx(ends.slope(500.0), abs=1e-8)
    assert prof(500.0 + 2 * step_m) == pytest.approx(
        ends(500.0) + 2 * step_m * ends.slope(500.0), abs=1e-8
    )


def test_the_coverage_needed_is_stated_exactly_and_a_profile_covering_it_is_accepted(tmp_path):
    p = resolve("paper")  # the auto lead-in: x = 0 is where the run starts, before it
    length, lead = p.total_length_m, p.lead_in_m
    short = write_csv(tmp_path / "short.csv", np.linspace(0.0, 500.0, 501))
    with pytest.raises(ProfileError) as info:
        read_profile(short, length, lead_in_m=lead)
    msg = str(info.value)
    needed = float(re.search(r"must cover \[0, ([0-9.e+-]+)\] m", msg).group(1))
    assert needed == length  # exactly, not rounded
    assert f"the lead-in of {lead!r} m, then the evaluated section of 500 m" in msg
    exact = write_csv(tmp_path / "exact.csv", np.linspace(0.0, needed, 1001))
    assert read_profile(exact, length, lead_in_m=lead).x_max_m == needed


@pytest.mark.parametrize("end_m, ok", [(500.0 * (1 - 5e-10), True), (500.0 * (1 - 2e-9), False)])
def test_rounding_of_the_last_x_is_tolerated_at_1e_9(tmp_path, end_m, ok):
    path = write_csv(tmp_path / "p.csv", np.linspace(0.0, end_m, 101))
    if ok:
        assert read_profile(path, 500.0, reach_m=500.01).x_max_m == 500.01
    else:
        with pytest.raises(ProfileError, match="too short"):
            read_profile(path, 500.0, reach_m=500.01)


def test_the_cli_runs_on_a_profile_exactly_as_long_as_the_run(capsys, tmp_path):
    path = write_csv(tmp_path / "p.csv", np.linspace(0.0, 5.0, 51))
    s, _ = summary_of(capsys, ["simulate", *SHORT, "--profile", path])
    assert s["distance_m"] == 5.0


def test_the_cli_states_the_coverage_with_the_lead_in_and_takes_it(capsys, tmp_path, work):
    short = write_csv(tmp_path / "short.csv", np.linspace(0.0, 5.0, 51))
    line = refused(
        capsys,
        ["simulate", "--distance-m", "5", "--profile", short, "--out", work / "run.parquet"],
        work,
    )
    p = resolve("paper", {"run.distance_m": 5})
    assert f"must cover [0, {p.total_length_m!r}] m" in line
    assert f"lead-in of {p.lead_in_m!r} m" in line
    exact = write_csv(tmp_path / "exact.csv", np.linspace(0.0, p.total_length_m, 701))
    s, _ = summary_of(capsys, ["simulate", "--distance-m", "5", "--profile", exact])
    assert s["distance_m"] == 5.0


# ---------------------------------------------------------------------------------------
# 5. frictionride keys: units, paper values, what each key accepts


def keys_json(capsys) -> list[dict]:
    assert main(["keys", "--json"]) == 0
    out, _ = capsys.readouterr()
    return json.loads(out)


def test_keys_lists_unit_paper_value_allowed_and_doc(capsys):
    rows = keys_json(capsys)
    assert [r["key"] for r in rows] == [*KEYS, "static_friction_kn"]
    for r in rows:
        assert set(r) == {"key", "unit", "paper_value", "allowed", "doc"}
        assert r["allowed"] and r["doc"] and r["unit"]
        if r["key"] in KEYS:
            assert r["paper_value"] == PRESETS["paper"][r["key"]]
    by_key = {r["key"]: r for r in rows}
    assert by_key["run.convolution"]["allowed"].startswith("recursive | direct | full")
    assert by_key["comfort.wb_weighting"]["allowed"] == "en12299 | iso2631"
    assert by_key["run.convolution_tolerance"]["allowed"] == "[1e-10, 1e-4]"
    assert by_key["track.green_tolerance"]["allowed"] == "(0, 1e-2]"
    assert by_key["irregularity.seed"]["allowed"] == "an integer >= 0 and <= 2^63 - 1"
    assert by_key["run.lead_in_m"]["allowed"] == "auto, or >= 0"
    assert by_key["irregularity.rms_mm"]["allowed"] == "none, or > 0"
    speed = by_key["run.speed_kmh"]["allowed"]
    assert speed.startswith("> 0; < the track's critical speed")
    assert "1430.77 km/h" in speed
    assert by_key["static_friction_kn"]["paper_value"] == pytest.approx(0.18 * 36.699)
    # the numbers the texts name are the modules' own
    assert MAX_GREEN_SAMPLES == 5e7 and "5e7" in by_key["run.dt_s"]["allowed"]
    assert frictionride.irregularity.MAX_SYNTHESIS_SAMPLES == 2**23
    assert "2^23" in by_key["irregularity.wavelength_min_m"]["allowed"]

    assert main(["keys"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(rows)
    for line, r in zip(lines, rows):
        assert line.split()[0] == r["key"]
        assert f"[{r['unit']}]" in line and f"allowed: {r['allowed']}  -- {r['doc']}" in line


_CLAUSE = re.compile(
    r"^(?:none, or |auto, or )?(?:"
    r"(?P<op>>=|>) (?P<low>\S+?)(?:; |$)"
    r"|(?P<lb>[\[(])(?P<lo>\S+), (?P<hi>\S+?)(?P<rb>[\])])"
    r"|an integer >= (?P<ilow>\d+) and <= 2\^63 - 1)"
)


def stated_bounds(allowed: str):
    """(value just outside, value just inside) pairs of the range a key's text states."""
    m = _CLAUSE.match(allowed)
    if m is None:
        return None
    if m["ilow"] is not None:
        low, high = int(m["ilow"]), 2**63 - 1
        return [(low - 1, low), (high + 1, high)]
    if m["op"] is not None:
        low = float(m["low"])
        if m["op"] == ">":
            return [(low, math.nextafter(low, math.inf))]
        return [(math.nextafter(low, -math.inf), low)]
    lo, hi = float(m["lo"]), float(m["hi"])
    pairs = [
        (lo, math.nextafter(lo, math.inf))
        if m["lb"] == "("
        else (math.nextafter(lo, -math.inf), lo)
    ]
    pairs.append(
        (hi, math.nextafter(hi, -math.inf))
        if m["rb"] == ")"
        else (math.nextafter(hi, math.inf), hi)
    )
    return pairs


def test_every_stated_range_is_the_applied_one(capsys):
    """From the text `frictionride keys --json` shows: a value just outside the stated range
    is refused by resolve() with that text; one just inside passes the key's rule, and
    resolve() with it refuses it only for another key, or for a limit the key states."""
    checked = []
    for row in keys_json(capsys):
        name = row["key"]
        pairs = stated_bounds(row["allowed"])
        if pairs is None:
            continue
        key = KEYS.get(name) or DERIVED[name]
        clause = key.parse.allowed.removeprefix("none, or ").removeprefix("auto, or ")
        for outside, inside in pairs:
            with pytest.raises(ParameterError) as info:
                resolve("paper", {name: outside})
            assert info.value.key == name, str(info.value)
            assert clause in str(info.value), str(info.value)
            assert key.parse(name, inside) == inside
            assert key.parse(name, str(inside)) == inside
            try:
                resolve("paper", {name: inside})
            except ParameterError as exc:
                limits = [t for t in key.limit.split("; ") if t]
                assert exc.key != name or any(t in str(exc) for t in limits), str(exc)
        checked.append(name)
    numeric = {
        n
        for n, k in [*KEYS.items(), *DERIVED.items()]
        if type(getattr(k.parse, "rule", k.parse)).__name__ in ("Number", "Integer")
    }
    assert set(checked) == numeric  # every numeric key states a range the test could read


def test_the_stated_limits_that_need_other_keys_are_the_applied_ones():
    # independent formulas: critical speed (4 k EI / m^2)^(1/4), critical damping 2 sqrt(k m),
    # stability 1 / sqrt((kH + ko) / Mw)
    v_cr_kmh = 3.6 * (4 * 70e6 * 6.4e6 / 268.0**2) ** 0.25
    c_crit = 2 * math.sqrt(70e6 * 268.0)
    dt_max = 1 / math.sqrt((1.68e9 + 2.5e6) / 650.0)
    cases = [
        ("run.speed_kmh", v_cr_kmh * (1 - 1e-12), v_cr_kmh * (1 + 1e-12)),
        ("track.foundation_damping_ns_per_m2", c_crit * (1 - 1e-12), c_crit),
        # just above 0 the Green's function would be too long to hold: refused for dt
        ("track.foundation_damping_ns_per_m2", None, 0.0),
        ("run.dt_s", dt_max * (1 - 1e-12), dt_max * (1 + 1e-12)),
        ("vehicle.mu_kinetic", 0.18, math.nextafter(0.18, 1.0)),
    ]
    for name, inside, outside in cases:
        if inside is not None:
            assert resolve("paper", {name: inside})[name] == inside
        with pytest.raises(ParameterError) as info:
            resolve("paper", {name: outside})
        assert info.value.key == name
        assert KEYS[name].limit.split(";")[0] in str(info.value)


# ---------------------------------------------------------------------------------------
# 6. seeds: one rule for simulate and for a sweep


def test_a_seed_beyond_64_bits_is_refused_by_simulate(capsys, work):
    line = refused(capsys, ["simulate", *SHORT, "--seed", 2**70, "--out", work / "r.parquet"], work)
    assert line.startswith(f"irregularity.seed = '{2**70}': {SEED_RULE}"), line


@pytest.mark.parametrize("axis", [[0, 2**70], {"start": 2**63 - 1, "count": 2}])
def test_a_seed_beyond_64_bits_is_refused_by_a_sweep_before_it_runs(axis):
    s = spec.parse(
        {
            "name": "seeds",
            "set": {"run.distance_m": 5.0, "run.lead_in_m": 0.0},
            "axes": {"irregularity.seed": axis},
        }
    )
    with pytest.raises(ParameterError) as info:
        sweep.plan(s)
    assert info.value.key == "irregularity.seed"
    assert f": {SEED_RULE} (seeds are stored as 64-bit integers)" in str(info.value)


def test_the_sweep_command_refuses_the_seed_and_writes_nothing(capsys, tmp_path, work):
    spec_file = tmp_path / "seeds.toml"
    spec_file.write_text(
        'name = "seeds"\n[set]\n"run.distance_m" = 5.0\n'
        f'[axes]\n"irregularity.seed" = [0, {2**70}]\n'
    )
    line = refused(capsys, ["sweep", spec_file, "--out", work / "out", "--quiet"], work)
    assert line.startswith(f"irregularity.seed = {2**70}: {SEED_RULE}"), line


@pytest.mark.parametrize(
    "key, values",
    [
        ("run.lead_in_m", ["auto", 0]),
        ("run.speed_kmh", ["80", 120]),
        ("vehicle.friction", [True, "false"]),
    ],
)
def test_an_axis_mixing_kinds_of_value_is_refused_before_any_run(tmp_path, key, values):
    """Each group writes its own file; files whose column types differ (a word and numbers)
    cannot be read back as one table (pyarrow: incompatible types), so such an axis is
    refused before any run, naming the axis and what to do, and nothing is written. Each
    value passes its key's own rule (those are checked first, and say more)."""
    doc = {
        "name": "mixed",
        "set": {"run.distance_m": 5.0, "run.dt_s": 2e-4},
        "axes": {key: values, "static_friction_kn": [1.0, 2.0]},
    }
    with pytest.raises(spec.SpecError) as info:
        frictionride.sweep(doc, out=tmp_path / "out", jobs=1)
    assert info.value.key == f"axes.{key}"
    assert "mixes" in str(info.value) and "one type" in str(info.value)
    assert not (tmp_path / "out").exists()


def test_an_axis_may_mix_numbers_with_unset_but_not_with_a_word(tmp_path):
    """None (from Python) is a null in a numeric column, and the folder reads back; "none"
    is stored as written, a word beside numbers, and is refused."""
    doc = {
        "name": "unset",
        "set": {"run.distance_m": 5.0, "run.dt_s": 2e-4, "run.lead_in_m": 0},
        "axes": {"irregularity.rms_mm": [None, 2.19], "static_friction_kn": [1.0]},
    }
    frictionride.sweep(doc, out=tmp_path / "out", jobs=1)
    column = pd.read_parquet(tmp_path / "out" / "runs")["rms_mm"]
    assert sorted(column.fillna(-1.0)) == [-1.0, 2.19]
    doc["axes"]["irregularity.rms_mm"] = ["none", 2.19]
    with pytest.raises(spec.SpecError, match="mixes number and word"):
        sweep.plan(spec.parse(doc))
