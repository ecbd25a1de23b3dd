"""What another machine changes (issue 22 item 2), shown on this one.

Every value on a run's path whose last bits follow the CPU or a library's version goes through
:func:`frictionride.arithmetic.routed`: the BLAS and LAPACK calls (the tail's fit, the
quadratures' Gauss-Legendre nodes, the sqrt quadrature's moments, the vehicles' step
matrices), numpy's SIMD-dispatched transcendental functions of the profile's synthesis, the
FFTs and the filter designs. Another CPU or library version moves such values by a few units
in the last place. Here each run is made once as it is and several times with every routed
result moved by up to ``ULPS`` units in the last place (each element independently, a seeded
draw per variant), in fresh processes with empty caches, and every output must stay within the
cross-machine tolerances stated in :data:`CROSS_MACHINE_TOLERANCE` (the README's table, "Results
across machines"). A run that differs more on another machine, with the same inputs, breaks
the promise.

The cases are linear (the friction element removed; the suspension locked) and stick-slip
(one wheel and the bogie's two, 60 m and the paper's 500 m). Stick-slip was expected to
amplify a perturbation (a moved switching instant), but the kernel finds each switching
instant within its step, so a run's outputs move smoothly with its inputs: measured, a
relative change of 1e-12 of the static friction force moved ``a_eff_ms2`` by at most
1.6e-12 of its value over 24 stick-slip runs of 200 m (80 and 120 km/h, 1, 2.5 and 4 kN, 4
seeds), and no run changed its number of slip events. One promise covers both kinds.

Also here: no module outside ``frictionride.arithmetic`` calls BLAS or LAPACK itself (an
AST check of every source file), so no new route escapes the routing.
"""

from __future__ import annotations

import ast
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve()
SRC = HERE.parent.parent / "src" / "frictionride"

#: how far each routed result is moved: up to this many units in the last place
ULPS = 4
#: perturbed variants per case
VARIANTS = 3

#: The promise: the largest relative difference between two machines of any summary value
#: (``default``), and of the tail fit's achieved error, itself a rounding-level residual
#: (``fit_error``). Measured here with :data:`ULPS`-ulp perturbations of every routed value,
#: 6 variants of the 7 cases: at most 5.0e-12 (``a_wb_rms_ms2``) and 1.3e-3
#: (``fit_error``); against the reference made on an AVX-512 Xeon with other library
#: versions (tests/data/paper_reference_avx512.json), at most 7.4e-13
#: (``hf_energy_fraction``) and 6.7e-4 (``fit_error``) (README, "Results across machines").
CROSS_MACHINE_TOLERANCE = {"default": 1e-10, "fit_error": 1e-2}
_ABSOLUTE: set[str] = set()
#: values that describe the run or count its events: the same everywhere
_EXACT = {
    "speed_kmh",
    "static_friction_kn",
    "kinetic_friction_kn",
    "seed",
    "distance_m",
    "static_load_kn",
    "dt_s",
    "steps",
    "lead_in_steps",
    "section_start_m",
    "exact_steps",
    "exponential_terms",
    "fit_decimation",
    "slip_events",
    "contact_loss_steps",
    "contact_loss_events",
    "switch_order",
    "unsettled_steps",
    "unconverged_contact_steps",
}

CASES = {
    # the friction element removed: a linear system from the profile to every output
    "linear": {"run.speed_kmh": 120.0, "run.distance_m": 60.0, "vehicle.friction": False},
    # the paper's friction at 60 km/h: the suspension never slips
    "locked": {"run.speed_kmh": 60.0, "run.distance_m": 60.0},
    "stick_slip_120": {"run.speed_kmh": 120.0, "run.distance_m": 60.0},
    "stick_slip_80": {"run.speed_kmh": 80.0, "run.distance_m": 60.0, "static_friction_kn": 1.5},
    # the paper's length: 500 m, where a moved switching instant has time to show
    "stick_slip_500m": {"run.speed_kmh": 100.0, "static_friction_kn": 3.0},
    # two wheels coupled through the rail, slipping
    "bogie": {
        "preset": "bogie",
        "static_friction_kn": 1.5,
        "run.speed_kmh": 80.0,
        "run.distance_m": 20.0,
        "run.lead_in_m": 0.0,
        "run.dt_s": 1e-4,
    },
}

#: the routes each case must pass through (and so perturb)
_ROUTES = {
    "svd",
    "eigvals",
    "pinv",
    "lstsq",
    "matmul",
    "leggauss",
    "cos",
    "exp",
    "arctan2",
    "fft",
    "roots",
}
_VEHICLE_ROUTES = {"inv", "solve"}


def tolerance(key: str) -> float:
    return CROSS_MACHINE_TOLERANCE.get(key, CROSS_MACHINE_TOLERANCE["default"])


def outside_the_promise(reference: dict, other: dict) -> dict:
    """``{key: (reference, other, measure, tolerance)}`` for every summary value of ``other``
    outside the promise (``measure`` the relative difference; a value missing from either
    is outside)."""
    out = {}
    for key in set(reference) ^ set(other):
        out[key] = (reference.get(key), other.get(key), math.inf, 0.0)
    for key, a in reference.items():
        if key not in other:
            continue
        b = other[key]
        if key in _EXACT:
            if not (a == b or (math.isnan(a) and math.isnan(b))):
                out[key] = (a, b, math.inf, 0.0)
            continue
        if math.isnan(a) or math.isnan(b):
            if math.isnan(a) != math.isnan(b):
                out[key] = (a, b, math.inf, 0.0)
            continue
        scale = 1.0 if key in _ABSOLUTE else max(abs(a), abs(b))
        measure = abs(a - b) / scale if scale else 0.0
        if measure > tolerance(key):
            out[key] = (a, b, measure, tolerance(key))
    return out


def _env(tmp: Path, name: str, variant: int | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "FRICTIONRIDE_CACHE_DIR"}
    env["FRICTIONRIDE_CACHE_DIR"] = str(tmp / name)  # empty: every routed value made afresh
    if variant is not None:
        env["FRICTIONRIDE_TEST_PERTURB_SEED"] = str(variant)
    return env


def _spawn(tmp: Path, name: str, variant: int | None):
    return subprocess.Popen(
        [sys.executable, str(HERE), json.dumps(CASES)],
        env=_env(tmp, name, variant),
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )


def _finish(proc, what: str) -> dict:
    out, err = proc.communicate(timeout=1200)
    assert proc.returncode == 0, f"{what} failed:\n{err[-4000:]}"
    return json.loads(out.splitlines()[-1])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The cases as they are, and :data:`VARIANTS` perturbed variants, two processes at a
    time."""
    tmp = tmp_path_factory.mktemp("cross_machine")
    jobs = [("reference", None)] + [(f"variant{v}", v) for v in range(1, VARIANTS + 1)]
    done = {}
    for i in range(0, len(jobs), 2):
        procs = [(name, _spawn(tmp, name, v)) for name, v in jobs[i : i + 2]]
        done.update({name: _finish(p, name) for name, p in procs})
    return done


def test_every_route_is_perturbed(runs):
    for name, result in runs.items():
        if name == "reference":
            assert result["routes"] == {}, "the reference run was perturbed"
            continue
        for case in CASES:
            seen = set(result["routes"][case])
            expected = _ROUTES | (_VEHICLE_ROUTES if case == "bogie" else set())
            missing = expected - {r.split(":")[0] for r in seen}
            assert not missing, f"{case}: routes not passed through: {missing}"
            assert any(r.startswith("design:") for r in seen)


@pytest.mark.parametrize("case", CASES)
def test_outputs_stay_within_the_cross_machine_tolerance(runs, case):
    reference = runs["reference"]["summaries"][case]
    moved = False
    for v in range(1, VARIANTS + 1):
        other = runs[f"variant{v}"]["summaries"][case]
        outside = outside_the_promise(reference, other)
        assert not outside, f"{case}, variant {v}: outside the promise: {outside}"
        moved |= other["a_eff_ms2"] != reference["a_eff_ms2"]
    # the perturbation reached the outputs: without it this test would check nothing
    assert moved, f"{case}: no variant moved a_eff_ms2 at all"


def test_the_promise_flags_a_value_outside_it():
    reference = {"a_eff_ms2": 0.2, "speed_kmh": 80.0, "slip_events": 12.0, "fit_error": 4e-11}
    inside = {**reference, "a_eff_ms2": 0.2 * (1 + 5e-11), "fit_error": 4.01e-11}
    assert outside_the_promise(reference, inside) == {}
    assert set(outside_the_promise(reference, {**inside, "a_eff_ms2": 0.2 * (1 + 2e-10)})) == {
        "a_eff_ms2"
    }
    assert set(outside_the_promise(reference, {**inside, "fit_error": 4.5e-11})) == {"fit_error"}
    assert set(outside_the_promise(reference, {**inside, "slip_events": 13.0})) == {"slip_events"}
    assert set(outside_the_promise(reference, {**inside, "speed_kmh": 80.5})) == {"speed_kmh"}
    assert set(outside_the_promise(reference, {**inside, "dq_min_n": -1.0})) == {"dq_min_n"}
    nan = {**inside, "a_eff_ms2": math.nan}
    assert set(outside_the_promise(reference, nan)) == {"a_eff_ms2"}


# ------------------------------------------------------------------------------------------
# no BLAS or LAPACK outside frictionride.arithmetic


def _blas_calls(tree: ast.AST) -> list[str]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
            found.append(f"line {node.lineno}: the @ operator")
        elif (
            isinstance(node, ast.Attribute)
            and node.attr in ("linalg", "leggauss", "dot")
            and not (isinstance(node.value, ast.Name) and node.value.id == "arithmetic")
        ) or (
            # numpy's roots (the companion matrix's eigenvalues); a spline's own .roots()
            # (scipy's closed forms for the quadratic pieces of a cubic's derivative) is not
            isinstance(node, ast.Attribute)
            and node.attr == "roots"
            and isinstance(node.value, ast.Name)
            and node.value.id in ("np", "numpy")
        ):
            found.append(f"line {node.lineno}: .{node.attr}")
        elif isinstance(node, ast.ImportFrom) and node.module and "linalg" in node.module:
            found.append(f"line {node.lineno}: from {node.module} import")
        elif isinstance(node, ast.Import) and any("linalg" in a.name for a in node.names):
            found.append(f"line {node.lineno}: import linalg")
    return found


def test_no_module_but_arithmetic_calls_blas_or_lapack():
    offenders = {}
    for path in sorted(SRC.glob("*.py")):
        if path.name == "arithmetic.py":
            continue
        found = _blas_calls(ast.parse(path.read_text(), str(path)))
        if found:
            offenders[path.name] = found
    assert not offenders, f"route these through frictionride.arithmetic: {offenders}"


def test_the_blas_check_finds_each_kind_of_call():
    code = "import numpy as np\nx = a @ b\ny = np.linalg.inv(a)\nz = np.polynomial.legendre.leggauss(3)\n"
    assert len(_blas_calls(ast.parse(code))) == 3
    assert _blas_calls(ast.parse("from scipy.linalg import solve\n"))
    assert not _blas_calls(ast.parse("x, w = arithmetic.leggauss(4)\n"))
    assert _blas_calls(ast.parse("p = np.roots([1.0, 2.0, 3.0])\n"))


# ------------------------------------------------------------------------------------------
# the subprocess


def _perturbation(seed: int, seen: set):
    import numpy as np

    rng = np.random.default_rng(seed)

    def nudge(x):
        if isinstance(x, tuple):
            return tuple(nudge(v) for v in x)
        if isinstance(x, list):
            return [nudge(v) for v in x]
        if isinstance(x, float):
            return float(nudge(np.float64(x)))
        if not isinstance(x, (np.ndarray, np.floating, np.complexfloating)):
            return x
        a = np.asarray(x)
        if a.dtype.kind == "c":
            return (nudge(a.real) + 1j * nudge(a.imag)).astype(a.dtype)
        if a.dtype.kind != "f":
            return x
        steps = rng.integers(-ULPS, ULPS + 1, size=a.shape)
        out = a + steps * np.spacing(np.abs(a))
        return out if isinstance(x, np.ndarray) else out.dtype.type(out)

    def hook(name, value):
        seen.add(name)
        return nudge(value)

    return hook


def _child(cases: dict) -> dict:
    from frictionride import arithmetic

    seed = os.environ.get("FRICTIONRIDE_TEST_PERTURB_SEED")
    at_import: set = set()
    if seed is not None:  # also the values modules compute as they are imported
        arithmetic.perturbation = _perturbation(int(seed) * 1000, at_import)
    from frictionride.simulation import simulate

    summaries, routes = {}, {}
    for name, overrides in cases.items():
        seen: set = set(at_import)
        if seed is not None:
            arithmetic.perturbation = _perturbation(int(seed) * 1000 + len(routes) + 1, seen)
        overrides = dict(overrides)
        run = simulate(overrides.pop("preset", "paper"), overrides)
        summaries[name] = {
            k: float(v)
            for k, v in run.summary.items()
            if isinstance(v, (int, float)) and not isinstance(v, bool) and k != "elapsed_s"
        }
        if seed is not None:
            routes[name] = sorted(seen)
        # a fresh process would redesign the filters: forget this one's
        from frictionride import comfort, standards

        for fn in (
            comfort._wb_sos,
            comfort._resampling_filter,
            comfort._wb_zi,
            standards._wb_settling_s,
        ):
            fn.cache_clear()
    return {"summaries": summaries, "routes": routes}


if __name__ == "__main__":
    print(json.dumps(_child(json.loads(sys.argv[1]))))
