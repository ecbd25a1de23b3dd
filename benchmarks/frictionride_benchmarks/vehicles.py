"""The vehicles section: the eighth, the bogie and the wagon side by side."""

from __future__ import annotations

import math
import time
import tracemalloc

import numpy as np

from frictionride import simulation, spec as spec_mod, sweep

from .common import _KernelClock


def vehicles(quick):
    """The three vehicles in the Fig. 12 group shape (8 friction levels at 80 km/h, one
    thread): ns per step·run in the kernel, and the eighth through both kernels (the lanes
    kernel a sweep of the paper's vehicle runs, and the vehicle kernel of the bogie and the
    wagon), measured side by side; the bogie and the wagon on a rigid track too (no
    convolution at all: the step's own cost, the rest being the coupled history)."""
    distance = 60.0 if quick else 300.0
    fixed = {"irregularity.rms_mm": 2.19, "run.speed_kmh": 80.0, "run.distance_m": distance}
    axes = {"static_friction_kn": [0.5 * i for i in range(1, 9)]}
    out = {}
    groups = {}
    for preset in ("paper", "bogie", "wagon"):
        (task,) = sweep.plan(spec_mod.SweepSpec("vehicles", preset, fixed, axes))
        groups[preset] = sweep.prepare_group(task)
    for preset in ("bogie", "wagon"):
        rigid = {**fixed, "track.model": "rigid"}
        (task,) = sweep.plan(spec_mod.SweepSpec("vehicles", preset, rigid, axes))
        groups[f"{preset}, rigid track"] = sweep.prepare_group(task)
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
        "bogie, rigid track": lambda: groups["bogie, rigid track"].run(slice(0, 8)),
        "wagon, rigid track": lambda: groups["wagon, rigid track"].run(slice(0, 8)),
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
    return {
        "distance_m": distance,
        "lanes": 8,
        "steps": paper.grid.n_steps,
        "cases": out,
        "memory": _wagon_memory(fixed, axes, (distance, 2 * distance)),
    }


def _wagon_memory(fixed, axes, distances):
    """The peak of what Python allocates (tracemalloc: every numpy array, the kernel's
    outputs among them) while one wagon work item of 8 lanes runs, at each distance, beside
    its inputs (the profile under the wheels) and its filtered outputs: what grows with
    the run's length."""
    rows = {}
    for distance in distances:
        spec = spec_mod.SweepSpec("vehicles", "wagon", {**fixed, "run.distance_m": distance}, axes)
        (task,) = sweep.plan(spec)
        group = sweep.prepare_group(task)
        group.run(slice(0, 8))  # compile or load, outside the trace
        tracemalloc.start()
        group.run(slice(0, 8))
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        rows[f"{distance:g}"] = {
            "steps": group.grid.n_steps,
            "peak_mb": peak / 1e6,
            "profile_mb": group.r.nbytes / 1e6,
        }
    return rows
