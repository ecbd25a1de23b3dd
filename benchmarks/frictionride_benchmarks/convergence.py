"""The convergence section: the step-convergence table."""

from __future__ import annotations

import json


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
