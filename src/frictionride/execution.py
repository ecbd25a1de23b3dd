"""A sweep's execution: the work items of its groups, and the pools that run them.

One level of parallelism: by default (``backend="threads"``) every work item of every group
runs on one pool of ``jobs`` threads in this process (the kernel releases the GIL, and
computes each run's metrics as it steps). ``loky`` runs groups on processes and ``dask`` on
a Dask cluster, one group per task, one thread each. A run's numbers depend on its inputs
only: not on the backend, the number of workers, or the lanes beside it.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import kernel
from ._watch import watch_parent
from .convolution import rigid
from .parameters import Parameters, resolve
from .planning import GroupTask, group_id, refuse_split_auto_step, run_id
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
    simulate_vehicle,
    time_grid,
    vehicle_numerics,
    wheel_profiles,
)
from .spec import (
    PRESET_AXIS,
    SpecError,
    column_name,
)
from .vehicle import wheel_positions_m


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
        # a vehicle with several wheels couples its wheels through the rail
        runner = run_vehicle_group if isinstance(self.conv, Coupling) else run_group
        return runner(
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
        if group_id(p) != task.shared_id:  # the plan's split of the keys is wrong
            raise RuntimeError(
                f"a run of group {task.shared_id} resolves to group "
                f"{group_id(p)}: frictionride.spec.is_vehicle_key is "
                "out of step with the parameters"
            )
    # run.dt_s = auto: the plan checked every group (_check_auto_steps); a group checks
    # again, from its own resolved runs, before it runs
    refuse_split_auto_step(task.lanes, [p.dt_s for p in params])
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
    ((_, frame),) = thread_pool([task], threads)
    return frame


def thread_pool(tasks, threads: int):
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


def executor(backend: str, jobs: int, scheduler: str | None):
    """``(run, close)``: ``run(tasks)`` yields ``(task, frame)`` as groups complete. Made
    before anything is written: a scheduler that cannot be reached is refused here."""
    if backend in ("threads", "serial"):
        threads = 1 if backend == "serial" else jobs
        return (lambda tasks: thread_pool(tasks, threads)), (lambda: None)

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


#: the vehicle kernel's warm-up run: a few steps of the layout's preset on the rigid track
#: (the kernel is compiled per vehicle shape, whatever the track, the laws and the values)
_WARM_VEHICLE = {"track.model": "rigid", "run.distance_m": 0.5, "run.lead_in_m": 0.0}


def warm_kernel(layouts=("eighth",)) -> float:
    """Load the compiled kernels the vehicle layouts ``layouts`` run on (compiling them on
    the first run after an install): the lanes kernel for the eighth, the vehicle kernel of
    each other layout's shape; seconds."""
    started = time.perf_counter()
    for layout in sorted(set(layouts)):
        if layout == "eighth":
            # through the wrapper a sweep's groups use, so that its argument types are theirs
            lanes = np.zeros((1, len(kernel.LANE_FIELDS)))
            run_lanes(rigid(), lanes, np.zeros(2), 0.0, 1e-4, n_dec=2)
        else:  # each vehicle layout is its preset's
            simulate_vehicle(resolve(layout, _WARM_VEHICLE), series=False)
    return time.perf_counter() - started


def jobs_of(jobs) -> int:
    """Worker count: ``jobs`` (an integer >= 1), or every core for None."""
    if jobs is None:
        return os.cpu_count() or 1
    if isinstance(jobs, bool) or int(jobs) < 1:
        raise SpecError("--jobs", jobs, "must be an integer >= 1")
    return int(jobs)


def capped(jobs: int, backend: str, tasks: list[GroupTask]) -> int:
    """No more workers than work: threads beyond the work items, or processes beyond the
    groups, would idle."""
    if backend in ("threads", "serial"):
        items = sum(-(-t.n_runs // kernel.LANE_WIDTH) for t in tasks)
    else:
        items = len(tasks)
    return min(jobs, max(1, items))
