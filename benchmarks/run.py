"""frictionride benchmark harness: speed and accuracy of the convolution methods, measured
side by side in one process.

    python benchmarks/run.py            # full: a few minutes on 2 cores
    python benchmarks/run.py --quick    # smaller sizes, about a minute

Writes ``benchmarks/results.json`` and ``benchmarks/results.md`` (or ``--out DIR``). Every
timing is taken after a warm-up call, so compilation is never timed, except in the cold
start section, which measures it on purpose. It reports; it never passes or fails.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import frictionride
from frictionride import execution, kernel, simulation, spec as spec_mod, sweep

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PAPER_120 = {"run.speed_kmh": 120.0, "run.lead_in_m": 0.0}  # the runs as measured before


def _prepared(overrides):
    params = frictionride.resolve("paper", overrides)
    grid = simulation.time_grid(params)
    green = simulation.green_for(params)
    profile = simulation.profile_for(params)
    r, v0 = simulation.profile_samples(params, grid, profile)
    return params, grid, green, r, v0


_NO_SERIES = np.empty((kernel.N_SERIES, 0))


def _kernel_case(overrides, method, vehicle_of, series=False, module=kernel):
    """The lanes ``vehicle_of(params)`` ready to run, the convolution's weights and fit
    prepared beforehand as a sweep does once per group: (call(r, rows), r, lanes, steps,
    convolution, series buffer, output buffers). ``module`` is :mod:`frictionride.kernel` or
    a copy compiled under other flags (:func:`_kernel_compiled_with`)."""
    params, grid, green, r, v0 = _prepared({**overrides, "run.convolution": method})
    conv = simulation.convolution_for(params, green, grid.n_steps)
    vehicle = np.ascontiguousarray(vehicle_of(params), dtype=np.float64)
    n = grid.n_steps + 1
    m = vehicle.shape[0]
    # what a sweep asks of the kernel: the section's sums and the filtered acceleration, no
    # full-rate series
    bufs = [np.empty((m, 0)), np.empty((m, 0), dtype=np.uint8), np.empty((m, 0))]
    a2 = np.empty(m)
    loss = np.empty((m, 3))
    out = np.empty((kernel.N_SERIES, n)) if series else _NO_SERIES
    fir, down = simulation.streamed_filter(params, grid)
    stats = np.empty((m, kernel.N_STATS))

    def call(rr, rows):
        dec = np.empty((m, -(-rr.size // down)))
        module.run_lanes(
            conv.head,
            conv.c0,
            conv.poles,
            conv.residues,
            rr,
            v0,
            0.0,
            vehicle,
            params["run.dt_s"],
            0,
            *bufs,
            a2,
            loss,
            rows,
            fir,
            down,
            dec,
            stats,
        )

    return call, r, m, grid.n_steps, conv, out, bufs


def _timed_kernel(overrides, method, vehicle_of, series=False, repeat=3):
    """Best of ``repeat`` kernel calls, after a warm-up call, on the lanes
    ``vehicle_of(params)``: (seconds, lanes, steps, convolution, series of lane 0)."""
    call, r, m, n_steps, conv, out, _ = _kernel_case(overrides, method, vehicle_of, series)
    call(np.ascontiguousarray(r[:50]), _NO_SERIES)  # warm-up: compiled and cached
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        call(r, out)
        best = min(best, time.perf_counter() - t0)
    return best, m, n_steps, conv, out


def _time_run(overrides, method, repeat=3):
    """One run, every series recorded: (seconds, steps, series)."""
    t, _, n, _, out = _timed_kernel(
        overrides, method, lambda p: [simulation.lane_vehicle(p)], True, repeat
    )
    return t, n, out


def _friction_lanes(n_lanes, only=None):
    """``vehicle_of`` for ``n_lanes`` friction lanes of one group (or the lanes ``only``)."""

    def vehicle_of(params):
        rows = [
            simulation.lane_vehicle(params.replace({"static_friction_kn": f}))
            for f in np.linspace(0.25, 10.0, n_lanes)
        ]
        return rows if only is None else [rows[i] for i in only]

    return vehicle_of


def _lanes_timing(overrides, method, n_lanes, repeat=5, only=None):
    """``n_lanes`` friction lanes of one group (or the lanes ``only`` of them), no series:
    (seconds, lanes, steps, convolution)."""
    return _timed_kernel(overrides, method, _friction_lanes(n_lanes, only), False, repeat)[:4]


def _kernel_compiled_with(mode):
    """A second :mod:`frictionride.kernel`, compiled under ``FRICTIONRIDE_FASTMATH=mode``,
    beside the imported one, so that both contracts run side by side in one process (the
    imported module itself if that is its mode). numba caches the two apart: _jit keys its
    cache on the flags."""
    import importlib.util

    from frictionride import _jit

    if mode == _jit.FASTMATH_MODE:
        return kernel

    def load(name, path):
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
        return module

    saved_env, saved_jit = os.environ.get("FRICTIONRIDE_FASTMATH"), sys.modules[_jit.__name__]
    os.environ["FRICTIONRIDE_FASTMATH"] = mode
    try:
        load(_jit.__name__, _jit.__file__)  # the copy's `from ._jit import kernel` takes it
        return load(f"frictionride._kernel_{mode}", kernel.__file__)
    finally:
        sys.modules[_jit.__name__] = saved_jit
        if saved_env is None:
            os.environ.pop("FRICTIONRIDE_FASTMATH")
        else:
            os.environ["FRICTIONRIDE_FASTMATH"] = saved_env


def fastmath(quick):
    """The lanes kernel compiled under each floating-point contract of
    :mod:`frictionride._jit`, side by side on the same lanes, one core: the default
    (deterministic: history sums across the lanes, in the code's order) and
    ``FRICTIONRIDE_FASTMATH=reassoc`` (the former per-lane sums, re-associated), on a sweep
    group's 48 friction lanes and on one run (one lane, every series recorded). The machine
    is shared, so each time is the best of many short calls, the two interleaved and timed
    in this process's CPU time; ``same_bits`` says whether the two gave the same numbers."""
    import numba

    modes = ("deterministic", "reassoc")
    modules = {mode: _kernel_compiled_with(mode) for mode in modes}
    one_lane = lambda p: [simulation.lane_vehicle(p)]  # noqa: E731
    # (method, lanes, vehicle_of, series, steps, rounds)
    cases = [
        (
            "recursive",
            48,
            _friction_lanes(48),
            False,
            2000 if quick else 6000,
            40 if quick else 150,
        ),
        ("direct", 48, _friction_lanes(48), False, 400, 5 if quick else 20),
        ("recursive", 1, one_lane, True, 2000 if quick else 6000, 60 if quick else 300),
        ("direct", 1, one_lane, True, 1000, 10 if quick else 40),
    ]
    rows = []
    previous = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        for method, n_lanes, vehicle_of, series, steps, rounds in cases:
            over = {**PAPER_120, "run.distance_m": 50.0}
            runs = {
                mode: _kernel_case(over, method, vehicle_of, series, mod)
                for mode, mod in modules.items()
            }
            # a stretch from the middle of the run, where the lanes stick and slip (the
            # kernel starts it in equilibrium on its first sample)
            whole = runs[modes[0]][1]
            mid = max(0, (whole.size - steps - 1) // 2)
            r = np.ascontiguousarray(whole[mid : mid + steps + 1])
            for call, *_ in runs.values():
                call(np.ascontiguousarray(r[:50]), _NO_SERIES)  # warm-up: compiled, cached
            rows_out = np.empty((kernel.N_SERIES, r.size)) if series else _NO_SERIES
            best = dict.fromkeys(modes, np.inf)
            for _ in range(rounds):
                for mode, (call, *_) in runs.items():
                    t0 = time.process_time()
                    call(r, rows_out)
                    best[mode] = min(best[mode], time.process_time() - t0)
            outputs = [[b[:, : r.size] for b in runs[mode][6]] for mode in modes]
            row = {
                "method": method,
                "lanes": n_lanes,
                "series": series,
                "steps": steps,
                "rounds": rounds,
                "same_bits": all(np.array_equal(a, b) for a, b in zip(*outputs)),
            }
            for mode in modes:
                row[f"{mode}_ns_per_step_run"] = best[mode] / (n_lanes * steps) * 1e9
            row["reassoc_over_deterministic"] = best["reassoc"] / best["deterministic"]
            rows.append(row)
    finally:
        numba.set_num_threads(previous)
    return rows


def sweep_kernel(quick):
    """The lanes kernel alone, as a sweep group runs it: ns per step-run for each method on
    the same lanes, at 1 and 2 threads (recursive). The full history, O(n^2), runs four of
    the lanes (on a shorter section in quick mode)."""
    import numba

    dist = 50.0 if quick else 200.0
    full_dist = 10.0 if quick else 500.0
    n_lanes = 48  # six chunks of kernel.LANE_WIDTH: two threads get equal shares
    rows = []

    def row(method, threads, d, t, m, n, conv):
        per = t / (m * n) * 1e9
        rows.append(
            {
                "method": method,
                "threads": threads,
                "lanes": m,
                "distance_m": d,
                "steps": n,
                "ns_per_step_run": per,
                "ns_per_step_run_per_core": per * threads,
                "exponential_terms": conv.n_terms,
                "exact_steps": int(conv.head.size),
            }
        )

    previous = numba.get_num_threads()
    try:
        # one thread: the kernel runs its chunks in turn (a sweep's threads: see "pace")
        numba.set_num_threads(1)
        row(
            "recursive",
            1,
            dist,
            *_lanes_timing({**PAPER_120, "run.distance_m": dist}, "recursive", n_lanes),
        )
        row(
            "direct",
            1,
            dist,
            *_lanes_timing({**PAPER_120, "run.distance_m": dist}, "direct", n_lanes),
        )
        four = (0, 16, 32, 47)
        row(
            "full",
            1,
            full_dist,
            *_lanes_timing(
                {**PAPER_120, "run.distance_m": full_dist}, "full", n_lanes, repeat=1, only=four
            ),
        )
        row(
            "recursive",
            1,
            full_dist,
            *_lanes_timing(
                {**PAPER_120, "run.distance_m": full_dist}, "recursive", n_lanes, only=four
            ),
        )
    finally:
        numba.set_num_threads(previous)
    by = {
        (r["method"], r["distance_m"], r["lanes"], r["threads"]): r["ns_per_step_run"] for r in rows
    }
    ratios = {
        "direct_over_recursive": by[("direct", dist, n_lanes, 1)]
        / by[("recursive", dist, n_lanes, 1)],
        "full_over_recursive": by[("full", full_dist, 4, 1)] / by[("recursive", full_dist, 4, 1)],
        "full_over_recursive_48_lanes": by[("full", full_dist, 4, 1)]
        / by[("recursive", dist, n_lanes, 1)],
    }
    return {"rows": rows, "ratios": ratios}


#: The laws the kernel takes, as overrides of the paper preset.
LAWS = {
    "constant": {},
    "lenoir": {"vehicle.friction_law": "lenoir"},
    "stribeck": {"vehicle.friction_law": "stribeck"},
    "hertz": {"contact.law": "hertz"},
    "lenoir_hertz": {"vehicle.friction_law": "lenoir", "contact.law": "hertz"},
}


def laws(quick):
    """The lanes kernel under each friction and contact law, one core, in the Fig. 12 group
    shape (40 friction lanes of 0.25-10 kN, 80 and 120 km/h; 500 m, 100 m in quick mode):
    ns per step-run and the ratio to the constant law on the same lanes. The laws are
    interleaved, each time the best of several calls in this process's CPU time (the
    machine is shared)."""
    import numba

    dist = 100.0 if quick else 500.0
    rounds = 3 if quick else 5
    rows = []
    previous = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        for speed in (80.0, 120.0):
            over = {**PAPER_120, "run.speed_kmh": speed, "run.distance_m": dist}
            calls = {}
            for name, law in LAWS.items():

                def vehicle_of(params, law=law):
                    return [
                        simulation.lane_vehicle(params.replace({**law, "static_friction_kn": f}))
                        for f in np.linspace(0.25, 10.0, 40)
                    ]

                call, r, m, n_steps, *_ = _kernel_case(over, "recursive", vehicle_of)
                call(np.ascontiguousarray(r[:50]), _NO_SERIES)  # warm-up: compiled, cached
                calls[name] = (call, r, m, n_steps)
            best = dict.fromkeys(LAWS, np.inf)
            for _ in range(rounds):
                for name, (call, r, *_rest) in calls.items():
                    t0 = time.process_time()
                    call(r, _NO_SERIES)
                    best[name] = min(best[name], time.process_time() - t0)
            for name, (_, _, m, n_steps) in calls.items():
                rows.append(
                    {
                        "law": name,
                        "speed_kmh": speed,
                        "lanes": m,
                        "steps": n_steps,
                        "ns_per_step_run": best[name] / (m * n_steps) * 1e9,
                        "over_constant": best[name] / best["constant"],
                    }
                )
    finally:
        numba.set_num_threads(previous)
    return rows


def per_step(quick):
    """ns per step of one run of the paper's case at 120 km/h, each method."""
    rows = {}
    dist = 100.0 if quick else 500.0
    for method in ("recursive", "direct"):
        t, n, _ = _time_run({**PAPER_120, "run.distance_m": dist}, method, repeat=2 if quick else 5)
        rows[method] = {"distance_m": dist, "steps": n, "seconds": t, "ns_per_step": t / n * 1e9}
    # full history is O(n^2): in quick mode measured on a shorter section, and said so
    full_dist = 25.0 if quick else dist
    t, n, _ = _time_run({**PAPER_120, "run.distance_m": full_dist}, "full", repeat=1)
    rows["full"] = {"distance_m": full_dist, "steps": n, "seconds": t, "ns_per_step": t / n * 1e9}
    if full_dist != dist:
        rows["full"]["note"] = f"on {full_dist:g} m only: its cost per step grows with distance"
    for method in ("recursive", "direct") if full_dist != dist else ():
        t, n, _ = _time_run({**PAPER_120, "run.distance_m": full_dist}, method, repeat=3)
        rows[f"{method}_on_full_section"] = {
            "distance_m": full_dist,
            "steps": n,
            "seconds": t,
            "ns_per_step": t / n * 1e9,
        }
    rec = rows["recursive"]["ns_per_step"]
    same = "" if full_dist == dist else "_on_full_section"
    ratios = {
        "direct_over_recursive": rows["direct"]["ns_per_step"] / rec,
        "full_over_recursive": rows["full"]["ns_per_step"]
        / rows[f"recursive{same}"]["ns_per_step"],
        "full_over_direct": rows["full"]["ns_per_step"] / rows[f"direct{same}"]["ns_per_step"],
    }
    return {"methods": rows, "ratios": ratios}


def growth(quick):
    """Time against distance: O(n^2) for the full history, O(n) for the recursive method."""
    dists = [25.0, 50.0, 100.0] if quick else [100.0, 200.0, 500.0, 1000.0, 2000.0]
    out = []
    for d in dists:
        row = {"distance_m": d}
        for method in ("recursive", "full"):
            if method == "full" and d > (100.0 if quick else 500.0):
                continue  # minutes, and the trend is clear
            t, n, _ = _time_run(
                {**PAPER_120, "run.distance_m": d}, method, repeat=1 if method == "full" else 3
            )
            row[f"{method}_s"] = t
            row["steps"] = n
        out.append(row)
    return out


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def accuracy(quick):
    """Each fast method against the full-history sum."""
    dist = 30.0 if quick else 100.0
    linear = {}
    for case, extra in (
        ("locked", {"static_friction_kn": 1e9}),
        ("no_friction", {"vehicle.friction": False}),
    ):
        ref = _time_run({**PAPER_120, **extra, "run.distance_m": dist}, "full", repeat=1)[2]
        for method in ("direct", "recursive"):
            out = _time_run({**PAPER_120, **extra, "run.distance_m": dist}, method, repeat=1)[2]
            linear[f"{case}/{method}"] = {
                "dq_rel": _rel(out[kernel.DQ], ref[kernel.DQ]),
                "ac_rel": _rel(out[kernel.AC], ref[kernel.AC]),
            }
    n_runs = 8 if quick else 64
    fs = np.linspace(1.0, 6.0, 8)
    rel = {"direct": [], "recursive": []}
    for i in range(n_runs):
        over = {
            **PAPER_120,
            "run.distance_m": 20.0 if quick else 50.0,
            "static_friction_kn": float(fs[i % fs.size]),
            "irregularity.seed": i // fs.size,
        }
        a = {}
        for method in ("full", "direct", "recursive"):
            out = _time_run(over, method, repeat=1)[2]
            a[method] = float(np.sqrt(np.mean(out[kernel.AC] ** 2)))
        for method in rel:
            rel[method].append(a[method] / a["full"] - 1.0)
    stick_slip = {
        m: {
            "runs": n_runs,
            "max_abs_rel": float(np.max(np.abs(v))),
            "mean_abs_rel": float(np.mean(np.abs(v))),
            "mean_rel": float(np.mean(v)),
        }
        for m, v in rel.items()
    }
    return {"linear": linear, "stick_slip_a_eff": stick_slip, "linear_distance_m": dist}


def _fig12_spec(quick):
    s = spec_mod.load(ROOT / "examples" / "fig12.toml")
    if quick:
        axes = dict(s.axes)
        axes["irregularity.seed"] = [0, 1]
        s = spec_mod.SweepSpec(s.name, s.preset, s.fixed, axes)
    return s


def _sweep_walls(spec, jobs, times=2):
    """Wall times of ``times`` sweeps of ``spec`` in this process, each into a fresh folder
    (with --jobs 2 the first one starts the worker processes)."""
    walls = []
    for _ in range(times):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            sweep.run_sweep(spec, Path(d) / "out", jobs=jobs, progress=False)
            walls.append(time.perf_counter() - t0)
    return walls


def throughput(quick):
    """The Fig. 12 grid at 1 and 2 jobs: wall time, runs per second, ns per step-run."""
    s = _fig12_spec(quick)
    tasks = sweep.plan(s)
    steps = sum(simulation.time_grid(p).n_steps for t in tasks for p in t.lane_parameters())
    sweep.compute_group(tasks[0].subset(slice(0, 1)))  # warm-up
    rows = []
    for jobs in (1, 2):
        walls = _sweep_walls(s, jobs)
        wall = walls[1]
        rows.append(
            {
                "jobs": jobs,
                "runs": s.n_runs,
                "wall_s": wall,
                "first_wall_s": walls[0],
                "runs_per_s": s.n_runs / wall,
                "ns_per_step_run": wall / steps * 1e9,
                "ns_per_step_run_per_core": wall * jobs / steps * 1e9,
            }
        )
    # the target's small grid: fig12's speeds x 61 friction values x 1 seed, warm
    axes = dict(s.axes)
    axes["irregularity.seed"] = [0]
    axes["static_friction_kn"] = [float(v) for v in np.linspace(0.25, 10.0, 61)]
    small = spec_mod.SweepSpec("fig12-61x1", s.preset, s.fixed, axes)
    small_rows = [
        {"jobs": jobs, "runs": small.n_runs, "wall_s": min(_sweep_walls(small, jobs))}
        for jobs in (1, 2)
    ]
    # the whole command in a fresh process, compiled code cached but the Green's functions
    # and fits computed afresh
    command_s = None
    if not quick:
        with tempfile.TemporaryDirectory() as d:
            exe = [
                sys.executable,
                "-m",
                "frictionride.cli",
                "sweep",
                str(ROOT / "examples" / "fig12.toml"),
                "--out",
                str(Path(d) / "out"),
                "--jobs",
                "2",
                "--quiet",
            ]
            env = {**os.environ, "FRICTIONRIDE_CACHE_DIR": str(Path(d) / "fr")}
            t0 = time.perf_counter()
            subprocess.run(exe, env=env, check=True, capture_output=True)
            command_s = time.perf_counter() - t0
    # where the time goes in one group: kernel against the rest
    with _KernelClock() as clock:
        t0 = time.perf_counter()
        sweep.compute_group(tasks[-1], threads=1)
        total = time.perf_counter() - t0
    kernel_s = clock.seconds
    return {
        "grid": s.to_dict()["axes"] if quick else "examples/fig12.toml",
        "rows": rows,
        "one_group_s": total,
        "one_group_kernel_share": kernel_s / total,
        "step_runs": steps,
        "small_grid": small_rows,
        "command_s": command_s,
    }


def _group_shape(speed):
    """A Fig. 12 group prepared as a sweep prepares it: 40 friction levels, 500 m."""
    spec = spec_mod.SweepSpec(
        "shape",
        "paper",
        {"irregularity.rms_mm": 2.19, "run.speed_kmh": speed},
        {"static_friction_kn": [float(v) for v in np.arange(1, 41) * 0.25]},
    )
    (task,) = sweep.plan(spec)
    return sweep.prepare_group(task)


class _KernelClock:
    """Seconds spent in the kernel, summed over threads, while installed (a sweep's runs call
    the kernel through frictionride.simulation)."""

    def __init__(self):
        self.seconds = 0.0
        self._lock = __import__("threading").Lock()

    def __enter__(self):
        clock = self

        def timed(real):
            def call(*args):
                t0 = time.perf_counter()
                real(*args)
                with clock._lock:
                    clock.seconds += time.perf_counter() - t0

            return call

        class Timed:
            run_lanes = staticmethod(timed(kernel.run_lanes))
            run_vehicle_lanes = staticmethod(timed(kernel.run_vehicle_lanes))

            def __getattr__(self, name):
                return getattr(kernel, name)

        simulation.kernel = Timed()
        return self

    def __exit__(self, *exc):
        simulation.kernel = kernel


def _command(spec_path, times=2):
    """Wall time of the whole ``frictionride sweep SPEC`` command, default flags, in a fresh
    process, ``times`` times into fresh folders (the caches, numba's and the Green's
    functions', warm after the first); the last, and the first."""
    walls = []
    for _ in range(times):
        with tempfile.TemporaryDirectory() as d:
            exe = [
                sys.executable,
                "-m",
                "frictionride.cli",
                "sweep",
                str(spec_path),
                "--out",
                str(Path(d) / "out"),
                "--quiet",
            ]
            t0 = time.perf_counter()
            subprocess.run(exe, check=True, capture_output=True)
            walls.append(time.perf_counter() - t0)
    return walls[-1], walls[0]


def pace(quick):
    """Sweeps at the hardware's pace: the kernel in the Fig. 12 group shape on a pool of 1
    and 2 threads (both speeds' work items), the whole sweep command for 2 x 61 x 1, fig12
    and fig12_fast, the kernel's share of a sweep, and the time to accuracy (fig12 at the
    automatic step against the paper's, with the optima of both)."""
    from concurrent.futures import ThreadPoolExecutor

    import pandas as pd

    groups = [_group_shape(80.0), _group_shape(120.0)]
    items = [(g, lanes) for g in groups for lanes in g.chunks]
    step_runs = sum(len(g.params) * g.grid.n_steps for g in groups)
    execution.warm_kernel()
    best = {}
    for _ in range(1 if quick else 3):
        for threads in (1, 2):
            with _KernelClock() as clock, ThreadPoolExecutor(threads) as pool:
                t0 = time.perf_counter()
                list(pool.map(lambda item: item[0].run(item[1]), items))
                wall = time.perf_counter() - t0
            kernel_wall = clock.seconds / threads  # the kernel's share of the wall, per thread
            best[threads] = min(best.get(threads, (np.inf,)), (wall, kernel_wall))
    shape = {
        f"threads_{t}": {
            "wall_s": w,
            "ns_per_step_run": w / step_runs * 1e9,
            "kernel_ns_per_step_run": k / step_runs * 1e9 * t,
        }
        for t, (w, k) in best.items()
    }
    shape["two_over_one"] = best[1][0] / best[2][0]
    shape["work_items"] = len(items)

    small = {
        "name": "fig12-61x1",
        "preset": "paper",
        "set": {"irregularity.rms_mm": 2.19},
        "axes": {
            "run.speed_kmh": [80, 120],
            "irregularity.seed": [0],
            "static_friction_kn": [float(v) for v in np.linspace(0.25, 10.0, 61)],
        },
    }
    commands = {}
    with tempfile.TemporaryDirectory() as d:
        small_path = Path(d) / "small.toml"
        small_path.write_text(spec_mod.parse(small).to_toml())
        specs = {"2 x 61 x 1": small_path}
        if not quick:
            specs["fig12"] = ROOT / "examples" / "fig12.toml"
            specs["fig12_fast"] = ROOT / "examples" / "fig12_fast.toml"
        for name, path in specs.items():
            warm, first = _command(path)
            commands[name] = {"warm_s": warm, "first_s": first}

    # a sweep in this process: the kernel's share, and each step's optima
    accuracy = {}
    for name in ("fig12", "fig12_fast"):
        s = (
            _fig12_spec(quick)
            if name == "fig12"
            else spec_mod.load(ROOT / "examples" / "fig12_fast.toml")
        )
        if quick and name == "fig12_fast":
            axes = dict(s.axes)
            axes["irregularity.seed"] = [0, 1]
            s = spec_mod.SweepSpec(s.name, s.preset, s.fixed, axes)
        jobs = os.cpu_count() or 1
        with tempfile.TemporaryDirectory() as d, _KernelClock() as clock:
            t0 = time.perf_counter()
            sweep.run_sweep(s, Path(d) / "out", progress=False)
            wall = time.perf_counter() - t0
            optimum = pd.read_parquet(Path(d) / "out" / "optimum.parquet")
            dt = float(
                pd.read_parquet(
                    next((Path(d) / "out" / "runs").glob("*.parquet")), columns=["dt_s"]
                )["dt_s"].iloc[0]
            )
        accuracy[name] = {
            "dt_s": dt,
            "wall_s": wall,
            "jobs": jobs,
            "kernel_share": clock.seconds / (jobs * wall),
            "optima": [
                {
                    "speed_kmh": float(r.speed_kmh),
                    "static_friction_opt_kn": float(r.static_friction_opt_kn),
                    "ci_kn": [
                        float(r.static_friction_opt_ci_lo_kn),
                        float(r.static_friction_opt_ci_hi_kn),
                    ],
                    "a_eff_min_ms2": float(r.a_eff_min_ms2),
                }
                for r in optimum.itertuples()
            ],
        }
    return {"group_shape": shape, "commands": commands, "time_to_accuracy": accuracy}


def vehicles(quick):
    """The three vehicles in the Fig. 12 group shape (8 friction levels at 80 km/h, one
    thread): ns per step·run in the kernel, and the eighth through both kernels (the lanes
    kernel a sweep of the paper's vehicle runs, and the vehicle kernel of the bogie and the
    wagon), measured side by side."""
    distance = 60.0 if quick else 300.0
    fixed = {"irregularity.rms_mm": 2.19, "run.speed_kmh": 80.0, "run.distance_m": distance}
    axes = {"static_friction_kn": [0.5 * i for i in range(1, 9)]}
    out = {}
    groups = {}
    for preset in ("paper", "bogie", "wagon"):
        (task,) = sweep.plan(spec_mod.SweepSpec("vehicles", preset, fixed, axes))
        groups[preset] = sweep.prepare_group(task)
    paper = groups["paper"]
    eighth_coupling = simulation.Coupling(((0, 0),), (paper.conv,), (1.0,), ())

    def eighth_general():
        simulation.run_vehicle_group(
            paper.params,
            paper.grid,
            eighth_coupling,
            paper.r[None, :],
            np.array([paper.v0]),
            paper.profile,
            paper.numerics,
            paper.profile_stats,
        )

    cases = {
        "paper (lanes kernel)": lambda: paper.run(slice(0, 8)),
        "paper (vehicle kernel)": eighth_general,
        "bogie": lambda: groups["bogie"].run(slice(0, 8)),
        "wagon": lambda: groups["wagon"].run(slice(0, 8)),
    }
    for name, run in cases.items():
        run()  # compile or load
        best = math.inf
        for _ in range(1 if quick else 3):
            with _KernelClock() as clock:
                t0 = time.perf_counter()
                run()
                wall = time.perf_counter() - t0
            best = min(best, clock.seconds)
        steps = paper.grid.n_steps * 8
        group = groups.get(name, paper)
        out[name] = {
            "ns_per_step_run": 1e9 * best / steps,
            "kernel_s": best,
            "group_wall_s": wall,
            "wheels": len(group.r) if group.r.ndim == 2 else 1,
            "coupled_pairs": group.numerics.get("coupled_pairs", ""),
            "dropped_pairs": group.numerics.get("dropped_pairs", ""),
        }
    return {"distance_m": distance, "lanes": 8, "steps": paper.grid.n_steps, "cases": out}


def cold_warm():
    """Wall time of `frictionride simulate` (paper preset) with empty numba and Green's
    function caches, then again."""
    exe = [sys.executable, "-m", "frictionride.cli", "simulate", "--preset", "paper"]
    with tempfile.TemporaryDirectory() as d:
        env = {
            **os.environ,
            "NUMBA_CACHE_DIR": str(Path(d) / "numba"),
            "FRICTIONRIDE_CACHE_DIR": str(Path(d) / "fr"),
        }
        times = []
        for _ in range(2):
            t0 = time.perf_counter()
            subprocess.run(exe, env=env, check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
    return {"cold_s": times[0], "warm_s": times[1]}


def convergence(quick):
    """The default method at paper x 2 ... paper / 8 on a locked and a stick-slip 20 m case
    (tests/test_numerics.py asserts the orders): dt, fit error, a_eff, observed orders."""
    from frictionride import convergence as study

    base = {"run.speed_kmh": 80.0, "run.distance_m": 20.0, "irregularity.seed": 3}
    cases = {
        "locked": {"static_friction_kn": 1e9},
        "stick-slip, Fs 2.6 kN": {"static_friction_kn": 2.6},
    }
    out = {}
    for name, over in cases.items():
        table = study.study("paper", {**base, **over})
        out[name] = json.loads(table.to_json(orient="records", double_precision=15))
    return out


def markdown(res):
    m = res["per_step"]["methods"]
    lines = [
        f"Machine: {res['machine']}"
        + (f", {res['cpu_model']}, {res['vector_isa']}" if "cpu_model" in res else "")
        + (f"; measured {res['date_utc']} UTC" if "date_utc" in res else "")
        + f"; frictionride {res['version']}; "
        f"{'quick' if res['quick'] else 'full'} mode; `python benchmarks/run.py"
        f"{' --quick' if res['quick'] else ''}`.",
        "",
        "| one run, paper case at 120 km/h | distance | steps | ns per step |",
        "| --- | --- | --- | --- |",
    ]
    for name, row in m.items():
        lines.append(
            f"| {name} | {row['distance_m']:g} m | {row['steps']} | {row['ns_per_step']:.0f} |"
        )
    r = res["per_step"]["ratios"]
    lines += [
        "",
        f"Ratios, one run: direct / recursive {r['direct_over_recursive']:.0f}x; full / "
        f"recursive {r['full_over_recursive']:.0f}x and full / direct "
        f"{r['full_over_direct']:.1f}x on the full history's section.",
        "",
        "| distance | steps | recursive [s] | full history [s] |",
        "| --- | --- | --- | --- |",
    ]
    for row in res["growth"]:
        full = f"{row['full_s']:.3f}" if "full_s" in row else "–"
        lines.append(
            f"| {row['distance_m']:g} m | {row['steps']} | {row['recursive_s']:.3f} | {full} |"
        )
    lines += [
        "",
        "| lanes kernel (sweep mode) | history terms | threads | lanes | distance "
        "| ns per step·run | per core |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in res["sweep_kernel"]["rows"]:
        terms = (
            f"{row['exact_steps']} exact + {row['exponential_terms']} exponential"
            if row["exponential_terms"]
            else "every step of the history"
            if row["method"] == "full"
            else f"{row['exact_steps']} exact"
        )
        lines.append(
            f"| {row['method']} | {terms} | {row['threads']} | {row['lanes']} | "
            f"{row['distance_m']:g} m | {row['ns_per_step_run']:.1f} | "
            f"{row['ns_per_step_run_per_core']:.1f} |"
        )
    k = res["sweep_kernel"]["ratios"]
    lines += [
        "",
        f"Ratios, sweep mode on the same lanes: direct / recursive "
        f"{k['direct_over_recursive']:.0f}x; full / recursive "
        f"{k['full_over_recursive']:.0f}x on the four lanes full history runs, "
        f"{k['full_over_recursive_48_lanes']:.0f}x against recursive on 48 lanes.",
    ]
    lines += [
        "",
        "| Fig. 12 grid, second sweep of the process | runs | wall [s] | first sweep [s] "
        "| runs/s | ns per step·run | per core |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in res["throughput"]["rows"]:
        lines.append(
            f"| --jobs {row['jobs']} | {row['runs']} | {row['wall_s']:.1f} | "
            f"{row['first_wall_s']:.1f} | "
            f"{row['runs_per_s']:.1f} | {row['ns_per_step_run']:.1f} | "
            f"{row['ns_per_step_run_per_core']:.1f} |"
        )
    tp = res["throughput"]
    if tp.get("command_s") is not None:
        lines += [
            "",
            f"The whole command `frictionride sweep examples/fig12.toml --jobs 2` in a "
            f"fresh process (compiled code cached, Green's functions and fits computed "
            f"afresh): {tp['command_s']:.1f} s.",
        ]
    lines += [
        "",
        "| fig12's speeds x 61 friction values x 1 seed, warm | runs | wall [s] |",
        "| --- | --- | --- |",
    ]
    for row in tp["small_grid"]:
        lines.append(f"| --jobs {row['jobs']} | {row['runs']} | {row['wall_s']:.2f} |")
    lines += [
        "",
        f"Kernel share of one group's time: "
        f"{100 * res['throughput']['one_group_kernel_share']:.0f} %.",
        "",
        "| accuracy against full history | largest rel. diff of dQ | of car body acc. |",
        "| --- | --- | --- |",
    ]
    for name, row in res["accuracy"]["linear"].items():
        lines.append(f"| {name} | {row['dq_rel']:.1e} | {row['ac_rel']:.1e} |")
    lines += [
        "",
        "| stick–slip a_eff vs full | runs | max per run | mean abs |",
        "| --- | --- | --- | --- |",
    ]
    for name, row in res["accuracy"]["stick_slip_a_eff"].items():
        lines.append(
            f"| {name} | {row['runs']} | {row['max_abs_rel']:.1e} | {row['mean_abs_rel']:.1e} |"
        )
    for name, rows in res.get("convergence", {}).items():
        lines += [
            "",
            f"Convergence in dt, {name}, 80 km/h, 20 m, seed 3 (default method):",
            "",
            "| dt [s] | exact + exponential terms | fit error | a_eff [m/s²] | "
            "order z_c | order dQ | order a_eff |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for row in rows:
            orders = " | ".join(
                "–" if row.get(k) is None else f"{row[k]:.3f}"
                for k in ("order_zc", "order_dq", "order_a_eff")
            )
            lines.append(
                f"| {row['dt_s']:.4g} | {row['exact_steps']} + "
                f"{row['exponential_terms']} | {row['fit_error']:.1e} | "
                f"{row['a_eff_ms2']:.9f} | {orders} |"
            )
    if res.get("fastmath"):
        lines += [
            "",
            "| floating-point contract, one core, paper case at 120 km/h | lanes | "
            "steps | deterministic (default) ns per step·run | reassoc (per-lane sums) "
            "| reassoc / deterministic | same bits |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for row in res["fastmath"]:
            what = "one run, every series" if row["series"] else "sweep group"
            lines.append(
                f"| {row['method']}, {what} | {row['lanes']} | {row['steps']} | "
                f"{row['deterministic_ns_per_step_run']:.1f} | "
                f"{row['reassoc_ns_per_step_run']:.1f} | "
                f"{row['reassoc_over_deterministic']:.2f} | "
                f"{'yes' if row['same_bits'] else 'no'} |"
            )
    if res.get("laws"):
        lines += [
            "",
            "| law, Fig. 12 group shape, one core | speed | lanes | steps | "
            "ns per step·run | / constant |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for row in res["laws"]:
            lines.append(
                f"| {row['law']} | {row['speed_kmh']:g} km/h | {row['lanes']} | "
                f"{row['steps']} | {row['ns_per_step_run']:.1f} | "
                f"{row['over_constant']:.2f} |"
            )
    if res.get("pace"):
        pc = res["pace"]
        g = pc["group_shape"]
        lines += [
            "",
            f"Fig. 12 group shape (40 lanes, 500 m, 80 and 120 km/h: "
            f"{g['work_items']} work items) on a pool of threads:",
            "",
            "| threads | wall [s] | ns per step·run | of which kernel |",
            "| --- | --- | --- | --- |",
        ]
        for t in (1, 2):
            row = g[f"threads_{t}"]
            lines.append(
                f"| {t} | {row['wall_s']:.2f} | {row['ns_per_step_run']:.1f} | "
                f"{row['kernel_ns_per_step_run']:.1f} |"
            )
        lines += [
            "",
            f"Two threads over one: {g['two_over_one']:.2f}x.",
            "",
            "| `frictionride sweep`, whole command, default flags | warm [s] | first [s] |",
            "| --- | --- | --- |",
        ]
        for name, row in pc["commands"].items():
            lines.append(f"| {name} | {row['warm_s']:.1f} | {row['first_s']:.1f} |")
        lines += [
            "",
            "| time to accuracy, in this process | dt [s] | wall [s] | kernel share "
            "| optima (90 % CI) [kN] |",
            "| --- | --- | --- | --- | --- |",
        ]
        for name, row in pc["time_to_accuracy"].items():
            opt = "; ".join(
                f"{o['speed_kmh']:g} km/h {o['static_friction_opt_kn']:.2f} "
                f"({o['ci_kn'][0]:.2f}–{o['ci_kn'][1]:.2f})"
                for o in row["optima"]
            )
            lines.append(
                f"| {name} | {row['dt_s']:.3g} | {row['wall_s']:.1f} | "
                f"{100 * row['kernel_share']:.0f} % | {opt} |"
            )
    veh = res.get("vehicles")
    if veh is not None:
        lines += [
            "",
            f"| vehicle, {veh['lanes']} friction levels at 80 km/h, "
            f"{veh['distance_m']:g} m, one thread | wheels | ns per step·run | coupled "
            "pairs | dropped |",
            "| --- | --- | --- | --- | --- |",
        ]
        for name, row in veh["cases"].items():
            lines.append(
                f"| {name} | {row['wheels']} | {row['ns_per_step_run']:.0f} | "
                f"{row['coupled_pairs'] or '–'} | {row['dropped_pairs'] or '–'} |"
            )
    cw = res.get("cold_warm")
    if cw is None:
        return "\n".join(lines) + "\n"
    lines += [
        "",
        f"`frictionride simulate` (paper preset): cold {cw['cold_s']:.1f} s "
        f"(empty numba and Green's function caches), warm {cw['warm_s']:.1f} s.",
    ]
    return "\n".join(lines) + "\n"


SECTIONS = {
    "per_step": per_step,
    "sweep_kernel": sweep_kernel,
    "fastmath": fastmath,
    "laws": laws,
    "growth": growth,
    "accuracy": accuracy,
    "convergence": convergence,
    "throughput": throughput,
    "pace": pace,
    "vehicles": vehicles,
}


def _cpu_model() -> str:
    """The CPU's model name as the system reports it (``/proc/cpuinfo`` on Linux)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_record() -> dict:
    """When and on what the harness ran: the date (UTC), the CPU model, and the widest vectors
    of doubles LLVM may use on this CPU (numba compiles for the host, so these are the
    kernel's). The timings mean little without them: the shared machine's speed varies."""
    import datetime

    import llvmlite.binding as llvm

    features = {name for name, on in llvm.get_host_cpu_features().items() if on}
    if "avx512f" in features:
        isa, bits = "AVX-512", 512
    elif "avx2" in features or "avx" in features:
        isa, bits = "AVX2" if "avx2" in features else "AVX", 256
    else:
        isa, bits = "SSE2 or other", 128
    return {
        "date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M"),
        "cpu_model": _cpu_model(),
        "llvm_cpu": llvm.get_host_cpu_name(),
        "vector_width_bits": bits,
        "vector_isa": f"{isa}: {bits}-bit vectors, {bits // 64} doubles a vector "
        f"(LLVM target {llvm.get_host_cpu_name()}"
        f"{', FMA' if 'fma' in features else ''})",
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes")
    ap.add_argument("--out", default=str(HERE), help="folder for results.json and results.md")
    ap.add_argument(
        "--only",
        metavar="SECTION",
        help="run one section and print its JSON "
        "(per_step, sweep_kernel, fastmath, laws, growth, accuracy, convergence, "
        "throughput, pace, vehicles); nothing is written",
    )
    args = ap.parse_args(argv)
    if args.only:
        print(json.dumps(SECTIONS[args.only](args.quick), indent=2))
        return
    res = {
        "version": frictionride.__version__,
        "quick": args.quick,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}",
        **machine_record(),
    }
    for name, fn in SECTIONS.items():
        t0 = time.perf_counter()
        res[name] = fn(args.quick)
        print(f"{name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    res["cold_warm"] = cold_warm()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(res, indent=2))
    (out / "results.md").write_text(markdown(res))
    print(markdown(res))


if __name__ == "__main__":
    main()
