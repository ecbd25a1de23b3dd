"""The sweep_kernel section: the kernel at a sweep group's shape, per step and run."""

from __future__ import annotations

from .common import PAPER_120, _lanes_timing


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
