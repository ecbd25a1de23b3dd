"""Sweeps: a grid of runs, grouped by what the Green's function and the profile depend on.

Runs that share every ``run.*``, ``track.*`` and ``irregularity.*`` value form a *group*: g
and r are computed once per group, and the group's vehicles (friction above all) run as
lanes of one parallel numba call. Groups are spread over processes (joblib) or a Dask
cluster; each finished group is written as one Parquet file, atomically, so an interrupted
sweep loses nothing already computed and a rerun of the same spec resumes.

One level of parallelism at a time: with one process, the lanes use all of numba's threads;
with several processes (or Dask workers), each uses one thread.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import kernel, storage
from .parameters import Parameters
from .simulation import (convolution_for, green_for, lane_vehicle, numerics_summary, profile_for,
                         profile_samples, profile_summary, summary_of, time_grid)
from .spec import SpecError, SweepSpec, column_name, is_vehicle_key, resolve_points

RUNS = "runs"
SPEC_FILE = "spec.toml"
#: lanes run by one kernel call; bounds the memory of a group to LANE_BATCH * steps * 17
#: bytes (the run's car body acceleration, contact force and stick flag of each lane)
LANE_BATCH = 16
_NO_SERIES = np.empty((kernel.N_SERIES, 0))


def _digest(obj: Any) -> str:
    return hashlib.sha256(storage.to_json(obj).encode()).hexdigest()[:16]


def run_id(params: Parameters) -> str:
    """A stable id of a run: the hash of its resolved parameters."""
    return _digest(params.to_dict())


def group_id(params: Parameters) -> str:
    """The hash of everything the Green's function and the profile depend on."""
    return _digest({k: v for k, v in params.items() if not is_vehicle_key(k)})


@dataclass(frozen=True)
class GroupTask:
    """The runs of one group: their parameters (plain dicts) and axis values."""

    group_id: str
    parameters: tuple[dict, ...]
    axis_values: tuple[dict, ...]


def plan(spec: SweepSpec) -> list[GroupTask]:
    """Validate every grid point and gather the points into groups (in grid order)."""
    groups: dict[str, list] = {}
    for point, params in resolve_points(spec):
        axes = {column_name(k): point[k] for k in spec.axes}
        groups.setdefault(group_id(params), []).append((params.to_dict(), axes))
    return [GroupTask(gid, tuple(p for p, _ in lanes), tuple(a for _, a in lanes))
            for gid, lanes in groups.items()]


def _numerics_key(params: Parameters) -> tuple:
    """What a group's Green's function and convolution depend on."""
    return tuple((k, v) for k, v in params.items()
                 if k.startswith("track.") or k in ("run.speed_kmh", "run.dt_s", "run.convolution",
                                                    "run.convolution_tolerance",
                                                    "run.convolution_quadrature",
                                                    "run.distance_m", "run.lead_in_m"))


def preflight(tasks: list[GroupTask], progress: bool = False) -> None:
    """Everything a worker could refuse, before any work is written: every distinct Green's
    function and convolution is built (and so cached on disk for the workers; a recursive
    tail that misses its tolerance is refused here) and every distinct profile is made or
    read (a measured profile that cannot be used is refused here)."""
    from tqdm import tqdm

    numerics: dict[tuple, Parameters] = {}
    profiles: dict[tuple, Parameters] = {}
    for task in tasks:
        p0 = Parameters(task.parameters[0])
        numerics.setdefault(_numerics_key(p0), p0)
        profiles.setdefault(tuple((k, v) for k, v in p0.items()
                                  if k.startswith("irregularity.") or k.startswith("run.")), p0)
    bar = tqdm(total=len(numerics) + len(profiles), disable=not progress, unit="item",
               desc="Green's functions, fits and profiles", dynamic_ncols=True, leave=False)
    try:
        for p in numerics.values():
            grid = time_grid(p)
            convolution_for(p, green_for(p), grid.n_steps)
            bar.update()
        for p in profiles.values():
            profile_for(p)
            bar.update()
    finally:
        bar.close()


def compute_group(task: GroupTask, threads: int | None = None):
    """Run one group's lanes; returns its runs table (a DataFrame, one row per run)."""
    import numba
    import pandas as pd

    previous = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    try:
        params = [Parameters(d) for d in task.parameters]
        p0 = params[0]
        grid = time_grid(p0)
        green = green_for(p0)
        profile = profile_for(p0)
        r, v0 = profile_samples(p0, grid, profile)
        conv = convolution_for(p0, green, grid.n_steps)
        vehicle = np.array([lane_vehicle(p) for p in params], dtype=np.float64)
        stats = profile_summary(p0, profile)  # the lanes share the profile and the section
        numerics = numerics_summary(p0, grid, green, conv)
        n_all = grid.n_steps + 1
        rows = []
        for start in range(0, len(params), LANE_BATCH):
            stop = min(start + LANE_BATCH, len(params))
            # the whole run: the metrics take the section, the Wb filter settles on the lead-in
            ac = np.empty((stop - start, n_all))
            stick = np.empty((stop - start, n_all), dtype=np.uint8)
            dq = np.empty((stop - start, n_all))
            a2 = np.empty(stop - start)
            kernel.run_lanes(conv.head, conv.c0, conv.poles, conv.residues, r, v0, 0.0,
                             np.ascontiguousarray(vehicle[start:stop]),
                             p0["run.dt_s"], grid.n_lead, ac, stick, dq, a2, _NO_SERIES)
            for j, lane in enumerate(range(start, stop)):
                summary = summary_of(params[lane], grid, ac[j], stick[j], dq[j], profile,
                                     numerics, stats, float(a2[j]))
                rows.append(_row(task, lane, params[lane], summary))
        return pd.DataFrame(rows)
    finally:
        numba.set_num_threads(previous)


def _row(task: GroupTask, lane: int, params: Parameters, summary: dict) -> dict:
    row = {"run_id": run_id(params), "group_id": task.group_id}
    row.update(task.axis_values[lane])
    for key, value in params.items():
        row.setdefault(column_name(key), value)
    for key, value in summary.items():
        row.setdefault(key, value)
    return row


def group_path(directory: Path, gid: str) -> Path:
    return Path(directory) / RUNS / f"group-{gid}.parquet"


class SweepDirectoryError(SpecError):
    """The output folder holds another sweep."""


def check_directory(spec: SweepSpec, directory: Path, overwrite: bool) -> bool:
    """Refuse a ``directory`` that holds a different spec (unless ``overwrite``) or is not a
    sweep folder, touching nothing; True if it holds a different spec to be replaced."""
    directory = Path(directory)
    spec_file = directory / SPEC_FILE
    if spec_file.exists():
        if spec_file.read_text() != spec.to_toml():
            if not overwrite:
                raise SweepDirectoryError(
                    "--out", str(directory),
                    "holds the results of a different sweep spec; choose another folder or "
                    "pass --overwrite to replace them")
            return True
    elif directory.exists() and any(directory.iterdir()) and not overwrite:
        raise SweepDirectoryError("--out", str(directory),
                                  "exists and is not a sweep folder; choose another folder or "
                                  "pass --overwrite")
    return False


def prepare_directory(spec: SweepSpec, directory: Path, overwrite: bool) -> None:
    """Create ``directory`` for ``spec``; refuse one that holds a different spec unless
    ``overwrite``, in which case the old runs and aggregates are removed."""
    directory = Path(directory)
    spec_file = directory / SPEC_FILE
    text = spec.to_toml()
    if check_directory(spec, directory, overwrite):
        shutil.rmtree(directory / RUNS, ignore_errors=True)
        for name in ("surface.parquet", "optimum.parquet"):
            (directory / name).unlink(missing_ok=True)
    (directory / RUNS).mkdir(parents=True, exist_ok=True)
    # temp files of an interrupted write are hidden (dot-prefixed) and never read; clear them
    for stale in (directory / RUNS).glob(".*.tmp"):
        stale.unlink(missing_ok=True)
    tmp = directory / f".{SPEC_FILE}.tmp"
    tmp.write_text(text)
    os.replace(tmp, spec_file)


def _write_group(directory: Path, spec: SweepSpec, task: GroupTask, frame) -> Path:
    from . import __version__

    return storage.write_table(frame, group_path(directory, task.group_id), {
        "kind": "sweep_runs",
        "spec_name": spec.name,
        "axes": spec.axis_columns,
        "group_id": task.group_id,
        "package_version": __version__,
        "parameters": list(task.parameters),
    })


def _executor(backend: str, jobs: int, scheduler: str | None):
    """An iterator factory over finished groups: ``(task, frame)`` as they complete."""
    if backend == "serial" or (backend == "loky" and jobs == 1):
        def run(tasks):
            for task in tasks:
                yield task, compute_group(task)
        return run, (lambda: None)

    from joblib import Parallel, delayed, parallel_config

    if backend == "loky":
        def run(tasks):
            par = Parallel(n_jobs=jobs, return_as="generator_unordered")
            yield from par(delayed(_task_result)(task, 1) for task in tasks)
        return run, (lambda: None)

    if backend == "dask":
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise SpecError("--backend", "dask", "needs dask[distributed]: "
                            "pip install 'frictionride[dask]'") from None
        if scheduler:
            client = Client(scheduler)
            cluster = None
        else:
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)

        def run(tasks):
            with parallel_config(backend="dask"):
                par = Parallel(n_jobs=-1, return_as="generator_unordered")
                yield from par(delayed(_task_result)(task, 1) for task in tasks)

        def close():
            client.close()
            if cluster is not None:
                cluster.close()
        return run, close
    raise SpecError("--backend", backend, "must be one of loky, dask, serial")


def _task_result(task: GroupTask, threads: int):
    return task, compute_group(task, threads=threads)


@dataclass
class SweepReport:
    directory: Path
    groups_total: int
    groups_skipped: int
    runs_total: int
    elapsed_s: float

    def as_dict(self) -> dict:
        return {"directory": str(self.directory), "groups_total": self.groups_total,
                "groups_skipped": self.groups_skipped, "groups_run":
                    self.groups_total - self.groups_skipped, "runs_total": self.runs_total,
                "elapsed_s": self.elapsed_s}


def run_sweep(spec: SweepSpec, directory: str | Path, *, jobs: int | None = None,
              backend: str = "loky", scheduler: str | None = None, overwrite: bool = False,
              progress: bool = True, aggregate: bool = True) -> SweepReport:
    """Run every group of ``spec`` not yet in ``directory`` and aggregate the result."""
    from tqdm import tqdm

    started = time.perf_counter()
    directory = Path(directory)
    if jobs is not None and (isinstance(jobs, bool) or int(jobs) < 1):
        raise SpecError("--jobs", jobs, "must be an integer >= 1")
    jobs = int(jobs) if jobs is not None else (os.cpu_count() or 1)
    tasks = plan(spec)  # validates every point before anything is written
    replaced = check_directory(spec, directory, overwrite)
    pending = [t for t in tasks
               if replaced or not group_path(directory, t.group_id).exists()]
    preflight(pending, progress)  # what only the numerics can refuse, before anything is written
    prepare_directory(spec, directory, overwrite)
    skipped = len(tasks) - len(pending)
    runs_done = sum(len(t.parameters) for t in tasks) - sum(len(t.parameters) for t in pending)
    bar = tqdm(total=spec.n_runs, initial=runs_done, unit="run", disable=not progress,
               desc=spec.name, dynamic_ncols=True)
    if skipped and progress:
        bar.write(f"resuming: {skipped} of {len(tasks)} groups already written", file=sys.stderr)
    jobs = min(jobs, max(1, len(pending)))
    run, close = _executor(backend, jobs, scheduler)
    try:
        for task, frame in run(pending):
            _write_group(directory, spec, task, frame)
            bar.update(len(task.parameters))
    finally:
        bar.close()
        close()
    if aggregate:
        from .aggregate import write_aggregates

        write_aggregates(directory, spec.axis_columns)
    return SweepReport(directory, len(tasks), skipped, spec.n_runs,
                       time.perf_counter() - started)


def read_runs(directory: str | Path):
    """The runs table of a sweep folder (every finished group), sorted by the spec's axes."""
    from .aggregate import read_runs as read_all, runs_axes

    frame = read_all(directory)
    axes = runs_axes(directory)
    return frame.sort_values(axes).reset_index(drop=True) if axes else frame


def load_axes(directory: str | Path) -> list[str]:
    """The axis columns of the sweep in ``directory`` (from its spec)."""
    from .spec import load

    return load(Path(directory) / SPEC_FILE).axis_columns
