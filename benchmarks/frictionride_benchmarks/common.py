"""What the sections share: the prepared runs, the kernel called as a sweep calls it, the timers."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import frictionride
from frictionride import kernel, simulation, spec as spec_mod, sweep

# benchmarks/, where results.json and results.md are written
HERE = Path(__file__).resolve().parent.parent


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
    counts = np.empty((m, kernel.N_COUNTS))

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
            counts,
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


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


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


def _command(spec_path, times=2, flags=(), fresh_green_cache=False):
    """Wall time of the whole ``frictionride sweep SPEC`` command, default flags but
    ``flags``, in a fresh process, ``times`` times into fresh folders (the caches, numba's
    and the Green's functions', warm after the first; with ``fresh_green_cache`` the Green's
    functions and fits computed afresh every time); the last, and the first."""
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
                *flags,
                "--quiet",
            ]
            env = None
            if fresh_green_cache:
                env = {**os.environ, "FRICTIONRIDE_CACHE_DIR": str(Path(d) / "fr")}
            t0 = time.perf_counter()
            subprocess.run(exe, env=env, check=True, capture_output=True)
            walls.append(time.perf_counter() - t0)
    return walls[-1], walls[0]
