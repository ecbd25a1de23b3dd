"""The convergence section: the step-convergence table."""

from __future__ import annotations

import json
import math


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


#: The vehicles' step-convergence cases: halving steps from twice the paper's, 40 m from
#: t = 0 (no lead-in, so that every run's section starts at the same time), seed 2.
VEHICLE_STEPS_S = (1e-4, 5e-5, 2.5e-5, 1.25e-5, 6.25e-6)
VEHICLE_FRICTION_KN = (1.0, 1.5, 2.5)


def vehicle_convergence(quick):
    """a_eff of the bogie and the wagon in stick-slip at halving steps (the friction levels
    of a case side by side, one sweep group per step): the successive differences, the
    observed orders log2(d_i / d_{i+1}) and the slip events at every step, per vehicle,
    speed and Fs. tests/test_vehicle_events.py asserts the orders on the first four steps."""
    from frictionride.convergence import vehicle_ladder

    steps = VEHICLE_STEPS_S[:3] if quick else VEHICLE_STEPS_S
    rows = []
    for preset in ("bogie", "wagon"):
        for kmh in (80.0, 120.0):
            runs = vehicle_ladder(preset, kmh, VEHICLE_FRICTION_KN, steps)
            for k, fs in enumerate(VEHICLE_FRICTION_KN):
                a = [runs[dt][k]["a_eff_ms2"] for dt in steps]
                d = [abs(x - y) for x, y in zip(a, a[1:])]
                rows.append(
                    {
                        "vehicle": preset,
                        "speed_kmh": kmh,
                        "static_friction_kn": fs,
                        "a_eff_ms2": a[-1],
                        "differences_ms2": d,
                        "orders": [
                            math.log2(x / y) if x > 0 and y > 0 else math.nan
                            for x, y in zip(d, d[1:])
                        ],
                        "slip_events": [runs[dt][k]["slip_events"] for dt in steps],
                    }
                )
    return {"steps_s": list(steps), "rows": rows}
