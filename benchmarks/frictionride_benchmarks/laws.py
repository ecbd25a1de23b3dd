"""The laws section: the friction and contact laws at the Fig. 12 group's shape."""

from __future__ import annotations

import time

import numpy as np

from frictionride import simulation

from .common import _NO_SERIES, PAPER_120, _kernel_case

#: The laws the kernel takes, as overrides of the paper preset.
LAWS = {
    "constant": {},
    "lenoir": {"vehicle.friction_law": "lenoir"},
    "stribeck": {"vehicle.friction_law": "stribeck"},
    "hertz": {"contact.law": "hertz"},
    "lenoir_hertz": {"vehicle.friction_law": "lenoir", "contact.law": "hertz"},
}


def laws(quick):
    """The lanes kernel under each friction and contact law, one core, in the Fig. 12 group
    shape (40 friction lanes of 0.25-10 kN, 80 and 120 km/h; 500 m, 100 m in quick mode):
    ns per step-run and the ratio to the constant law on the same lanes. The laws are
    interleaved, each time the best of several calls in this process's CPU time (the
    machine is shared)."""
    import numba

    dist = 100.0 if quick else 500.0
    rounds = 3 if quick else 5
    rows = []
    previous = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        for speed in (80.0, 120.0):
            over = {**PAPER_120, "run.speed_kmh": speed, "run.distance_m": dist}
            calls = {}
            for name, law in LAWS.items():

                def vehicle_of(params, law=law):
                    return [
                        simulation.lane_vehicle(params.replace({**law, "static_friction_kn": f}))
                        for f in np.linspace(0.25, 10.0, 40)
                    ]

                call, r, m, n_steps, *_ = _kernel_case(over, "recursive", vehicle_of)
                call(np.ascontiguousarray(r[:50]), _NO_SERIES)  # warm-up: compiled, cached
                calls[name] = (call, r, m, n_steps)
            best = dict.fromkeys(LAWS, np.inf)
            for _ in range(rounds):
                for name, (call, r, *_rest) in calls.items():
                    t0 = time.process_time()
                    call(r, _NO_SERIES)
                    best[name] = min(best[name], time.process_time() - t0)
            for name, (_, _, m, n_steps) in calls.items():
                rows.append(
                    {
                        "law": name,
                        "speed_kmh": speed,
                        "lanes": m,
                        "steps": n_steps,
                        "ns_per_step_run": best[name] / (m * n_steps) * 1e9,
                        "over_constant": best[name] / best["constant"],
                    }
                )
    finally:
        numba.set_num_threads(previous)
    return rows
