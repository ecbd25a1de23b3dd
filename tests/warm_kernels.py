"""Fill numba's disk cache before the test session's workers start (tests/conftest.py).

Under pytest-xdist each worker is a process of its own, and numba's disk cache has no lock:
two workers that reach a kernel not yet compiled both compile it, side by side, and so do
the subprocesses of the CLI and notebook tests. This script runs the production paths that
compile the kernels (a sweep group of each vehicle on the beam track, the paper's eighth
through the vehicle kernel), each a few metres long, so that every later process loads them.
``python tests/warm_kernels.py PART`` runs one part; conftest.py runs the parts side by
side, one per core. It checks nothing: a failure here is only reported, and the tests
then compile (and fail) on their own.
"""

from __future__ import annotations

import sys

#: the parts, each a list of presets; "eighth" is the paper's vehicle through the vehicle
#: kernel. Each part starts its first kernel with the track's (the Green's function's and
#: the cross functions') compilation, which the other part then loads.
PARTS = {"a": ["paper", "wagon"], "b": ["bogie", "eighth"]}


def _warm(preset: str) -> None:
    from frictionride import simulation, spec, sweep
    from frictionride.parameters import resolve

    short = {"run.distance_m": 2.0, "run.lead_in_m": 0.5}
    if preset == "eighth":
        simulation.simulate_vehicle(resolve("paper", short), series=False)
        return
    (task,) = sweep.plan(spec.SweepSpec("warm", preset, short, {"static_friction_kn": [1.0]}))
    sweep.compute_group(task)


if __name__ == "__main__":
    for name in PARTS[sys.argv[1]]:
        _warm(name)
