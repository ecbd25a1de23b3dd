"""Fault injection on sweeps: what a user or a machine does to a sweep folder on purpose or by
accident (oversized grids, damaged and stray group files, two sweeps racing, a killed parent,
an unreachable scheduler, bad output paths), with the exit code, the message, the files and
the row counts each must give."""

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import tomllib
import warnings
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from frictionride import cli, execution, folder, planning, spec as spec_mod, storage, sweep
from frictionride.errors import FolderNote, ParameterError

#: 2 groups (speeds) x 2 lanes (friction) x 2 seeds -> 4 groups of 2 runs, short runs
TWO_GROUPS = """
name = "faults"
[set]
"run.distance_m" = 10.0
"run.lead_in_m" = 0.0
[axes]
"run.speed_kmh" = [80, 120]
static_friction_kn = [1.5, 4.0]
"irregularity.seed" = [0, 1]
"""


def _spec(tmp_path, text=TWO_GROUPS, name="spec.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _main(capsys, *args):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _refused(capsys, *args, key):
    """Exit 2, one line on stderr naming ``key``, no traceback."""
    code, out, err = _main(capsys, *args)
    assert code == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("frictionride: error: "), err
    assert key in lines[0] and "Traceback" not in err
    return lines[0]


def _cli(*args, timeout=300, **kw):
    return subprocess.run(
        [sys.executable, "-m", "frictionride.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        **kw,
    )


@pytest.fixture(scope="module")
def clean_sweep(tmp_path_factory):
    """A finished sweep of TWO_GROUPS, never modified: the reference tables."""
    tmp = tmp_path_factory.mktemp("clean")
    out = tmp / "out"
    assert cli.main(["sweep", str(_spec(tmp)), "--out", str(out), "--jobs", "1", "--quiet"]) == 0
    return out


def _copy(clean_sweep, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(clean_sweep, out)
    return out


def _runs(directory, legacy=False):
    """The runs table as read back; ``legacy``: the folder holds group files without a
    whole-file checksum, whose reading notes them."""
    with warnings.catch_warnings():
        if legacy:
            warnings.filterwarnings("ignore", "note: .* carry no whole-file checksum", FolderNote)
        frame = sweep.read_runs(directory)
    return frame.drop(columns="elapsed_s", errors="ignore").reset_index(drop=True)


# ------------------------------------------------------------------------------------------
# 1. refuse before work


def test_a_grid_of_a_billion_points_is_refused_at_once_with_what_it_would_take(tmp_path, capsys):
    text = (
        'name = "huge"\n[axes]\n'
        '"run.speed_kmh" = {start = 1, stop = 1000, step = 1}\n'
        "static_friction_kn = {start = 0.01, stop = 10.0, num = 1000}\n"
        '"irregularity.seed" = {start = 0, count = 1000}\n'
    )
    started = time.perf_counter()
    line = _refused(capsys, "sweep", _spec(tmp_path, text), "--out", tmp_path / "o", key="axes")
    assert time.perf_counter() - started < 30  # a complexity guard, not a benchmark
    assert "1e+09 runs" in line and "--max-runs" in line and "GB" in line and "CPU-hours" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "key,axis",
    [
        ("vehicle.carbody_mass_kg", "{start = 1000, stop = 9000, num = 1000000000}"),
        ("irregularity.seed", "{start = 0, count = 1000000000}"),
        ("vehicle.carbody_mass_kg", "{start = 1000.0, stop = 9000.0, step = 1e-6}"),
    ],
)
def test_every_axis_form_has_the_same_cap(tmp_path, capsys, key, axis):
    text = f'name = "a"\n[axes]\n"{key}" = {axis}\n'
    line = _refused(capsys, "sweep", _spec(tmp_path, text), "--out", tmp_path / "o", key="axes.")
    assert "at most 1e+06" in line
    assert not (tmp_path / "o").exists()


def test_max_runs_raises_and_lowers_the_limit(tmp_path, capsys):
    line = _refused(
        capsys, "sweep", _spec(tmp_path), "--out", tmp_path / "o", "--max-runs", 7, key="axes"
    )
    assert "8 runs" in line and "--max-runs 8" in line
    _refused(
        capsys, "sweep", _spec(tmp_path), "--out", tmp_path / "o", "--max-runs", 0, key="--max-runs"
    )
    assert not (tmp_path / "o").exists()


def test_planning_grows_with_groups_and_vehicles_not_with_points(monkeypatch):
    """A grid of 10^6 runs (2000 groups x 500 lanes) plans with 2500 resolutions, and every
    group shares one tuple of lanes."""
    calls = []
    real = planning.resolve

    def counting(preset, overrides):
        calls.append(1)
        return real(preset, overrides)

    monkeypatch.setattr(planning, "resolve", counting)
    s = spec_mod.parse(
        {
            "axes": {
                "irregularity.seed": {"start": 0, "count": 2000},
                "static_friction_kn": {"start": 0.01, "stop": 5.0, "num": 500},
            }
        }
    )
    tasks = sweep.plan(s)
    assert len(tasks) == 2000 and sum(t.n_runs for t in tasks) == 10**6
    assert len(calls) == 2000 + 500
    assert all(t.lanes is tasks[0].lanes for t in tasks)


def _naive_first_error(s):
    """The reference: resolve every point of the grid."""
    for point in s.points():
        try:
            sweep.resolve_point(s.preset, point)
        except ParameterError as exc:
            return exc.key
    return None


@pytest.mark.parametrize(
    "axes",
    [
        # the coupled rule: a time step too long for a light wheel, only at one corner
        {"run.dt_s": [5e-5, 4e-4], "vehicle.wheel_mass_kg": [500.0, 150.0]},
        {"run.dt_s": [5e-5, 1e-4], "vehicle.wheel_mass_kg": [500.0, 800.0]},
        {
            "run.dt_s": [5e-5, 2e-4],
            "vehicle.contact_stiffness_n_per_m": [1e8, 1e9],
            "run.speed_kmh": [80, 120],
        },
        # vehicle-only and group-only rules
        {"vehicle.mu_kinetic": [0.2, 0.35], "run.speed_kmh": [80, 1500]},
        {"vehicle.mu_kinetic": [0.2, 0.5], "run.speed_kmh": [80, 120]},
        {"irregularity.seed": [0, 1], "static_friction_kn": [1.0, -1.0]},
    ],
)
def test_planning_by_parts_refuses_exactly_what_resolving_every_point_refuses(axes):
    s = spec_mod.parse({"set": {"run.distance_m": 10.0}, "axes": axes})
    expected = _naive_first_error(s)
    if expected is None:
        assert sum(t.n_runs for t in sweep.plan(s)) == s.n_runs
    else:
        with pytest.raises(ParameterError) as info:
            sweep.plan(s)
        assert info.value.key == expected


# ------------------------------------------------------------------------------------------
# 2. a folder that checks itself


def _half(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def test_a_truncated_group_file_is_refused_by_aggregate_and_plot_and_mended_by_a_rerun(
    clean_sweep, tmp_path, capsys
):
    out = _copy(clean_sweep, tmp_path)
    victim = sorted((out / "runs").glob("group-*.parquet"))[1]
    _half(victim)
    for command in ("aggregate", "plot"):
        line = _refused(capsys, command, out, key="DIR")
        assert victim.name in line and "whole-file checksum" in line and "--repair" in line
    code, stdout, err = _main(capsys, "sweep", _spec(tmp_path), "--out", out, "--jobs", 1)
    assert code == 0
    assert f"set aside {victim.name} (damaged" in err
    assert (out / folder.SET_ASIDE / victim.name).exists()  # nothing deleted
    report = __import__("json").loads(stdout)
    assert report["groups_run"] == 1 and report["groups_skipped"] == 3
    pd.testing.assert_frame_equal(_runs(out), _runs(clean_sweep))


@pytest.mark.parametrize("whole_file", [True, False], ids=["whole-file", "content-only"])
def test_a_group_file_whose_content_changed_is_caught_by_its_checksum(
    clean_sweep, tmp_path, capsys, whole_file
):
    """Caught by the whole-file checksum, and, in a folder written before those existed
    (no sidecar), by the content checksum the file records of itself."""
    out = _copy(clean_sweep, tmp_path)
    victim = sorted((out / "runs").glob("group-*.parquet"))[0]
    if not whole_file:
        for side in out.rglob(f"*{storage.CHECKSUM_SUFFIX}"):
            side.unlink()
    table = pq.read_table(victim)
    frame = table.to_pandas()
    frame.loc[0, "a_eff_ms2"] *= 1.01  # a plausible number, still a valid Parquet file
    changed = (
        type(table)
        .from_pandas(frame, preserve_index=False)
        .replace_schema_metadata(table.schema.metadata)
    )
    pq.write_table(changed, victim)
    line = _refused(capsys, "aggregate", out, key="DIR")
    assert victim.name in line
    assert ("whole-file checksum" if whole_file else "its recorded checksum") in line
    assert cli.main(["sweep", "--repair", str(out), "--jobs", "1", "--quiet"]) == 0
    capsys.readouterr()
    pd.testing.assert_frame_equal(_runs(out, legacy=not whole_file), _runs(clean_sweep))


def test_a_stray_copy_is_refused_then_set_aside_and_never_counted_twice(
    clean_sweep, tmp_path, capsys
):
    out = _copy(clean_sweep, tmp_path)
    original = sorted((out / "runs").glob("group-*.parquet"))[0]
    shutil.copy(original, out / "runs" / "copy of group.parquet")
    line = _refused(capsys, "aggregate", out, key="DIR")
    assert "copy of group.parquet" in line
    code, stdout, err = _main(capsys, "sweep", "--repair", out, "--jobs", 1)
    assert code == 0 and "set aside copy of group.parquet (a stray copy" in err
    assert __import__("json").loads(stdout)["groups_run"] == 0
    assert _main(capsys, "aggregate", out)[0] == 0
    surface = pd.read_parquet(out / "surface.parquet")
    assert (surface["n_seeds"] == 2).all() and len(_runs(out)) == 8


def test_a_renamed_group_file_is_restored_not_recomputed(clean_sweep, tmp_path, capsys):
    out = _copy(clean_sweep, tmp_path)
    original = sorted((out / "runs").glob("group-*.parquet"))[2]
    os.replace(original, out / "runs" / "renamed.parquet")
    code, stdout, err = _main(capsys, "sweep", _spec(tmp_path), "--out", out, "--jobs", 1)
    assert code == 0 and f"restored renamed.parquet as {original.name}" in err
    assert __import__("json").loads(stdout)["groups_run"] == 0
    pd.testing.assert_frame_equal(_runs(out), _runs(clean_sweep))


def test_a_group_file_of_another_sweep_is_set_aside(clean_sweep, tmp_path, capsys):
    out = _copy(clean_sweep, tmp_path)
    other = tmp_path / "other"
    other_text = TWO_GROUPS.replace('"run.speed_kmh" = [80, 120]', '"run.speed_kmh" = [100]')
    assert (
        cli.main(
            [
                "sweep",
                str(_spec(tmp_path, other_text, "other.toml")),
                "--out",
                str(other),
                "--jobs",
                "1",
                "--quiet",
            ]
        )
        == 0
    )
    foreign = next((other / "runs").glob("group-*.parquet"))
    shutil.copy(foreign, out / "runs" / foreign.name)
    code, stdout, err = _main(capsys, "sweep", "--repair", out, "--jobs", 1)
    assert code == 0 and f"set aside {foreign.name} (not a group of this spec)" in err
    pd.testing.assert_frame_equal(_runs(out), _runs(clean_sweep))


def test_repair_needs_a_sweep_folder(tmp_path, capsys):
    _refused(capsys, "sweep", "--repair", tmp_path / "nothing", key="--repair")
    _refused(capsys, "sweep", "--repair", tmp_path, _spec(tmp_path), key="--repair")


# ------------------------------------------------------------------------------------------
# 3. clean errors at every edge


def test_output_paths_that_cannot_be_written_are_refused_before_the_run(tmp_path, capsys):
    a_file = tmp_path / "file"
    a_file.write_text("not a folder")
    line = _refused(
        capsys, "simulate", "--distance-m", 5, "--out", a_file / "run.parquet", key="--out"
    )
    assert str(a_file) in line and "is a file" in line
    line = _refused(capsys, "sweep", _spec(tmp_path), "--out", a_file, key="--out")
    assert "is a file" in line
    _refused(capsys, "sweep", _spec(tmp_path), "--out", a_file / "deeper", key="--out")
    assert a_file.read_text() == "not a folder"


def test_a_seed_beyond_64_bits_is_refused_in_a_sweep_before_anything_is_written(tmp_path, capsys):
    text = TWO_GROUPS.replace('"irregularity.seed" = [0, 1]', f'"irregularity.seed" = [0, {2**70}]')
    line = _refused(
        capsys, "sweep", _spec(tmp_path, text), "--out", tmp_path / "o", key="irregularity.seed"
    )
    assert "2^63 - 1" in line
    assert not (tmp_path / "o").exists()
    line = _refused(capsys, "simulate", "--seed", 2**70, key="irregularity.seed")
    assert "2^63 - 1" in line


def test_an_unreachable_scheduler_is_refused_before_anything_is_written(
    tmp_path, capsys, monkeypatch
):
    pytest.importorskip("dask.distributed")
    monkeypatch.setattr(execution, "SCHEDULER_TIMEOUT_S", 2)
    line = _refused(
        capsys,
        "sweep",
        _spec(tmp_path),
        "--out",
        tmp_path / "o",
        "--backend",
        "dask",
        "--scheduler",
        "tcp://127.0.0.1:9",
        key="--scheduler",
    )
    assert "cannot be reached" in line
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------------------------------
# 4. no orphans; 2. the lock


def _children(pid):
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead for our purpose
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


SLOW = TWO_GROUPS.replace('"run.distance_m" = 10.0', '"run.distance_m" = 400.0').replace(
    '"irregularity.seed" = [0, 1]', '"irregularity.seed" = [0, 1, 2, 3]'
)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("delay_s", [0.0, 4.0])  # workers starting up; computing
def test_workers_do_not_outlive_a_killed_sweep(tmp_path, delay_s):
    """Worker processes (--backend loky; the default thread pool lives and dies with the
    sweep's own process) exit when the sweep is killed."""
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "frictionride.cli",
            "sweep",
            str(_spec(tmp_path, SLOW)),
            "--out",
            str(tmp_path / "o"),
            "--jobs",
            "2",
            "--backend",
            "loky",
            "--quiet",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    workers = []
    deadline = time.time() + 120
    while time.time() < deadline and len(workers) < 2:
        time.sleep(0.2)
        workers = [
            k
            for k in _children(proc.pid)
            if "LokyProcess" in Path(f"/proc/{k}/cmdline").read_bytes().decode(errors="replace")
        ]
    assert len(workers) >= 2, "the loky workers did not start"
    time.sleep(delay_s)
    workers = _children(proc.pid)  # the workers and loky's resource trackers
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.25)
    left = [w for w in workers if _alive(w)]
    for w in left:
        os.kill(w, signal.SIGKILL)
    assert not left, f"workers {left} outlived the killed sweep by 10 s"


def test_a_folder_of_something_else_is_refused_and_one_being_made_is_joined(tmp_path, capsys):
    """--out naming a folder that holds anything but a sweep is refused (exit 2, untouched);
    one that holds only what a sweep makes before its spec is in place (an empty runs/ and
    the spec's temporary file: another sweep of the same folder starting a moment earlier,
    the race two concurrent sweeps ran into) is joined, and the sweep completes."""
    spec = _spec(tmp_path)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    line = _refused(capsys, "sweep", spec, "--out", other, "--quiet", key="--out")
    assert "is not a sweep folder" in line
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]
    making = tmp_path / "making"
    (making / folder.RUNS).mkdir(parents=True)
    (making / f".{folder.SPEC_FILE}.abc123.tmp").write_text("")
    code, out, err = _main(capsys, "sweep", spec, "--out", making, "--quiet")
    assert code == 0, err
    assert (making / folder.SPEC_FILE).exists() and any((making / folder.RUNS).iterdir())


def test_two_sweeps_of_one_folder_never_compute_a_group_twice(tmp_path):
    spec = _spec(tmp_path, SLOW)
    out = tmp_path / "o"
    env = dict(os.environ)
    args = [
        sys.executable,
        "-m",
        "frictionride.cli",
        "sweep",
        str(spec),
        "--out",
        str(out),
        "--jobs",
        "1",
        "--quiet",
    ]
    first = subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    second = subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    reports = []
    for p in (first, second):
        stdout, stderr = p.communicate(timeout=600)
        assert p.returncode == 0, stderr
        reports.append(__import__("json").loads(stdout))
    assert sum(r["groups_run"] for r in reports) == reports[0]["groups_total"] == 8, reports
    runs = sweep.read_runs(out)
    assert len(runs) == 16 and runs["run_id"].is_unique


def test_a_claim_is_released_when_its_holder_dies(tmp_path):
    (tmp_path / "runs").mkdir()
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            (
                "import sys, time; from frictionride import folder; "
                f"l = folder.GroupLock({str(tmp_path)!r}, 'g'); assert l.acquire(); "
                "print('held', flush=True); time.sleep(60)"
            ),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout.readline().strip() == "held"
    lock = folder.GroupLock(tmp_path, "g")
    assert not lock.acquire()
    holder.kill()
    holder.wait()
    holder.stdout.close()
    assert lock.acquire()
    lock.release(done=True)
    assert not lock.path.exists()


# ------------------------------------------------------------------------------------------
# 5. a first run that says what it does


def test_the_progress_names_its_phases(tmp_path, capsys):
    code, _, err = _main(capsys, "sweep", _spec(tmp_path), "--out", tmp_path / "o", "--jobs", 1)
    assert code == 0
    for phase in (
        "8 runs in 4 groups; 4 groups to run",
        "Green's functions",
        "loading the compiled kernel",
        "kernel ready in",
        "faults: runs",
    ):
        assert phase in err, err
    code, _, err = _main(capsys, "sweep", _spec(tmp_path), "--out", tmp_path / "o", "--jobs", 1)
    assert code == 0 and "0 groups to run" in err and "kernel ready" not in err


def test_the_warm_up_compiles_the_signature_a_sweep_uses(tmp_path):
    from frictionride import kernel

    execution.warm_kernel()
    before = set(kernel.run_lanes.signatures)
    (task,) = sweep.plan(
        spec_mod.parse(
            {
                "set": {"run.distance_m": 5.0, "run.lead_in_m": 0.0},
                "axes": {"static_friction_kn": [2.0]},
            }
        )
    )
    sweep.compute_group(task)
    assert set(kernel.run_lanes.signatures) == before


_WARM_VEHICLE_CHILD = """
import json
from frictionride import execution, kernel, spec, sweep

execution.warm_kernel({"bogie"})
warmed = set(kernel._vehicle_steps.signatures)
# a group on the beam track, under other laws than the warm-up's rigid Coulomb run
(task,) = sweep.plan(spec.SweepSpec("v", "bogie", {
    "run.distance_m": 2.0, "run.lead_in_m": 0.0, "contact.law": "hertz",
    "vehicle.friction_law": "lenoir"}, {"static_friction_kn": [1.0, 2.0]}))
sweep.compute_group(task)
print(json.dumps({"warmed": len(warmed), "new": len(set(kernel._vehicle_steps.signatures) - warmed),
                  "lanes": len(kernel.run_lanes.signatures)}))
"""


def test_a_vehicle_sweeps_warm_up_compiles_its_vehicle_kernel_and_not_the_eighths(tmp_path):
    """In a fresh process (nothing loaded): the warm-up of a bogie sweep loads the vehicle
    kernel's signature that its groups use, on another track under other laws, and not the
    eighth's lanes kernel, which no group of it runs."""
    env = {**os.environ, "FRICTIONRIDE_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run(
        [sys.executable, "-c", _WARM_VEHICLE_CHILD],
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert json.loads(out.stdout.splitlines()[-1]) == {"warmed": 1, "new": 0, "lanes": 0}


def test_negative_zero_on_an_axis_is_zero(tmp_path):
    s = spec_mod.parse({"axes": {"static_friction_kn": [-0.0, 1.0]}})
    assert str(s.axes["static_friction_kn"][0]) == "0.0"
    with pytest.raises(spec_mod.SpecError, match="appears twice"):
        spec_mod.parse({"axes": {"static_friction_kn": [0.0, -0.0]}})


def test_an_oversized_grid_is_refused_for_its_size_even_if_its_first_point_is_bad():
    s = spec_mod.parse(
        {
            "axes": {
                "run.speed_kmh": [0.0, 80.0],
                "irregularity.seed": {"start": 0, "count": 600},
                "static_friction_kn": {"start": 0.5, "stop": 5.0, "num": 1000},
            }
        }
    )
    with pytest.raises(spec_mod.SpecError) as info:
        sweep.plan(s)
    assert info.value.key == "axes" and "1.2e+06 runs" in str(info.value)


def _record_arithmetic(path, change):
    """Rewrite ``path``'s recorded arithmetic with ``change(record) -> record`` (its content,
    and so its checksum, untouched)."""
    table = pq.read_table(path)
    meta = dict(table.schema.metadata)
    doc = json.loads(meta[b"frictionride"])
    record = change(dict(doc["arithmetic"]))
    if record is None:
        del doc["arithmetic"]
    else:
        doc["arithmetic"] = record
    meta[b"frictionride"] = json.dumps(doc).encode()
    pq.write_table(table.replace_schema_metadata(meta), path)
    storage.write_checksum(path)  # as the other installation would have recorded it


def test_every_group_file_records_the_arithmetic_it_was_computed_with(clean_sweep):
    from frictionride.simulation import arithmetic_record

    for path in (clean_sweep / "runs").glob("group-*.parquet"):
        record = folder.check_file(path).arithmetic
        assert record == arithmetic_record()
        for field in ("numpy", "scipy", "numba", "fastmath", "blas", "cpu", "algorithms"):
            assert record[field], field


@pytest.mark.parametrize(
    "change, said",
    [
        (lambda r: {**r, "numpy": "1.26.4"}, "numpy: 1.26.4 -> "),
        (lambda r: {**r, "fastmath": "contract"}, "fastmath: contract -> "),
        (lambda r: {**r, "cpu": "Intel(R) Xeon(R) Platinum 8375C"}, "cpu: Intel(R) Xeon(R)"),
        (lambda r: None, "no arithmetic recorded"),
    ],
)
def test_a_resumed_sweep_recomputes_groups_of_other_arithmetic(
    clean_sweep, tmp_path, capsys, change, said
):
    out = _copy(clean_sweep, tmp_path)
    victim = sorted((out / "runs").glob("group-*.parquet"))[1]
    _record_arithmetic(victim, change)
    code, stdout, err = _main(capsys, "sweep", _spec(tmp_path), "--out", out, "--jobs", 1)
    assert code == 0, err
    assert f"set aside {victim.name} (computed with other arithmetic: " in err and said in err
    assert json.loads(stdout)["groups_run"] == 1  # that group only, computed again
    assert (out / "set_aside" / victim.name).exists()  # kept, not deleted
    pd.testing.assert_frame_equal(_runs(out), _runs(clean_sweep))
    assert (
        folder.check_file(victim).arithmetic
        == folder.check_file(clean_sweep / "runs" / victim.name).arithmetic
    )


def test_a_dask_resume_keeps_groups_from_other_machines_of_the_same_installation(clean_sweep):
    """A Dask cluster's workers are other machines: their groups agree with this one's within
    the cross-machine tolerance, and are kept; another installation's are not."""
    tasks = sweep.plan(spec_mod.parse(tomllib.loads(TWO_GROUPS)))
    other_cpu = {**folder.check_file(next((clean_sweep / "runs").glob("*.parquet"))).arithmetic}
    other_cpu["cpu"] = "another CPU"
    state = folder.inspect(clean_sweep)
    gid = sorted(state.sound)[0]
    state.sound[gid] = dataclasses.replace(state.sound[gid], arithmetic=other_cpu)
    assert gid in sweep.mending_of(tasks, state, same_machine=False).done
    mending = sweep.mending_of(tasks, state, same_machine=True)
    assert gid not in mending.done and "cpu: another CPU -> " in mending.messages()[0]
    state.sound[gid] = dataclasses.replace(
        state.sound[gid], arithmetic={**other_cpu, "scipy": "1.11.0"}
    )
    assert gid not in sweep.mending_of(tasks, state, same_machine=False).done


# ------------------------------------------------------------------------------------------
# whole-file integrity: every file a sweep writes has a checksum of all its bytes beside it


def _flip(path: Path, at: int, xor: int = 0x01) -> None:
    data = bytearray(path.read_bytes())
    data[at] ^= xor
    path.write_bytes(bytes(data))


def _places(data: bytes) -> dict[str, int]:
    """Byte offsets across a group file's structure: its header, its data pages, its footer's
    column metadata and schema, each copy of frictionride's metadata (the Parquet key-value
    entry and the copy inside the serialised Arrow schema), and the footer's length and
    magic."""
    n = len(data)
    footer_start = n - 8 - int.from_bytes(data[-8:-4], "little")
    meta = data.find(b"frictionride")
    arrow = data.find(b"ARROW:schema")
    assert 0 < footer_start < meta < arrow < n, (footer_start, meta, arrow, n)
    places = {
        "header magic": 1,
        "first data page": 4 + 40,
        "last data page": footer_start - 40,
        "column chunk metadata": footer_start + 60,
        "schema column name": data.rfind(b"a_eff_ms2", 0, meta) + 2,
        "metadata JSON parameters": meta + 600,
        "metadata JSON content_sha256": data.find(b"content_sha256") + 30,
        "Arrow schema copy start": arrow + 200,
        "Arrow schema copy middle": (arrow + n) // 2,
        "footer length": n - 7,
        "footer magic": n - 2,
    }
    places.update({f"{pct} % of the file": n * pct // 100 for pct in (15, 30, 50, 70, 90)})
    return places


PLACES = [
    "header magic",
    "first data page",
    "last data page",
    "column chunk metadata",
    "schema column name",
    "metadata JSON parameters",
    "metadata JSON content_sha256",
    "Arrow schema copy start",
    "Arrow schema copy middle",
    "footer length",
    "footer magic",
    *(f"{pct} % of the file" for pct in (15, 30, 50, 70, 90)),
]


@pytest.mark.parametrize("place", PLACES)
def test_one_flipped_byte_anywhere_in_a_group_file_is_caught_and_mended(
    clean_sweep, tmp_path, capsys, place
):
    out = _copy(clean_sweep, tmp_path)
    victim = sorted((out / "runs").glob("group-*.parquet"))[1]
    at = _places(victim.read_bytes())[place]
    _flip(victim, at)
    for command in ("aggregate", "report"):
        line = _refused(capsys, command, out, key="DIR")
        assert victim.name in line and "whole-file checksum" in line and "--repair" in line
    code, stdout, err = _main(capsys, "sweep", "--repair", out, "--jobs", 1)
    assert code == 0, err
    assert f"set aside {victim.name} (damaged" in err
    assert json.loads(stdout)["groups_run"] == 1
    assert (out / folder.SET_ASIDE / victim.name).exists()  # nothing deleted
    assert storage.verify_checksum(victim)  # the recomputed file has its record
    pd.testing.assert_frame_equal(_runs(out), _runs(clean_sweep))


def test_the_places_flipped_are_those_named(clean_sweep):
    """The offsets land where their names say (so that the test above covers the schema,
    the data pages, the footer and each metadata copy)."""
    victim = sorted((clean_sweep / "runs").glob("group-*.parquet"))[1]
    data = victim.read_bytes()
    places = _places(data)
    assert set(places) == set(PLACES) and len(set(places.values())) == len(PLACES)
    assert data[places["header magic"] - 1 : places["header magic"] + 3] == b"PAR1"
    assert data[places["footer magic"] - 2 : places["footer magic"] + 2] == b"PAR1"
    meta = data.find(b"frictionride")
    assert data[places["schema column name"] - 2 :].startswith(b"a_eff_ms2")
    assert meta < places["metadata JSON parameters"] < data.find(b"ARROW:schema")
    # the copy inside the Arrow schema is base64: its decoded bytes hold the same JSON key
    import pyarrow.parquet as pq_

    arrow = pq_.read_metadata(victim).metadata[b"ARROW:schema"]
    assert b"content_sha256" in __import__("base64").b64decode(arrow)


@pytest.mark.parametrize("damage", ["sha256", "record", "json", "other file", "missing bytes"])
def test_a_damaged_checksum_record_makes_its_file_damaged(clean_sweep, tmp_path, capsys, damage):
    out = _copy(clean_sweep, tmp_path)
    victim = sorted((out / "runs").glob("group-*.parquet"))[0]
    side = storage.checksum_path(victim)
    record = json.loads(side.read_text())
    if damage == "sha256":  # the record's own checksum catches a changed digest
        record["sha256"] = "0" * 64
        side.write_text(json.dumps(record))
    elif damage == "record":
        _flip(side, side.read_text().index('"size_bytes"') + 15)
    elif damage == "json":
        side.write_bytes(side.read_bytes()[:40])
    elif damage == "other file":  # a record copied from another group's file
        other = sorted((out / "runs").glob("group-*.parquet"))[1]
        shutil.copy(storage.checksum_path(other), side)
    else:
        victim.write_bytes(victim.read_bytes()[:-1])
    line = _refused(capsys, "aggregate", out, key="DIR")
    assert victim.name in line, line
    assert side.name in line or damage == "missing bytes", line
    if damage in ("sha256", "record"):  # said to be the record's damage, not the file's
        assert "fails its own checksum" in line, line
    code, _, err = _main(capsys, "sweep", "--repair", out, "--jobs", 1)
    assert code == 0 and f"set aside {victim.name} (damaged" in err
    pd.testing.assert_frame_equal(_runs(out), _runs(clean_sweep))


def test_a_damaged_spec_file_is_refused_and_mended_by_a_rerun_with_the_spec(
    clean_sweep, tmp_path, capsys
):
    out = _copy(clean_sweep, tmp_path)
    spec_file = out / folder.SPEC_FILE
    text = spec_file.read_text()
    # a plausible edit that still parses: another speed
    spec_file.write_text(text.replace("[80, 120]", "[80, 121]", 1))
    assert spec_file.read_text() != text
    for command in ("aggregate", "report", "plot"):
        line = _refused(capsys, command, out, key="DIR")
        assert "spec.toml is damaged" in line and "whole-file checksum" in line
    line = _refused(capsys, "sweep", "--repair", out, key="--repair")
    assert "spec.toml is damaged" in line and "--out" in line
    code, stdout, err = _main(capsys, "sweep", _spec(tmp_path), "--out", out, "--jobs", 1)
    assert code == 0, err
    assert "set aside spec.toml (damaged" in err
    assert json.loads(stdout)["groups_run"] == 0
    assert spec_file.read_text() == text and storage.verify_checksum(spec_file)
    assert (out / folder.SET_ASIDE / folder.SPEC_FILE).exists()
    pd.testing.assert_frame_equal(_runs(out), _runs(clean_sweep))


def test_a_damaged_aggregate_is_set_aside_and_made_anew(clean_sweep, tmp_path, capsys):
    out = _copy(clean_sweep, tmp_path)
    surface = out / "surface.parquet"
    clean = pd.read_parquet(surface)
    _flip(surface, surface.stat().st_size // 2)
    code, _, err = _main(capsys, "plot", out, "--out", tmp_path / "figures")
    assert code == 0, err
    assert (out / folder.SET_ASIDE / "surface.parquet").exists()
    assert storage.verify_checksum(surface)
    pd.testing.assert_frame_equal(pd.read_parquet(surface), clean)


def test_a_folder_written_before_whole_file_checksums_is_read_with_a_note(
    clean_sweep, tmp_path, capsys
):
    out = _copy(clean_sweep, tmp_path)
    for side in out.rglob(f"*{storage.CHECKSUM_SUFFIX}"):
        side.unlink()
    code, _, err = _main(capsys, "aggregate", out)
    assert code == 0, err
    assert "note: 4 file(s)" in err and "carry no whole-file checksum" in err
    code, stdout, err = _main(capsys, "sweep", _spec(tmp_path), "--out", out, "--jobs", 1)
    assert code == 0 and json.loads(stdout)["groups_run"] == 0
    assert "carry no whole-file checksum" in err
    assert storage.verify_checksum(out / folder.SPEC_FILE)  # the spec gets its record
    with pytest.warns(FolderNote, match="note: 4 file"):
        sweep.read_runs(out)
    pd.testing.assert_frame_equal(_runs(out, legacy=True), _runs(clean_sweep))


def test_every_file_a_sweep_writes_has_its_checksum_record(clean_sweep):
    written = [clean_sweep / folder.SPEC_FILE, clean_sweep / "surface.parquet"]
    written += [clean_sweep / "optimum.parquet", *(clean_sweep / "runs").glob("group-*")]
    assert len(written) == 7
    for path in written:
        assert storage.verify_checksum(path), path
    # the records stay out of the runs dataset that analysts read
    assert len(pd.read_parquet(clean_sweep / "runs")) == 8


def test_a_damaged_group_with_a_sound_copy_gets_the_copy_back_in_its_place(
    clean_sweep, tmp_path, capsys
):
    """The damaged file is set aside first, then the sound copy restored into its place (the
    other order overwrote the damaged file and then set the restored one aside, leaving the
    group without a file)."""
    out = _copy(clean_sweep, tmp_path)
    victim = sorted((out / "runs").glob("group-*.parquet"))[0]
    shutil.copy(victim, out / "runs" / "copy.parquet")
    _flip(victim, victim.stat().st_size // 2)
    code, stdout, err = _main(capsys, "sweep", "--repair", out, "--jobs", 1)
    assert code == 0, err
    assert f"set aside {victim.name} (damaged" in err
    assert f"restored copy.parquet as {victim.name}" in err
    assert json.loads(stdout)["groups_run"] == 0
    assert (out / folder.SET_ASIDE / victim.name).exists()  # the damaged one, kept
    assert storage.verify_checksum(victim)  # the copy, in place, with its record
    pd.testing.assert_frame_equal(_runs(out), _runs(clean_sweep))


@pytest.mark.parametrize(
    "error",
    [
        ParameterError("run.dt_s", 5e-05, "leaves 3 unsettled steps"),
        spec_mod.SpecError("axes", ["a", 1], "mixes number and word"),
        folder.SweepDirectoryError("--out", "/x", "is a file"),
    ],
    ids=["parameter", "spec", "directory"],
)
def test_a_refusal_crosses_a_process_boundary_as_itself(error):
    """A refusal raised in a loky or Dask worker is pickled to the sweep: it must arrive as
    the same error (the CLI's exit 2), not fail to unpickle into a traceback."""
    import pickle

    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error) and str(back) == str(error)
    assert (back.key, back.value, back.allowed) == (error.key, error.value, error.allowed)
