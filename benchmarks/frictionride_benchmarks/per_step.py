"""The per_step section: one run's cost per step, by convolution method."""

from __future__ import annotations

from .common import PAPER_120, _time_run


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
