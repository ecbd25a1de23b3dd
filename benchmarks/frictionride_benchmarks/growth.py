"""The growth section: how the cost grows with the run's length, by method."""

from __future__ import annotations

from .common import PAPER_120, _time_run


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
