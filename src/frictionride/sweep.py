"""Sweeps: the orchestration of a grid of runs, from its spec to its folder.

This module is also callable: ``frictionride.sweep(spec, out=None, jobs=None)`` is
:func:`sweep` (the runs as a DataFrame, in memory or through a folder).

:func:`run_sweep` reads as the three rooms it joins: :mod:`frictionride.planning` turns the
spec into groups of runs and refuses what cannot run before anything is written;
:mod:`frictionride.folder` checks and mends what the folder already holds and writes each
finished group as one file, atomically, so an interrupted sweep loses nothing already
computed and a rerun of the same spec resumes; :mod:`frictionride.execution` runs the
groups' work items on a pool of threads, processes or a Dask cluster. A run's numbers
depend on its inputs only: not on the backend, the number of workers, the lanes beside it,
or whether the sweep was resumed.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

from . import execution, folder, storage
from ._callable import make_callable
from .execution import (  # noqa: F401  (the sweep's API, as before the split)
    BACKENDS,
    SCHEDULER_TIMEOUT_S,
    PreparedGroup,
    compute_group,
    prepare_group,
)
from .folder import Mending
from .planning import (  # noqa: F401  (the sweep's API, as before the split)
    MAX_RUNS,
    GroupTask,
    check_size,
    group_id,
    plan,
    preflight,
    resolve_point,
    run_id,
)
from .simulation import arithmetic_record
from .spec import SpecError, SweepSpec, null_column_types

RUNS = folder.RUNS
SPEC_FILE = folder.SPEC_FILE
group_path = folder.group_path


@dataclass
class SweepReport:
    directory: Path
    groups_total: int
    groups_skipped: int
    runs_total: int
    elapsed_s: float
    groups_mended: int = 0
    groups_by_others: int = 0
    adaptive: dict | None = None

    def as_dict(self) -> dict:
        out = {
            "directory": str(self.directory),
            "groups_total": self.groups_total,
            "groups_skipped": self.groups_skipped,
            "groups_run": self.groups_total - self.groups_skipped - self.groups_by_others,
            "groups_by_other_sweeps": self.groups_by_others,
            "groups_set_aside_or_restored": self.groups_mended,
            "runs_total": self.runs_total,
            "elapsed_s": self.elapsed_s,
        }
        if self.adaptive is not None:
            out["adaptive"] = self.adaptive
        return out


def mending_of(
    tasks: list[GroupTask], state: folder.FolderState, same_machine: bool = True
) -> Mending:
    """:func:`frictionride.folder.mending_of` for a sweep of ``tasks``, against this
    process's arithmetic (:func:`frictionride.simulation.arithmetic_record`)."""
    lanes = {t.group_id: t.n_runs for t in tasks}
    return folder.mending_of(lanes, state, arithmetic_record(), same_machine)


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
    target_ci_kn: float | None = None,
    budget_runs: int | None = None,
) -> SweepReport:
    """Run every group of ``spec`` not yet soundly in ``directory`` and aggregate the result.

    An adaptive spec (an ``[adaptive]`` table, or ``target_ci_kn``) runs in rounds until
    every point's optimum is known to ``target_ci_kn`` (:mod:`frictionride.adaptive`);
    ``budget_runs`` bounds the runs it may take.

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
    jobs = execution.jobs_of(jobs)
    spec = with_adaptive(spec, target_ci_kn, budget_runs)
    if spec.adaptive is not None:
        return _run_adaptive(
            spec,
            directory,
            jobs=jobs,
            backend=backend,
            scheduler=scheduler,
            overwrite=overwrite,
            progress=progress,
            aggregate=aggregate,
            max_runs=max_runs,
            say=say,
        )
    folder.check_out_path(directory)
    tasks = plan(spec, max_runs)  # validates every point before anything is written
    replaced = folder.check_directory(spec, directory, overwrite)
    state, mending, written = _folder_state(directory, tasks, replaced, backend)
    pending = [t for t in tasks if t.group_id not in mending.done]
    jobs = execution.capped(jobs, backend, pending)
    # a Dask scheduler is reached first, then the numerics are made: both can refuse
    run, close = execution.executor(backend, jobs, scheduler) if pending else (None, lambda: None)
    try:
        say(f"{spec.n_runs} runs in {len(tasks)} groups; {len(pending)} groups to run")
        preflight(pending, progress)
        for text in folder.prepare_directory(spec, directory, overwrite):
            say(text)
        folder.apply_mending(directory, mending)
        for text in mending.messages() + state.notes():
            say(text)
        if pending:
            say(
                "loading the compiled kernel (compiling it the first time, which takes a "
                "minute or so) ..."
            )
            layouts = {resolve_point(t.preset, t.point(0))["vehicle.layout"] for t in pending}
            say(f"kernel ready in {execution.warm_kernel(layouts):.1f} s")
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
        try:
            by_others = _compute(directory, spec, pending, run, written, bar)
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


def _folder_state(directory: Path, tasks: list[GroupTask], replaced: bool, backend: str):
    """What ``directory`` holds for a sweep of ``tasks``: its verified state, the mending of
    it, and ``written(task)``, whether a task's group is soundly written (a group another
    sweep of this folder writes meanwhile counts only if its arithmetic is this sweep's, as
    the mending's files do)."""
    state = folder.FolderState(directory) if replaced else folder.inspect(directory)
    same_machine = backend != "dask"
    mending = mending_of(tasks, state, same_machine)
    current = arithmetic_record()

    def written(task) -> bool:
        return folder.sound_group(directory, task.group_id, task.n_runs, current, same_machine)

    return state, mending, written


def _compute(directory: Path, spec: SweepSpec, todo, run, written, bar) -> int:
    """Compute the groups ``todo`` into ``directory``, each claimed by its lock and written
    as it completes; returns how many another sweep of the folder wrote meanwhile."""
    by_others = 0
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
                if written(task):  # another sweep has written it
                    lock.release()
                    by_others += 1
                    bar.update(task.n_runs)
                    continue
                folder.clear_temporaries(directory, task.group_id)
                stale = folder.group_path(directory, task.group_id)
                if stale.exists():  # unsound, or of other arithmetic: kept aside
                    folder.set_aside(directory, stale)
                    bar.write(
                        f"frictionride: set aside {stale.name} (written meanwhile, not trusted)",
                        file=sys.stderr,
                    )
                held[task.group_id] = lock
                yield task

        try:
            for task, frame in run(claimed(todo)):
                folder.write_group(directory, spec, task.group_id, frame)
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
            if written(task):
                by_others += 1
                bar.update(task.n_runs)
            else:
                todo.append(task)  # the other sweep stopped before writing it
    return by_others


def _run_adaptive(
    spec: SweepSpec,
    directory: Path,
    *,
    jobs: int,
    backend: str,
    scheduler: str | None,
    overwrite: bool,
    progress: bool,
    aggregate: bool,
    max_runs: int,
    say,
) -> SweepReport:
    """:func:`run_sweep` of an adaptive spec: round 0 the spec's grid, then the rounds
    :func:`frictionride.adaptive.run_rounds` decides, each recorded in the folder's spec
    before its groups run, each group an ordinary group file of the folder. A resumed sweep
    runs what its recorded rounds miss, and goes on deciding from there."""
    from tqdm import tqdm

    from . import adaptive
    from .aggregate import runs_frame

    started = time.perf_counter()
    folder.check_out_path(directory)
    tasks0 = plan(spec, max_runs)
    replaced = folder.check_directory(spec, directory, overwrite)
    if not replaced:
        spec = replace(spec, rounds=folder.recorded_rounds(directory, spec))
    known = list(tasks0)
    for r in spec.rounds:
        known += adaptive.round_tasks(spec, r, max_runs)
    state, mending, written = _folder_state(directory, known, replaced, backend)
    run, close = execution.executor(backend, jobs, scheduler)
    recorded = spec
    totals = {"groups": 0, "skipped": 0, "by_others": 0}
    # the tables of the groups of the rounds evaluated, each read once: a resumed sweep's
    # folder holds later rounds' too, which the decisions of the earlier ones must not see
    tables: dict[str, object] = {}
    try:
        say(f"adaptive sweep, {len(spec.rounds)} rounds recorded; round 0: {spec.n_runs} runs")
        preflight([t for t in known if t.group_id not in mending.done], progress)
        for text in folder.prepare_directory(spec, directory, overwrite):
            say(text)
        folder.apply_mending(directory, mending)
        for text in mending.messages() + state.notes():
            say(text)
        layouts = {resolve_point(t.preset, t.point(0))["vehicle.layout"] for t in tasks0}
        say(f"kernel ready in {execution.warm_kernel(layouts):.1f} s")

        def evaluate(new_round):
            nonlocal recorded
            if new_round is None:
                tasks, label = tasks0, "round 0"
            else:
                if new_round.number > len(recorded.rounds):  # recorded before it runs
                    recorded = replace(recorded, rounds=recorded.rounds + (new_round,))
                    folder.write_spec(directory, recorded)
                tasks = adaptive.round_tasks(recorded, new_round, max_runs)
                label = f"round {new_round.number}"
            pending = [t for t in tasks if not written(t)]
            totals["groups"] += len(tasks)
            totals["skipped"] += len(tasks) - len(pending)
            preflight(pending, progress)
            n = sum(t.n_runs for t in tasks)
            bar = tqdm(
                total=n,
                initial=n - sum(t.n_runs for t in pending),
                unit="run",
                disable=not progress,
                desc=f"{spec.name}: {label}",
                dynamic_ncols=True,
            )
            try:
                totals["by_others"] += _compute(directory, recorded, pending, run, written, bar)
            finally:
                bar.close()
            for task in tasks:
                check = folder.check_file(folder.group_path(directory, task.group_id), True)
                if not check.sound or check.n_rows != task.n_runs:
                    raise folder.inspect(directory).refusal()
                tables[task.group_id] = check.table
            return runs_frame(tables)

        outcome = adaptive.run_rounds(spec, evaluate, say)
    finally:
        close()
    say(f"stopped: {outcome.reason}; {outcome.runs} runs in {len(outcome.rounds)} rounds")
    if aggregate:
        from .aggregate import write_aggregates

        write_aggregates(directory, spec.axis_columns)
    return SweepReport(
        directory,
        totals["groups"],
        totals["skipped"],
        outcome.runs,
        time.perf_counter() - started,
        len(mending.restore) + len(mending.set_aside),
        totals["by_others"],
        outcome.to_dict(),
    )


def with_adaptive(spec: SweepSpec, target_ci_kn=None, budget_runs=None) -> SweepSpec:
    """``spec`` made adaptive (``target_ci_kn``), or its ``[adaptive]`` settings changed
    (``budget_runs``), validated as the spec's table would be."""
    if target_ci_kn is None and budget_runs is None:
        return spec
    if target_ci_kn is None and spec.adaptive is None:
        raise SpecError(
            "--budget-runs",
            budget_runs,
            "bounds an adaptive sweep: give --target-ci-kn, or an [adaptive] table in the spec",
        )
    from . import spec as spec_mod

    table = spec.adaptive.to_dict() if spec.adaptive is not None else {}
    if target_ci_kn is not None:
        table["target_ci_kn"] = target_ci_kn
    if budget_runs is not None:
        table["budget_runs"] = budget_runs
    return spec_mod.parse({**spec.without_rounds().to_dict(), "adaptive": table})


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
    target_ci_kn: float | None = None,
    budget_runs: int | None = None,
):
    """Run a sweep and return its runs table (a DataFrame sorted by the spec's axes).

    ``spec``: what :func:`load_spec` takes. With ``out``, the sweep runs into that folder
    exactly as ``frictionride sweep SPEC --out OUT`` does (resuming, mending, aggregates
    written) and the table is the folder's; without, nothing is written and the table is
    the same one, built in memory (the same Arrow conversion as a group file's round trip).
    An adaptive sweep (an ``[adaptive]`` table, or ``target_ci_kn``, with ``budget_runs``)
    runs its rounds either way, and its table's ``attrs["adaptive"]`` holds how it stopped
    and each point's interval.
    """
    spec = with_adaptive(load_spec(spec), target_ci_kn, budget_runs)
    if out is not None:
        report = run_sweep(
            spec,
            out,
            jobs=jobs,
            backend=backend,
            scheduler=scheduler,
            overwrite=overwrite,
            progress=progress,
            max_runs=max_runs,
        )
        frame = read_runs(out)
        if report.adaptive is not None:
            frame.attrs["adaptive"] = report.adaptive
        return frame
    jobs = execution.jobs_of(jobs)
    tasks = plan(spec, max_runs)
    if spec.adaptive is None:
        jobs = execution.capped(jobs, backend, tasks)
    run, close = execution.executor(backend, jobs, scheduler)
    tables = {}
    from .aggregate import runs_frame

    def compute(tasks_):
        preflight(tasks_, progress)
        for task, frame in run(tasks_):
            tables[task.group_id] = storage.arrow_table(frame, null_column_types(spec))

    def evaluate(new_round):  # an adaptive round: every run so far, for its decisions
        compute(tasks if new_round is None else adaptive.round_tasks(spec, new_round, max_runs))
        return runs_frame(tables)

    try:
        if spec.adaptive is None:
            compute(tasks)
            outcome = None
        else:
            from . import adaptive

            outcome = adaptive.run_rounds(spec, evaluate)
    finally:
        close()
    frame = runs_frame(tables).sort_values(spec.axis_columns).reset_index(drop=True)
    if outcome is not None:
        frame.attrs["adaptive"] = outcome.to_dict()
    return frame


def read_runs(directory: str | Path):
    """The runs table of a sweep folder (every finished group), sorted by the spec's axes."""
    from .aggregate import read_runs as read_all, runs_axes

    frame = read_all(directory)
    axes = runs_axes(directory)
    return frame.sort_values(axes).reset_index(drop=True) if axes else frame


def load_axes(directory: str | Path) -> list[str]:
    """The axis columns of the sweep in ``directory`` (from its spec, checked against its
    whole-file checksum first)."""
    return folder.load_spec(directory).axis_columns


make_callable(__name__, sweep)
