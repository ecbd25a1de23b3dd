"""Sweeps: a grid of runs, grouped by what the Green's function and the profile depend on.

This module is also callable: ``frictionride.sweep(spec, out=None, jobs=None)`` is
:func:`sweep` (the runs as a DataFrame, in memory or through a folder).

Runs that share every ``run.*``, ``track.*`` and ``irregularity.*`` value form a *group*: g
and r are computed once per group, and the group's vehicles (friction above all) run as
lanes of the kernel, LANE_WIDTH lanes to a work item. Each finished group is written as one
Parquet file, atomically, so an interrupted sweep loses nothing already computed and a rerun
of the same spec resumes.

One level of parallelism: by default (``backend="threads"``) every work item of every group
runs on one pool of ``jobs`` threads in this process (the kernel releases the GIL, and
computes each run's metrics as it steps). ``loky`` runs groups on processes and ``dask`` on
a Dask cluster, one group per task, one thread each. A run's numbers depend on its inputs
only: not on the backend, the number of workers, or the lanes beside it.
"""

from __future__ import annotations

import hashlib
import itertools
import os
import shutil
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import arithmetic, folder, kernel, storage
from ._callable import make_callable
from ._watch import watch_parent
from .convolution import rigid
from .errors import ParameterError, shown
from .parameters import GEOMETRY_KEYS, LaneError, Parameters, auto_dt_s, check_lanes, resolve
from .simulation import (
    Coupling,
    arithmetic_record,
    convolution_for,
    coupling_for,
    green_for,
    numerics_summary,
    profile_for,
    profile_samples,
    profile_summary,
    run_group,
    run_lanes,
    run_vehicle_group,
    time_grid,
    vehicle_numerics,
    wheel_profiles,
)
from .spec import (
    PRESET_AXIS,
    SpecError,
    SweepSpec,
    check_kinds,
    column_name,
    is_lane_axis,
    is_vehicle_key,
    null_column_types,
)
from .vehicle import wheel_positions_m

RUNS = folder.RUNS
SPEC_FILE = folder.SPEC_FILE
#: the largest grid a sweep takes unless told otherwise (``max_runs``, ``--max-runs``)
MAX_RUNS = 1_000_000
#: what one run costs, for the refusal of a grid above the limit: ns per step and run on
#: one core (the benchmark harness measures 16-24 on the machine this was written on) and
#: bytes of its row in a runs file
_NS_PER_STEP = 20.0
_BYTES_PER_ROW = 1500


def _digest(obj: Any) -> str:
    return hashlib.sha256(storage.to_json(obj).encode()).hexdigest()[:16]


def point_preset(preset: str, point: Mapping[str, Any]) -> str:
    """The preset of a grid point: its value of the preset axis, else the spec's ``preset``."""
    return point.get(PRESET_AXIS, preset)


def resolve_point(preset: str, point: Mapping[str, Any]) -> Parameters:
    """A grid point's parameters: ``point`` (the spec's fixed values and the point's axis
    values) applied to the point's own preset (:func:`point_preset`). Every sweep resolves
    its points here."""
    overrides = {k: v for k, v in point.items() if k != PRESET_AXIS}
    return resolve(point_preset(preset, point), overrides)


def run_id(params: Parameters) -> str:
    """A stable id of a run: the hash of its resolved parameters."""
    return _digest(params.to_dict())


def group_id(params: Parameters) -> str:
    """The hash of everything the Green's function and the profile depend on."""
    return _digest({k: v for k, v in params.items() if not is_vehicle_key(k)})


@dataclass(frozen=True)
class GroupTask:
    """One group of a sweep: the runs that share a Green's function and a profile.

    ``overrides`` are the group's own (the spec's fixed values and the group's values of the
    non-vehicle axes); ``lanes`` the vehicle-axis values of each run, the same tuple for every
    group of a spec (so a plan's memory grows with its groups, not with its runs).
    """

    group_id: str
    preset: str  # the spec's; a run of a preset axis has its own in its lane
    overrides: Mapping[str, Any]
    lanes: tuple[Mapping[str, Any], ...]
    axis_keys: tuple[str, ...]  # the spec's axes, in order

    @property
    def n_runs(self) -> int:
        return len(self.lanes)

    def point(self, lane: int) -> dict:
        """The overrides of run ``lane``."""
        return {**self.overrides, **self.lanes[lane]}

    def lane_preset(self, lane: int) -> str:
        """The preset of run ``lane``."""
        return point_preset(self.preset, self.point(lane))

    def axis_values(self, lane: int) -> dict:
        """The axis columns of run ``lane`` and their values."""
        point = self.point(lane)
        return {column_name(k): point[k] for k in self.axis_keys}

    def lane_parameters(self) -> list[Parameters]:
        """Every run's resolved parameters."""
        return [resolve_point(self.preset, self.point(i)) for i in range(len(self.lanes))]

    def subset(self, lanes: slice) -> "GroupTask":
        return replace(self, lanes=self.lanes[lanes])


def check_size(spec: SweepSpec, max_runs: int = MAX_RUNS) -> None:
    """Refuse a grid of more than ``max_runs`` runs, from its axes' lengths alone, with what
    it would take."""
    if isinstance(max_runs, bool) or not isinstance(max_runs, int) or max_runs < 1:
        raise SpecError("--max-runs", max_runs, "must be an integer >= 1")
    n = spec.n_runs
    if n <= max_runs:
        return
    shape = " x ".join(f"{len(v)} ({k})" for k, v in spec.axes.items())
    disk_gb = n * _BYTES_PER_ROW / 1e9
    try:  # the time from the first point's steps, where that point is valid
        first = resolve_point(spec.preset, next(iter(spec.points())))
        steps = first.total_length_m / (first.speed_ms * first.dt_s)
        cost = (
            f" and take about {n * steps * _NS_PER_STEP * 1e-9 / 3600:.3g} CPU-hours (at "
            f"{steps:.3g} steps a run, its first point, and about {_NS_PER_STEP:g} ns per "
            "step)"
        )
    except (ParameterError, ZeroDivisionError):
        cost = ""
    raise SpecError(
        "axes",
        f"{n:.4g} runs",
        f"the grid {shape} has more runs than --max-runs = {max_runs}; it would "
        f"write about {disk_gb:.3g} GB of runs tables{cost}; shrink an axis, or "
        f"pass --max-runs {n} to run it",
    )


def plan(spec: SweepSpec, max_runs: int = MAX_RUNS) -> list[GroupTask]:
    """Validate every grid point and gather the points into groups (in grid order).

    Every point is validated without resolving each one: a point is (group values, vehicle
    values), and the rules split the same way (:func:`frictionride.parameters.check_lanes`):
    each group's values are resolved once with the first vehicle's, each vehicle's once with
    the first group's, and the one rule that couples them, the time step's stability limit,
    is checked between every group's time step and every vehicle's limit."""
    check_size(spec, max_runs)
    group_keys = [k for k in spec.axes if not is_lane_axis(k)]
    lane_keys = [k for k in spec.axes if is_lane_axis(k)]
    lanes = tuple(
        dict(zip(lane_keys, combo))
        for combo in itertools.product(*(spec.axes[k] for k in lane_keys))
    )
    combos = [
        dict(zip(group_keys, combo))
        for combo in itertools.product(*(spec.axes[k] for k in group_keys))
    ]

    def resolved(point: dict) -> Parameters:
        try:
            return resolve_point(spec.preset, point)
        except ParameterError as exc:
            axes = {k: point[k] for k in spec.axes}
            raise SpecError(exc.key, exc.value, f"{exc.allowed} (at grid point {axes})") from None

    first_group = {**spec.fixed, **combos[0]}
    lane_params = [resolved({**first_group, **lane}) for lane in lanes]
    if PRESET_AXIS in spec.axes:
        _check_presets_share_groups(spec, lanes, lane_params)
    ids: dict[str, dict] = {}
    for lane, params in zip(lanes, lane_params):
        rid = run_id(params)
        if rid in ids:
            raise SpecError(
                "axes", lane, f"gives the same runs as {ids[rid]}; axis values must differ"
            )
        ids[rid] = lane
    groups: dict[str, GroupTask] = {}
    group_params = []
    for combo in combos:
        overrides = {**spec.fixed, **combo}
        params = resolved({**overrides, **lanes[0]})
        group_params.append(params)
        gid = group_id(params)
        if gid in groups:  # two axis values that resolve alike (say 80 and 80.0)
            raise SpecError(
                "axes",
                combo,
                f"gives the same runs as {dict(groups[gid].overrides)}; axis values must differ",
            )
        groups[gid] = GroupTask(gid, spec.preset, overrides, lanes, tuple(spec.axes))
    _check_auto_steps(combos, lanes, group_params, lane_params)
    try:
        check_lanes(group_params, lane_params)
    except LaneError as exc:
        resolved({**spec.fixed, **combos[exc.group], **lanes[exc.lane]})
        raise  # resolve must refuse what check_lanes refused
    check_kinds(spec)
    return list(groups.values())


def _check_auto_steps(combos, lanes, group_params, lane_params) -> None:
    """:func:`_refuse_split_auto_step` for every group under ``run.dt_s = auto``, from the
    groups' and the vehicles' resolved values joined (the automatic step reads both), so
    that a group the first one does not stand for is refused before anything runs."""
    if len(lanes) < 2 or not any(g["run.dt_s"] == "auto" for g in group_params):
        return
    lane_values = [p.to_dict() for p in lane_params]
    for combo, g in zip(combos, group_params):
        if g["run.dt_s"] == "auto":
            own = {k: v for k, v in g.items() if not is_vehicle_key(k)}
            _refuse_split_auto_step(
                lanes, [auto_dt_s({**v, **own}) for v in lane_values], f" at grid point {combo}"
            )


def _refuse_split_auto_step(lanes, steps, where: str = "") -> None:
    """Refuse the vehicles ``lanes`` of one group whose automatic steps ``steps`` differ
    (a vehicle axis changing the wheel mass, the contact stiffness, a Stribeck limit): a
    group's runs share one step."""
    for lane, step in zip(lanes, steps):
        if step != steps[0]:
            raise SpecError(
                "run.dt_s",
                "auto",
                f"chooses {steps[0]:g} s for the vehicle {lanes[0]} and {step:g} s "
                f"for {lane}{where}, but a group's runs share one time step: give "
                "run.dt_s a number in [set], or sweep these vehicles in separate "
                "specs",
            )


def _check_presets_share_groups(spec: SweepSpec, lanes, lane_params) -> None:
    """Refuse a preset axis whose presets differ in a key that is not a vehicle key (after
    the spec's fixed values and the group axes): its runs could not share a group."""
    first: dict[str, Parameters] = {}
    for lane, params in zip(lanes, lane_params):
        first.setdefault(lane[PRESET_AXIS], params)
    (name_a, a), *others = first.items()
    for name_b, b in others:
        if group_id(a) == group_id(b):
            continue
        key = next(
            k for k in a if not is_vehicle_key(k) and storage.to_json(a[k]) != storage.to_json(b[k])
        )
        raise SpecError(
            f"axes.{PRESET_AXIS}",
            spec.axes[PRESET_AXIS],
            "presets on one axis must agree on every key that is not a vehicle key "
            "(after [set] and the other axes), because the preset axis is a lane "
            f"axis (the runs of a group share one track and profile); {key} is "
            f"{shown(a[key])} in {name_a!r} and {shown(b[key])} in {name_b!r}: set "
            "it in [set], or sweep the presets in separate specs",
        )


def _numerics_key(params: Parameters) -> tuple:
    """What a group's Green's function and convolution depend on."""
    return tuple(
        (k, v)
        for k, v in params.items()
        if k.startswith("track.")
        or k
        in (
            "run.speed_kmh",
            "run.dt_s",
            "run.convolution",
            "run.convolution_tolerance",
            "run.coupling_tolerance",
            *GEOMETRY_KEYS,
            "run.convolution_quadrature",
            "run.distance_m",
            "run.lead_in_m",
        )
    )


def preflight(tasks: list[GroupTask], progress: bool = False) -> None:
    """Everything a worker could refuse, before any work is written: every distinct Green's
    function and convolution is built (and so cached on disk for the workers; a recursive
    tail that misses its tolerance is refused here) and every distinct profile is made or
    read (a measured profile that cannot be used is refused here)."""
    from tqdm import tqdm

    numerics: dict[tuple, Parameters] = {}
    profiles: dict[tuple, Parameters] = {}
    for task in tasks:
        p0 = resolve_point(task.preset, task.point(0))
        numerics.setdefault(_numerics_key(p0), p0)
        profiles.setdefault(
            tuple(
                (k, v)
                for k, v in p0.items()
                if k.startswith("irregularity.") or k.startswith("run.") or k in GEOMETRY_KEYS
            ),
            p0,
        )
    bar = tqdm(
        total=len(numerics) + len(profiles),
        disable=not progress,
        unit="item",
        desc="Green's functions, fits and profiles",
        dynamic_ncols=True,
        leave=False,
    )
    try:
        for p in numerics.values():
            grid = time_grid(p)
            green = green_for(p)
            conv = convolution_for(p, green, grid.n_steps)
            if p["vehicle.layout"] != "eighth":  # and the wheels' coupling
                coupling_for(p, grid.n_steps, wheel_positions_m(p), green, conv)
            bar.update()
        for p in profiles.values():
            profile_for(p)
            bar.update()
    finally:
        bar.close()


@dataclass(frozen=True)
class PreparedGroup:
    """What a group's runs share, made once: their parameters, the time grid, the
    convolution, the profile under the contact point and the summaries' shared parts."""

    task: GroupTask
    params: list[Parameters]
    grid: Any
    conv: Any
    r: np.ndarray
    v0: float
    profile: Any
    profile_stats: dict
    numerics: dict

    @property
    def chunks(self) -> list[slice]:
        """The group's work items: LANE_WIDTH lanes each (the kernel's chunk), in order."""
        n = len(self.params)
        return [slice(lo, min(lo + kernel.LANE_WIDTH, n)) for lo in range(0, n, kernel.LANE_WIDTH)]

    def run(self, lanes: slice) -> list[dict]:
        """The summaries of the runs ``lanes`` (a work item; GIL-free in the kernel)."""
        if isinstance(self.conv, Coupling):  # a vehicle with several wheels
            return run_vehicle_group(
                self.params[lanes],
                self.grid,
                self.conv,
                self.r,
                self.v0,
                self.profile,
                self.numerics,
                self.profile_stats,
            )
        return run_group(
            self.params[lanes],
            self.grid,
            self.conv,
            self.r,
            self.v0,
            self.profile,
            self.numerics,
            self.profile_stats,
        )

    def frame(self, summaries: list[dict]):
        """The group's runs table from every run's summary, in lane order."""
        import pandas as pd

        rows = [
            _row(self.task, lane, p, summary)
            for lane, (p, summary) in enumerate(zip(self.params, summaries))
        ]
        frame = pd.DataFrame(rows)
        frame.attrs["parameters"] = _Shared(p.to_dict() for p in self.params)
        # recorded where the group is computed (a Dask worker's machine, not the client's)
        frame.attrs["arithmetic"] = arithmetic_record()
        return frame


class _Shared(tuple):
    """The runs' parameters in a runs table's ``attrs``: pandas deep-copies ``attrs`` into
    every frame an operation makes (each column read), which for a group's dozens of
    parameter dicts cost more than its kernel; read-only, so a copy may be itself."""

    def __deepcopy__(self, memo):
        return self


def prepare_group(task: GroupTask) -> PreparedGroup:
    """Resolve a group's runs and make what they share (disk-cached after
    :func:`preflight`)."""
    params = task.lane_parameters()
    for p in params:
        if group_id(p) != task.group_id:  # the plan's split of the keys is wrong
            raise RuntimeError(
                f"a run of group {task.group_id} resolves to group "
                f"{group_id(p)}: frictionride.spec.is_vehicle_key is "
                "out of step with the parameters"
            )
    # run.dt_s = auto: the plan checked every group (_check_auto_steps); a group checks
    # again, from its own resolved runs, before it runs
    _refuse_split_auto_step(task.lanes, [p.dt_s for p in params])
    p0 = params[0]
    grid = time_grid(p0)
    green = green_for(p0)
    profile = profile_for(p0)
    conv = convolution_for(p0, green, grid.n_steps)
    if p0["vehicle.layout"] != "eighth":  # the layout is a group key: every lane's
        positions = wheel_positions_m(p0)
        coupling = coupling_for(p0, grid.n_steps, positions, green, conv)
        r, slopes = wheel_profiles(p0, grid, profile, positions)
        return PreparedGroup(
            task,
            params,
            grid,
            coupling,
            r,
            slopes,
            profile,
            profile_summary(p0, profile),
            vehicle_numerics(p0, grid, green, conv, coupling),
        )
    r, v0 = profile_samples(p0, grid, profile)
    return PreparedGroup(
        task,
        params,
        grid,
        conv,
        r,
        v0,
        profile,
        profile_summary(p0, profile),  # the lanes share the section
        numerics_summary(p0, grid, green, conv),
    )


def compute_group(task: GroupTask, threads: int = 1):
    """Run one group's lanes, its work items on ``threads`` threads; returns its runs table
    (a DataFrame, one row per run, with the runs' resolved parameters in
    ``attrs["parameters"]``)."""
    ((_, frame),) = _thread_pool([task], threads)
    return frame


def _thread_pool(tasks, threads: int):
    """Yield ``(task, frame)`` for every group of ``tasks`` (an iterable, taken lazily),
    every group's work items (:attr:`PreparedGroup.chunks`) run on one pool of ``threads``
    threads: the kernel releases the GIL, and this thread makes the next groups' shared
    parts while the pool runs. At most ``2 threads + 1`` work items wait or run at once, so
    at most that many groups are held (memory: per group its profile, 8 bytes a step; per
    work item LANE_WIDTH filtered accelerations, 8 bytes per 20 steps at the paper's
    rate). Groups are yielded as their last item finishes."""
    from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

    limit = 2 * threads + 1
    pending: dict = {}  # future -> (group, position)
    groups: dict[str, list] = {}  # group id -> [prepared, summaries by item, items left]

    def harvest(block: bool):
        done, _ = (
            wait(list(pending), return_when=FIRST_COMPLETED)
            if block
            else ([f for f in pending if f.done()], None)
        )
        finished = []
        for future in done:
            gid, pos = pending.pop(future)
            entry = groups[gid]
            entry[1][pos] = future.result()  # a worker's error is raised here
            entry[2] -= 1
            if entry[2] == 0:
                finished.append(gid)
        for gid in finished:
            prepared, parts, _ = groups.pop(gid)
            yield prepared.task, prepared.frame([s for part in parts for s in part])

    pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="frictionride")
    try:
        for task in tasks:
            prepared = prepare_group(task)
            chunks = prepared.chunks
            groups[task.group_id] = [prepared, [None] * len(chunks), len(chunks)]
            for pos, lanes in enumerate(chunks):
                while len(pending) >= limit:
                    yield from harvest(block=True)
                pending[pool.submit(prepared.run, lanes)] = (task.group_id, pos)
            yield from harvest(block=False)
        while pending:
            yield from harvest(block=True)
    finally:
        for future in pending:
            future.cancel()
        pool.shutdown(wait=True)  # a running work item finishes (a kernel cannot be stopped)


def _row(task: GroupTask, lane: int, params: Parameters, summary: dict) -> dict:
    row = {"run_id": run_id(params), "group_id": task.group_id}
    row.update(task.axis_values(lane))
    row.setdefault(PRESET_AXIS, task.lane_preset(lane))  # every sweep's runs: filter by it
    for key, value in params.items():
        row.setdefault(column_name(key), value)
    for key, value in summary.items():
        row.setdefault(key, value)
    if params["run.dt_s"] == "auto":  # the column holds the step used (dt_accuracy: how)
        row[column_name("run.dt_s")] = summary["dt_s"]
    return row


group_path = folder.group_path


class SweepDirectoryError(SpecError):
    """The output folder cannot take this sweep."""


def check_out_path(directory: Path, flag: str = "--out") -> None:
    """Refuse a folder path that cannot be made: an existing file, or a file on its way."""
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise SweepDirectoryError(flag, str(directory), "is a file; name a folder for the sweep")
    storage.check_creatable(directory, flag)


def check_directory(spec: SweepSpec, directory: Path, overwrite: bool) -> bool:
    """Refuse a ``directory`` that holds a different spec (unless ``overwrite``) or is not a
    sweep folder, touching nothing; True if it holds a different spec to be replaced."""
    directory = Path(directory)
    check_out_path(directory)
    spec_file = directory / SPEC_FILE
    if spec_file.exists():
        if _spec_file_damaged(spec_file):
            return False  # not trusted, so not compared: prepare_directory sets it aside
        if spec_file.read_text() != spec.to_toml():
            if not overwrite:
                raise SweepDirectoryError(
                    "--out",
                    str(directory),
                    "holds the results of a different sweep spec; choose another folder or "
                    "pass --overwrite to replace them",
                )
            return True
    elif directory.exists() and any(directory.iterdir()) and not overwrite:
        raise SweepDirectoryError(
            "--out",
            str(directory),
            "exists and is not a sweep folder; choose another folder or pass --overwrite",
        )
    return False


def _spec_file_damaged(spec_file: Path) -> str | None:
    """Why ``spec_file`` fails its whole-file checksum or cannot be read as text, or None."""
    try:
        storage.verify_checksum(spec_file)
        spec_file.read_text(encoding="utf-8")
    except storage.DamagedFileError as exc:
        return str(exc)
    except (OSError, ValueError) as exc:
        return f"unreadable: {exc}"
    return None


def prepare_directory(spec: SweepSpec, directory: Path, overwrite: bool) -> list[str]:
    """Create ``directory`` for ``spec``; refuse one that holds a different spec unless
    ``overwrite``, in which case the old runs and aggregates are removed. A ``spec.toml``
    that fails its whole-file checksum is set aside and written anew from ``spec`` (the
    groups are checked against ``spec`` anyway). Returns what it did, as messages."""
    directory = Path(directory)
    done = []
    if check_directory(spec, directory, overwrite):
        shutil.rmtree(directory / RUNS, ignore_errors=True)
        for name in ("surface.parquet", "optimum.parquet"):
            (directory / name).unlink(missing_ok=True)
            storage.checksum_path(directory / name).unlink(missing_ok=True)
    (directory / RUNS).mkdir(parents=True, exist_ok=True)
    spec_file = directory / SPEC_FILE
    damaged = _spec_file_damaged(spec_file) if spec_file.exists() else None
    if damaged:
        folder.set_aside(directory, spec_file)
        done.append(f"set aside {SPEC_FILE} (damaged: {damaged}); written anew from the spec")
    if (
        not spec_file.exists()
        or spec_file.read_text(encoding="utf-8") != spec.to_toml()
        or not storage.checksum_path(spec_file).exists()
    ):
        storage.write_atomically(
            spec_file,
            lambda tmp: Path(tmp).write_text(spec.to_toml(), encoding="utf-8"),
            checksum=True,
        )
    return done


def _write_group(directory: Path, spec: SweepSpec, task: GroupTask, frame) -> Path:
    from . import __version__

    return storage.write_table(
        frame,
        group_path(directory, task.group_id),
        {
            "kind": "sweep_runs",
            "spec_name": spec.name,
            "axes": spec.axis_columns,
            "group_id": task.group_id,
            "package_version": __version__,
            "parameters": frame.attrs.get("parameters", []),
            "arithmetic": frame.attrs.get("arithmetic") or arithmetic_record(),
        },
        null_column_types(spec),
        checksum=True,
    )


def _clear_temporaries(directory: Path, gid: str) -> None:
    """An interrupted write of group ``gid`` leaves a hidden temporary; whoever holds the
    group's claim removes it (another sweep's write in flight holds the claim)."""
    runs = Path(directory) / RUNS
    name = f"{folder.GROUP_PREFIX}{gid}"
    # the file's and its checksum record's (``._group-<id>.parquet.sha256.*.tmp``)
    for pattern in (f".{name}*.tmp", f".{storage.CHECKSUM_PREFIX}{name}*.tmp"):
        for stale in runs.glob(pattern):
            stale.unlink(missing_ok=True)


@dataclass
class Mending:
    """What a sweep does to the files it found in ``runs/`` before it runs."""

    done: set[str]  # groups with a sound file
    restore: list[tuple[Path, Path]]  # a sound stray copy, moved into its place
    set_aside: list[tuple[Path, str]]  # files moved out of runs/, and why

    def messages(self) -> list[str]:
        out = [f"restored {src.name} as {dst.name}" for src, dst in self.restore]
        out += [f"set aside {p.name} ({why})" for p, why in self.set_aside]
        return out


def mending_of(
    tasks: list[GroupTask], state: folder.FolderState, same_machine: bool = True
) -> Mending:
    """Decide, touching nothing, which group files a sweep of ``tasks`` trusts, restores and
    sets aside (into ``DIR/set_aside/``, never deleted; their groups are recomputed).

    A group computed with other arithmetic than this process's (another frictionride,
    library version or compilation contract, or, with ``same_machine``, another CPU or BLAS:
    :func:`frictionride.simulation.arithmetic_record`), or written before groups recorded it,
    is set aside and recomputed, so that a folder never mixes the two silently. A Dask sweep
    passes ``same_machine=False``: its workers' machines are not the client's, and results
    from other machines agree within the cross-machine tolerance, not bit for bit."""
    lanes = {t.group_id: t.n_runs for t in tasks}
    involved = {p for _, paths in state.duplicates for p in paths}
    current = arithmetic_record()
    ignore = () if same_machine else arithmetic.MACHINE_FIELDS

    def other_arithmetic(check) -> str | None:
        changed = arithmetic.differences(check.arithmetic, current, ignore)
        return f"computed with other arithmetic: {'; '.join(changed)}" if changed else None

    done: set[str] = set()
    aside: list[tuple[Path, str]] = [(c.path, f"damaged: {c.problem}") for c in state.damaged]
    for gid, check in state.sound.items():
        if check.path in involved:
            aside.append((check.path, "shares run_ids with another group file"))
        elif gid not in lanes:
            aside.append((check.path, "not a group of this spec"))
        elif check.n_rows != lanes[gid]:
            aside.append((check.path, f"holds {check.n_rows} runs of the group's {lanes[gid]}"))
        elif other_arithmetic(check):
            aside.append((check.path, other_arithmetic(check)))
        else:
            done.add(gid)
    restore = []
    for check in state.strays:
        gid = check.group_id
        if (
            gid in lanes
            and gid not in done
            and check.n_rows == lanes[gid]
            and check.path not in involved
            and not other_arithmetic(check)
        ):
            restore.append((check.path, group_path(state.directory, gid)))
            done.add(gid)
        else:
            aside.append((check.path, f"a stray copy: {check.problem}"))
    return Mending(done, restore, aside)


def _apply(directory: Path, mending: Mending) -> None:
    for src, dst in mending.restore:
        # a restored copy passed its own content checksum (and its whole-file one, if it
        # had one); its record names the file, so it is made anew under the file's new name
        os.replace(src, dst)
        storage.checksum_path(src).unlink(missing_ok=True)
        storage.write_checksum(dst)
    for path, _ in mending.set_aside:
        folder.set_aside(directory, path)


def _sound_group(directory: Path, task: GroupTask) -> bool:
    path = group_path(directory, task.group_id)
    if not path.exists():
        return False
    check = folder.check_file(path)
    return check.sound and check.n_rows == task.n_runs


# -------------------------------------------------------------------------------------------
# Executors


def _task_result(task: GroupTask, threads: int, parent_pid: int | None = None):
    if parent_pid is not None:
        watch_parent(parent_pid)
    return task, compute_group(task, threads=threads)


#: ``--backend`` values: ``threads``, one process with one pool of threads over every work
#: item of every group (the default); ``serial``, the same on one thread; ``loky``, a pool
#: of processes, a group each, one thread each; ``dask``, a Dask cluster, a group per task.
BACKENDS = ("threads", "serial", "loky", "dask")


def _executor(backend: str, jobs: int, scheduler: str | None):
    """``(run, close)``: ``run(tasks)`` yields ``(task, frame)`` as groups complete. Made
    before anything is written: a scheduler that cannot be reached is refused here."""
    if backend in ("threads", "serial"):
        threads = 1 if backend == "serial" else jobs
        return (lambda tasks: _thread_pool(tasks, threads)), (lambda: None)

    from joblib import Parallel, delayed, parallel_config

    parent = os.getpid()
    if backend == "loky":

        def run(tasks):
            # each worker watches this process from its start (the initializer), not from its
            # first task: a worker still importing when the sweep is killed exits too
            with parallel_config(backend="loky", initializer=watch_parent, initargs=(parent,)):
                par = Parallel(n_jobs=jobs, return_as="generator_unordered")
                yield from par(delayed(_task_result)(task, 1) for task in tasks)

        return run, (lambda: None)

    if backend == "dask":
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise SpecError(
                "--backend", "dask", "needs dask[distributed]: pip install 'frictionride[dask]'"
            ) from None
        if scheduler:
            try:
                client = Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError) as exc:
                reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise SpecError(
                    "--scheduler",
                    scheduler,
                    f"cannot be reached within {SCHEDULER_TIMEOUT_S} s ({reason}); "
                    "give the address of a running Dask scheduler, such as "
                    "tcp://host:8786, or leave --scheduler out for a local "
                    "cluster",
                ) from None
            cluster = None
            watch = None  # workers on other machines cannot watch this process
        else:
            cluster = LocalCluster(
                n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = Client(cluster)
            watch = parent

        def run(tasks):
            with parallel_config(backend="dask"):
                par = Parallel(n_jobs=-1, return_as="generator_unordered")
                yield from par(delayed(_task_result)(task, 1, watch) for task in tasks)

        def close():
            client.close()
            if cluster is not None:
                cluster.close()

        return run, close
    raise SpecError("--backend", backend, f"must be one of {', '.join(BACKENDS)}")


#: seconds to reach a Dask scheduler given by address before the sweep is refused
SCHEDULER_TIMEOUT_S = 10


def _warm_kernel() -> float:
    """Load the compiled kernel (compiling it on the first run after an install); seconds."""
    started = time.perf_counter()
    # through the wrapper a sweep's groups use, so that its argument types are theirs
    run_lanes(rigid(), np.zeros((1, len(kernel.LANE_FIELDS))), np.zeros(2), 0.0, 1e-4, n_dec=2)
    return time.perf_counter() - started


@dataclass
class SweepReport:
    directory: Path
    groups_total: int
    groups_skipped: int
    runs_total: int
    elapsed_s: float
    groups_mended: int = 0
    groups_by_others: int = 0

    def as_dict(self) -> dict:
        return {
            "directory": str(self.directory),
            "groups_total": self.groups_total,
            "groups_skipped": self.groups_skipped,
            "groups_run": self.groups_total - self.groups_skipped - self.groups_by_others,
            "groups_by_other_sweeps": self.groups_by_others,
            "groups_set_aside_or_restored": self.groups_mended,
            "runs_total": self.runs_total,
            "elapsed_s": self.elapsed_s,
        }


def _jobs(jobs) -> int:
    """Worker count: ``jobs`` (an integer >= 1), or every core for None."""
    if jobs is None:
        return os.cpu_count() or 1
    if isinstance(jobs, bool) or int(jobs) < 1:
        raise SpecError("--jobs", jobs, "must be an integer >= 1")
    return int(jobs)


def _capped(jobs: int, backend: str, tasks: list[GroupTask]) -> int:
    """No more workers than work: threads beyond the work items, or processes beyond the
    groups, would idle."""
    if backend in ("threads", "serial"):
        items = sum(-(-t.n_runs // kernel.LANE_WIDTH) for t in tasks)
    else:
        items = len(tasks)
    return min(jobs, max(1, items))


def run_sweep(
    spec: SweepSpec,
    directory: str | Path,
    *,
    jobs: int | None = None,
    backend: str = "threads",
    scheduler: str | None = None,
    overwrite: bool = False,
    progress: bool = True,
    aggregate: bool = True,
    max_runs: int = MAX_RUNS,
) -> SweepReport:
    """Run every group of ``spec`` not yet soundly in ``directory`` and aggregate the result.

    Before anything is written: the grid's size is checked (``max_runs``), every point is
    validated, every Green's function, fit and profile is made, and a Dask scheduler is
    reached. Then the folder is mended (damaged group files set aside and recomputed, stray
    copies set aside or restored) and the missing groups run, each claimed by an advisory
    lock so that a second sweep of the same folder computes other groups, or waits.
    """
    from tqdm import tqdm

    started = time.perf_counter()
    directory = Path(directory)
    say = (
        (lambda text: print(f"frictionride: {text}", file=sys.stderr, flush=True))
        if progress
        else (lambda text: None)
    )
    jobs = _jobs(jobs)
    check_out_path(directory)
    tasks = plan(spec, max_runs)  # validates every point before anything is written
    replaced = check_directory(spec, directory, overwrite)
    state = folder.FolderState(directory) if replaced else folder.inspect(directory)
    mending = mending_of(tasks, state, same_machine=backend != "dask")
    pending = [t for t in tasks if t.group_id not in mending.done]
    jobs = _capped(jobs, backend, pending)
    # a Dask scheduler is reached first, then the numerics are made: both can refuse
    run, close = _executor(backend, jobs, scheduler) if pending else (None, lambda: None)
    try:
        say(f"{spec.n_runs} runs in {len(tasks)} groups; {len(pending)} groups to run")
        preflight(pending, progress)
        for text in prepare_directory(spec, directory, overwrite):
            say(text)
        _apply(directory, mending)
        for text in mending.messages() + state.notes():
            say(text)
        if pending:
            say(
                "loading the compiled kernel (compiling it the first time, which takes a "
                "minute or so) ..."
            )
            say(f"kernel ready in {_warm_kernel():.1f} s")
        skipped = len(tasks) - len(pending)
        if skipped:
            say(f"resuming: {skipped} of {len(tasks)} groups already written")
        bar = tqdm(
            total=spec.n_runs,
            initial=spec.n_runs - sum(t.n_runs for t in pending),
            unit="run",
            disable=not progress,
            desc=f"{spec.name}: runs",
            dynamic_ncols=True,
        )
        by_others = 0
        try:
            todo = pending
            while todo:
                held: dict[str, folder.GroupLock] = {}
                deferred: list[GroupTask] = []

                def claimed(tasks_):
                    nonlocal by_others
                    for task in tasks_:
                        lock = folder.GroupLock(directory, task.group_id)
                        if not lock.acquire():
                            deferred.append(task)  # another sweep is computing it
                            continue
                        if _sound_group(directory, task):  # another sweep has written it
                            lock.release()
                            by_others += 1
                            bar.update(task.n_runs)
                            continue
                        _clear_temporaries(directory, task.group_id)
                        held[task.group_id] = lock
                        yield task

                try:
                    for task, frame in run(claimed(todo)):
                        _write_group(directory, spec, task, frame)
                        held.pop(task.group_id).release(done=True)
                        bar.update(task.n_runs)
                finally:
                    for lock in held.values():
                        lock.release()
                todo = []
                if deferred:
                    bar.write(
                        f"frictionride: waiting for {len(deferred)} groups another sweep "
                        "of this folder is computing",
                        file=sys.stderr,
                    )
                for task in deferred:
                    lock = folder.GroupLock(directory, task.group_id)
                    lock.acquire(blocking=True)
                    lock.release()
                    if _sound_group(directory, task):
                        by_others += 1
                        bar.update(task.n_runs)
                    else:
                        todo.append(task)  # the other sweep stopped before writing it
        finally:
            bar.close()
    finally:
        close()
    if aggregate:
        from .aggregate import write_aggregates

        write_aggregates(directory, spec.axis_columns)
    return SweepReport(
        directory,
        len(tasks),
        len(tasks) - len(pending),
        spec.n_runs,
        time.perf_counter() - started,
        len(mending.restore) + len(mending.set_aside),
        by_others,
    )


def load_spec(spec) -> SweepSpec:
    """A :class:`SweepSpec` from a TOML file's path, a spec document (the dict a TOML file
    parses to), or a SweepSpec (returned as it is)."""
    from . import spec as spec_mod

    if isinstance(spec, SweepSpec):
        return spec
    if isinstance(spec, Mapping):
        return spec_mod.parse(spec)
    if isinstance(spec, (str, os.PathLike)):
        return spec_mod.load(spec)
    raise SpecError(
        "spec",
        type(spec).__name__,
        "must be a SweepSpec, a spec document (dict) or the path of a TOML file",
    )


def sweep(
    spec,
    out: str | Path | None = None,
    jobs: int | None = None,
    *,
    backend: str = "threads",
    scheduler: str | None = None,
    progress: bool = False,
    max_runs: int = MAX_RUNS,
    overwrite: bool = False,
):
    """Run a sweep and return its runs table (a DataFrame sorted by the spec's axes).

    ``spec``: what :func:`load_spec` takes. With ``out``, the sweep runs into that folder
    exactly as ``frictionride sweep SPEC --out OUT`` does (resuming, mending, aggregates
    written) and the table is the folder's; without, nothing is written and the table is
    the same one, built in memory (the same Arrow conversion as a group file's round trip).
    """
    spec = load_spec(spec)
    if out is not None:
        run_sweep(
            spec,
            out,
            jobs=jobs,
            backend=backend,
            scheduler=scheduler,
            overwrite=overwrite,
            progress=progress,
            max_runs=max_runs,
        )
        return read_runs(out)
    jobs = _jobs(jobs)
    tasks = plan(spec, max_runs)
    jobs = _capped(jobs, backend, tasks)
    run, close = _executor(backend, jobs, scheduler)
    tables = {}
    try:
        preflight(tasks, progress)
        for task, frame in run(tasks):
            tables[task.group_id] = storage.arrow_table(frame, null_column_types(spec))
    finally:
        close()
    from .aggregate import runs_frame

    return runs_frame(tables).sort_values(spec.axis_columns).reset_index(drop=True)


def read_runs(directory: str | Path):
    """The runs table of a sweep folder (every finished group), sorted by the spec's axes."""
    from .aggregate import read_runs as read_all, runs_axes

    frame = read_all(directory)
    axes = runs_axes(directory)
    return frame.sort_values(axes).reset_index(drop=True) if axes else frame


def load_axes(directory: str | Path) -> list[str]:
    """The axis columns of the sweep in ``directory`` (from its spec, checked against its
    whole-file checksum first)."""
    from .spec import load

    folder.verify_plain(directory, SPEC_FILE)
    return load(Path(directory) / SPEC_FILE).axis_columns


make_callable(__name__, sweep)
