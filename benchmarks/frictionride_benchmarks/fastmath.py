"""The fastmath section: the kernel under both compilation contracts, side by side."""

from __future__ import annotations

import time

import numpy as np

from frictionride import kernel, simulation

from .common import _NO_SERIES, PAPER_120, _friction_lanes, _kernel_case, _kernel_compiled_with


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
