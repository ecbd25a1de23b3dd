"""The accuracy section: the recursive tail against the direct sum."""

from __future__ import annotations

import numpy as np

from frictionride import kernel

from .common import PAPER_120, _rel, _time_run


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
