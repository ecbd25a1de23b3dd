"""The compiled kernel against the naive reference (tests/naive.py) and its invariants."""

import numpy as np
import pytest

import naive
from frictionride import kernel, resolve, simulation
from frictionride.track import compute_green_function
from util import rel_max_diff

PAIRS = (
    ("zc", kernel.ZC),
    ("zw", kernel.ZW),
    ("ac", kernel.AC),
    ("aw", kernel.AW),
    ("dq", kernel.DQ),
    ("w", kernel.W),
    ("ff", kernel.FF),
)


def _setup(overrides, tolerance=None):
    # the naive reference writes the paper's eq. (15), i.e. the trapezoid weights
    params = resolve(
        "paper", {"run.convolution_quadrature": "trapezoid", "run.lead_in_m": 0.0, **overrides}
    )
    grid = simulation.time_grid(params)
    tol = params["track.green_tolerance"] if tolerance is None else tolerance
    green = compute_green_function(
        params["track.bending_stiffness_nm2"],
        params["track.mass_per_length_kg_per_m"],
        params["track.foundation_stiffness_n_per_m2"],
        params["track.foundation_damping_ns_per_m2"],
        params.speed_ms,
        params["run.dt_s"],
        tol,
    )
    prof = simulation.profile_for(params)
    r = prof(grid.t_s * params.speed_ms)
    v0 = params.speed_ms * float(prof.slope(0.0))
    return params, grid, green, r, v0


def _naive(params, green, r, v0, *, locked=False, history=None):
    return naive.run(
        green.g_m_per_ns,
        params["run.dt_s"],
        r,
        v0,
        mc=params["vehicle.carbody_mass_kg"],
        mw=params["vehicle.wheel_mass_kg"],
        ko=params["vehicle.suspension_stiffness_n_per_m"],
        co=params["vehicle.suspension_damping_ns_per_m"],
        fs=params.static_friction_n,
        fk=params.kinetic_friction_n,
        kh=params["vehicle.contact_stiffness_n_per_m"],
        friction=params["vehicle.friction"],
        locked=locked,
        history=history,
    )


LINEAR_CASES = {
    # a static friction no force can reach: the suspension stays locked
    "locked": ({"static_friction_kn": 1e9}, True),
    "no_friction": ({"vehicle.friction": False}, False),
    "viscous": ({"vehicle.friction": False, "vehicle.suspension_damping_ns_per_m": 4e4}, False),
}


@pytest.mark.parametrize("method", ["direct", "recursive"])
@pytest.mark.parametrize("case", sorted(LINEAR_CASES))
@pytest.mark.parametrize("speed_kmh", [60.0, 160.0])
def test_linear_cases_match_naive_full_history(case, speed_kmh, method):
    """A run shorter than the Green's function's length: the direct convolution is the whole
    history, as in the naive eq. (15); the recursive one replaces all but its first weights
    by fitted exponentials (fit tolerance 1e-10 of the largest weight)."""
    extra, locked = LINEAR_CASES[case]
    params, grid, green, r, v0 = _setup(
        {
            "run.speed_kmh": speed_kmh,
            "run.convolution": method,
            "run.distance_m": speed_kmh / 3.6 * 0.15,
            **extra,
        }
    )
    assert grid.n_steps < green.g_m_per_ns.size - 2
    out = simulation.run_kernel(params, green, r, v0)
    ref = _naive(params, green, r, v0, locked=locked)
    for name, row in PAIRS:
        if name == "ff" and not locked:
            continue
        assert rel_max_diff(out[row], ref[name]) < 1e-9, name
    assert np.all(out[kernel.STICK] == (1.0 if locked else 0.0))


@pytest.mark.parametrize("case", ["locked", "no_friction"])
def test_truncated_history_matches_naive_truncated(case):
    """A run three times longer than a (deliberately short) truncation: the kernel's cut
    history is the naive sum restricted to the same lags, and the cut itself costs about
    the tolerance."""
    extra, locked = LINEAR_CASES[case]
    tol = 1e-4
    params, grid, green, r, v0 = _setup(
        {"run.speed_kmh": 120.0, "run.distance_m": 10.0, "run.convolution": "direct", **extra},
        tolerance=tol,
    )
    big_l = green.g_m_per_ns.size - 2
    assert grid.n_steps > 3 * big_l
    out = simulation.run_kernel(params, green, r, v0)
    cut = _naive(params, green, r, v0, locked=locked, history=big_l)
    for name, row in PAIRS:
        if name == "ff" and not locked:
            continue
        assert rel_max_diff(out[row], cut[name]) < 1e-9, name
    # the whole history, with a Green's function long enough for the run
    *_, long_green, _, _ = _setup(
        {"run.speed_kmh": 120.0, "run.distance_m": 10.0, **extra}, tolerance=1e-14
    )
    full = _naive(
        params,
        long_green,
        r,
        v0,
        locked=locked,
        history=min(long_green.g_m_per_ns.size - 2, grid.n_steps),
    )
    err = rel_max_diff(out[kernel.DQ], full["dq"])
    assert err < 20 * tol


def _invariants(out, fs, fk):
    stick = out[kernel.STICK] > 0.5
    v_rel = out[kernel.VC] - out[kernel.VW]
    ff = out[kernel.FF]
    assert np.all(v_rel[stick] == 0.0)
    assert np.all(np.abs(ff[stick]) <= fs * (1 + 1e-12))
    slip = ~stick
    assert np.allclose(np.abs(ff[slip]), fk, rtol=1e-12, atol=0)
    assert np.all(ff[slip] * v_rel[slip] <= 0.0)
    # Ff opposes the relative motion wherever the bodies move apart
    moving = slip & (v_rel != 0.0)
    assert np.all(np.sign(ff[moving]) == -np.sign(v_rel[moving]))


@pytest.mark.parametrize(
    "speed_kmh,fs_kn", [(120.0, None), (120.0, 2.6), (80.0, 1.0), (160.0, 4.0)]
)
def test_friction_invariants_on_every_step(speed_kmh, fs_kn):
    over = {"run.speed_kmh": speed_kmh, "run.distance_m": 150.0}
    if fs_kn is not None:
        over["static_friction_kn"] = fs_kn
    params, grid, green, r, v0 = _setup(over)
    out = simulation.run_kernel(params, green, r, v0)
    stick = out[kernel.STICK] > 0.5
    assert 0.02 < stick.mean() < 0.98, "the case must alternate stick and slip"
    assert np.count_nonzero(stick[:-1] & ~stick[1:]) > 5
    _invariants(out, params.static_friction_n, params.kinetic_friction_n)


def test_equations_of_motion_hold_on_every_step():
    """Newton's laws (docs/theory/oscillator.md, "Oscillator and friction") recovered from the kernel's
    recorded series:
    Mc ac = Fe + Ff and Mw aw = -dQ - Fe - Ff, and the contact equation."""
    params, grid, green, r, v0 = _setup({"run.speed_kmh": 120.0, "run.distance_m": 100.0})
    out = simulation.run_kernel(params, green, r, v0)
    mc, mw = params["vehicle.carbody_mass_kg"], params["vehicle.wheel_mass_kg"]
    fe, ff, dq = out[kernel.FE], out[kernel.FF], out[kernel.DQ]
    scale = np.max(np.abs(dq))
    assert np.max(np.abs(mc * out[kernel.AC] - fe - ff)) < 1e-9 * scale
    assert np.max(np.abs(mw * out[kernel.AW] + dq + fe + ff)) < 1e-9 * scale
    kh = params["vehicle.contact_stiffness_n_per_m"]
    assert np.max(np.abs(dq - kh * (out[kernel.ZW] - out[kernel.W] - r))) < 1e-6 * scale


def test_stick_slip_agrees_statistically_with_naive():
    """The naive switches at step boundaries only, which moves every switching instant by up
    to a step: compare the effective acceleration over seeds, not series (docs/theory/measures.md,
    "Stick-slip sensitivity"). The bound is 1e-3 run by run (measured here: under 1e-4)."""
    rel = []
    for seed in range(4):
        params, grid, green, r, v0 = _setup(
            {"run.speed_kmh": 120.0, "run.distance_m": 40.0, "irregularity.seed": seed}
        )
        out = simulation.run_kernel(params, green, r, v0)
        ref = _naive(params, green, r, v0, history=green.g_m_per_ns.size - 2)
        stick = out[kernel.STICK] > 0.5
        assert 0.02 < stick.mean() < 0.98
        a_k = np.sqrt(np.mean(out[kernel.AC] ** 2))
        a_n = np.sqrt(np.mean(ref["ac"] ** 2))
        rel.append((a_k - a_n) / a_n)
        assert abs(np.mean(stick) - np.mean(ref["stick"])) < 0.03
    rel = np.array(rel)
    assert np.all(np.abs(rel) < 1e-3), rel
    assert abs(rel.mean()) < 5e-4, rel
