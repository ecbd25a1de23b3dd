"""The pace section: the whole commands and the kernel's share of them."""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from frictionride import execution, spec as spec_mod, sweep

from .common import ROOT, _command, _fig12_spec, _group_shape, _KernelClock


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
