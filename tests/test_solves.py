"""Exact solves, or refusal: the kernel's iterative solves on every layout.

1. The coupled contact equations of a vehicle with Hertzian wheels (kernel._coupled_contacts,
   Newton on the vector of compressions) against scipy's root finder on the same equations
   written in the forces, with wheels in flight and strong coupling.
2. Each Newton solve says when it did not settle: the eighth's contact and Stribeck slip
   velocity and the vehicles' coupled contacts, given one pass (their Python source, the
   compiled kernels' own), miss; with the kernel's passes they settle on the equations.
3. A run whose Newton solve does not settle is refused, for real in the compiled kernels: a
   profile sample that is not a number leaves the Hertzian contact unsolved from that
   step, and the eighth and the bogie refuse it, naming the step.
"""

import numpy as np
import pytest
from scipy import optimize

from frictionride import kernel, simulate, simulation
from frictionride.errors import ParameterError

# one wheelset's Hertz law at the static load: Q0 (N), kH (N/m), so d0 = 3/2 Q0/kH and
# C_H = Q0 / d0^(3/2)
Q0_N = 1.0e5
KH_N_PER_M = 1.5e9


def _system(n_c, hertz, coupling, rng):
    """A lane of n_c wheels: contact table, coefficients and the step's coupling matrix."""
    contacts = np.zeros((n_c, len(kernel.CONTACT_FIELDS)))
    contacts[:, kernel.CKH] = KH_N_PER_M
    contacts[:, kernel.CHZ] = np.asarray(hertz, dtype=float)
    contacts[:, kernel.CQ0] = Q0_N * (1.0 + 0.2 * rng.random(n_c))
    c0mat = 1.1e-11 * (np.eye(n_c) + coupling * (rng.random((n_c, n_c)) - 0.5))
    d0 = 1.5 * contacts[:, kernel.CQ0] / KH_N_PER_M
    coef = np.stack(
        [
            1.0 / (1.0 + KH_N_PER_M * np.diag(c0mat)),
            contacts[:, kernel.CQ0] / d0**1.5,
            d0,
        ],
        axis=1,
    )
    return contacts, coef, c0mat


def _reference_forces(e0, contacts, c0mat):
    """The contact equations solved by scipy in the dynamic forces dQ: the compression of
    wheel i is d0_i + e0_i - Sum_j c0[i, j] dQ_j; a Hertzian wheel carries
    Q0 (delta / d0)^(3/2) for a compression delta > 0 and nothing in flight, a linear one
    kH times its dynamic compression."""
    q0 = contacts[:, kernel.CQ0]
    kh = contacts[:, kernel.CKH]
    d0 = 1.5 * q0 / kh
    hertz = contacts[:, kernel.CHZ] != 0.0

    def residual(dq):
        dynamic = e0 - c0mat @ dq
        total = d0 + dynamic
        carried = np.where(hertz, q0 * (np.maximum(total, 0.0) / d0) ** 1.5 - q0, kh * dynamic)
        return (carried - dq) / Q0_N

    start = kh * e0 / (1.0 + kh * np.diag(c0mat))
    sol = optimize.root(residual, start, method="hybr", options={"xtol": 1e-13})
    # (scipy may say it cannot improve further; the residual says whether it is solved)
    assert np.max(np.abs(residual(sol.x))) < 1e-12, sol.message
    dq = sol.x
    return dq, np.where(hertz, d0 + e0 - c0mat @ dq, 0.0)


@pytest.mark.parametrize("coupling", [0.0, 0.3, 1.0], ids=["weak", "strong", "stronger"])
@pytest.mark.parametrize("hertz", [(1, 1, 1, 1), (1, 0, 1, 0)], ids=["hertz", "hertz and linear"])
def test_coupled_contacts_solve_the_equations_scipy_does(hertz, coupling):
    """Random excesses, some of them so negative that their wheel flies, and the last step's
    forces far off as the start: the compiled Newton solve meets scipy's root to 1e-9 of the
    static load in every force and to 1e-15 m in every compression, and settles."""
    rng = np.random.default_rng(7)
    n_c = len(hertz)
    flown = 0
    for trial in range(40):
        contacts, coef, c0mat = _system(n_c, hertz, coupling, rng)
        d0 = coef[:, 2]
        e0 = d0 * (2.5 * rng.random(n_c) - 1.6)  # from deep flight to twice the static load
        dq = Q0_N * (rng.random(n_c) - 0.5)  # the start: a last step far off
        gaps = np.empty(n_c)
        miss = kernel._coupled_contacts(
            e0, c0mat, contacts, coef, dq, gaps, np.empty((n_c, n_c)), np.empty(n_c)
        )
        want_dq, want_gaps = _reference_forces(e0, contacts, c0mat)
        assert miss == 0.0, trial
        np.testing.assert_allclose(dq, want_dq, rtol=0, atol=1e-9 * Q0_N, err_msg=str(trial))
        np.testing.assert_allclose(gaps, want_gaps, rtol=0, atol=1e-15, err_msg=str(trial))
        hertzian = contacts[:, kernel.CHZ] != 0.0
        flying = hertzian & (want_gaps <= 0.0)
        assert np.all(dq[flying] == -contacts[flying, kernel.CQ0])  # in flight, exactly none
        assert np.all(dq[hertzian] >= -contacts[hertzian, kernel.CQ0])
        flown += int(np.count_nonzero(flying))
    assert flown > 0  # flight was under test


def test_an_uncoupled_lane_is_each_wheels_own_solve():
    """With no coupling the vector solve gives each wheel's own Newton solve
    (kernel._contact, the eighth's) to the last bits but a few."""
    rng = np.random.default_rng(3)
    contacts, coef, c0mat = _system(4, (1, 1, 1, 1), 0.0, rng)
    for _ in range(20):
        e0 = coef[:, 2] * (2.0 * rng.random(4) - 0.8)
        dq = np.zeros(4)
        gaps = np.empty(4)
        kernel._coupled_contacts(e0, c0mat, contacts, coef, dq, gaps, np.empty((4, 4)), np.empty(4))
        for i in range(4):
            own, gap, miss = kernel._contact.py_func(
                e0[i],
                contacts[i, kernel.CKH],
                coef[i, 0],
                1.0,
                coef[i, 1],
                coef[i, 2],
                contacts[i, kernel.CQ0],
                c0mat[i, i],
            )
            assert miss == 0.0
            assert dq[i] == pytest.approx(own, rel=0, abs=1e-9)
            assert gaps[i] == pytest.approx(gap, rel=0, abs=1e-18)


# --------------------------------------------------------------------------------------------
# 2. every Newton solve says when it did not settle


def _contact_args(e):
    rng = np.random.default_rng(1)
    contacts, coef, c0mat = _system(1, (1,), 0.0, rng)
    return (
        e,
        contacts[0, kernel.CKH],
        coef[0, 0],
        1.0,
        coef[0, 1],
        coef[0, 2],
        contacts[0, kernel.CQ0],
        c0mat[0, 0],
    )


def _slip_args():
    # a slip of the paper's step: the relative velocity of the eighth under Stribeck friction
    # (fs, fk 2 and 1 kN, v_s 0.01 m/s, exponent 2), started from rest
    mc, mw = 4.0e4, 1.5e3
    inv_mu = (mc + mw) / (mc * mw)
    return (0.0, 0.5, 1e-4, 2e-3, 1.0, 1e4, 1.8e6, 3.0e4, 2e3, 1e3, kernel.STRIBECK, 0.01, 2.0,
            inv_mu, 1.0, False)  # fmt: skip


def test_each_newton_solve_says_when_it_did_not_settle(monkeypatch):
    """Given one pass, the eighth's Hertzian contact, its Stribeck slip velocity and the
    vehicles' coupled contacts each report a miss (1.0); with the kernel's passes they
    settle, on their equations: the contact carries C_H (d0 + d)^(3/2) - Q0 with
    d = e - c0 dQ, the slip velocity meets its trapezoid."""
    e = 3e-5
    q, total, miss = kernel._contact.py_func(*_contact_args(e))
    _, kh, _, _, ch, d0, q0, c0 = _contact_args(e)
    assert miss == 0.0
    assert q == pytest.approx(ch * (d0 + e - c0 * q) ** 1.5 - q0, rel=1e-13)
    assert total == pytest.approx(d0 + e - c0 * q, rel=1e-13)
    args = _slip_args()
    v, force, miss = kernel._slip_velocity.py_func(*args)
    v0, a0, h, zr, s, p1, ko, co, fs, fk, _, vs, dex, inv_mu, _, _ = args
    f_v = fk + (fs - fk) * np.exp(-((abs(v) / vs) ** dex))
    assert miss == 0.0 and 0.0 < v and force == pytest.approx(f_v, rel=1e-12)
    assert v == pytest.approx(
        v0 + 0.5 * h * (a0 + (-ko * zr - co * v - s * f_v + p1) * inv_mu), rel=1e-12
    )
    rng = np.random.default_rng(5)
    contacts, coef, c0mat = _system(3, (1, 1, 1), 0.5, rng)
    e0 = coef[:, 2] * np.array([0.3, -0.2, 0.5])

    def coupled():
        return kernel._coupled_contacts.py_func(
            e0, c0mat, contacts, coef, np.zeros(3), np.empty(3), np.empty((3, 3)), np.empty(3)
        )

    assert coupled() == 0.0
    monkeypatch.setattr(kernel, "NEWTON_PASSES", 1)
    assert kernel._contact.py_func(*_contact_args(e))[2] == 1.0
    assert kernel._slip_velocity.py_func(*args)[2] == 1.0
    assert coupled() == 1.0


# --------------------------------------------------------------------------------------------
# 3. a run whose Newton solve does not settle is refused, in the compiled kernels

#: the profile sample that is not a number
BAD_STEP = 300


def _spoilt(real):
    def samples(*args, **kwargs):
        r, rest = real(*args, **kwargs)
        r = r.copy()
        r[..., BAD_STEP] = np.nan
        return r, rest

    return samples


@pytest.mark.parametrize("preset", ["paper", "bogie"])
def test_a_contact_that_cannot_be_solved_refuses_the_run(monkeypatch, preset):
    """A profile sample that is not a number leaves every Hertzian contact solve after it
    unsettled: the eighth (kernel._contact) and the bogie (kernel._coupled_contacts, its
    wheels coupled through the beam) refuse the run, naming the step, and give no summary;
    on the sound profile the same runs are given."""
    overrides = {"contact.law": "hertz", "run.distance_m": 20.0, "run.speed_kmh": 80.0}
    assert np.isfinite(simulate(preset, overrides, series=False).summary["a_eff_ms2"])
    name = "profile_samples" if preset == "paper" else "wheel_profiles"
    monkeypatch.setattr(simulation, name, _spoilt(getattr(simulation, name)))
    with pytest.raises(ParameterError) as info:
        simulate(preset, overrides, series=False)
    text = str(info.value)
    assert "unconverged contact steps, the first at step " + str(BAD_STEP) + " " in text, text


# --------------------------------------------------------------------------------------------
# 4. a vehicle's Stribeck friction forces, by Newton


def _stribeck(fs, fk, vs, dex, speed):
    return fk + (fs - fk) * np.exp(-((speed / vs) ** dex))


@pytest.mark.parametrize("stuck", [(), (1,), (0, 3)], ids=["all slip", "one stuck", "two stuck"])
def test_a_vehicles_stribeck_forces_by_newton_meet_scipys_root(stuck):
    """The friction forces of a step in which slipping elements follow the Stribeck law and
    the stuck ones hold (kernel._stribeck_pass, pass after pass, as the vehicle kernel takes
    them): the forces scipy's root finder gives for the same equations, written plainly,
    to 1e-9 of the limit, settled to 1e-13 within 6 passes (Newton's quadratic
    convergence)."""
    rng = np.random.default_rng(11)
    n_el, h = 4, 1e-4
    fs, fk, vs, dex = 3.0e3, 2.0e3, 0.01, 2.0
    a = rng.random((n_el, n_el)) - 0.5
    g = 0.003 * (a @ a.T + n_el * np.eye(n_el))  # W = B A^-1 B^T: symmetric, positive (1/kg)
    s = np.array([1.0, -1.0, 1.0, -1.0])
    s[list(stuck)] = 0.0
    el = np.zeros((n_el, len(kernel.ELEMENT_FIELDS)))
    el[:, kernel.EFRIC] = 1.0
    el[:, kernel.ELAW] = kernel.STRIBECK
    el[:, kernel.EVS] = vs
    el[:, kernel.EDEX] = dex
    work = np.zeros((9, n_el))
    work[1] = s * 0.01 + (s == 0) * 1e-3  # the end rates' known halves (m/s)
    work[2], work[3] = fs, fk
    work[4] = 5.0 * (rng.random(n_el) - 0.5)  # the free rates' accelerations (m/s^2)
    work[5] = work[1] + 0.5 * h * work[4]
    phi = np.zeros(n_el)
    passes = 0
    while True:
        passes += 1
        old = phi.copy()
        kernel._stribeck_pass(g, work, h, s, phi, el, np.empty((n_el, n_el)), np.empty(n_el))
        work[5] = work[1] + 0.5 * h * (work[4] - g @ phi)
        slipping = s != 0.0
        if np.max(np.abs(phi - old)[slipping]) <= 1e-13 * np.max(np.abs(phi)[slipping]):
            break
        assert passes < 40

    def residual(f):
        rate = work[1] + 0.5 * h * (work[4] - g @ f)
        kinetic = s * _stribeck(fs, fk, vs, dex, np.maximum(s * rate, 0.0))
        return np.where(s == 0.0, (work[4] - g @ f) * 1e3, f - kinetic) / fs

    sol = optimize.root(residual, np.zeros(n_el), method="hybr", options={"xtol": 1e-13})
    assert np.max(np.abs(residual(sol.x))) < 1e-12, sol.message
    np.testing.assert_allclose(phi, sol.x, rtol=0, atol=1e-9 * fs)
    assert passes <= 6, passes
    assert np.all(s[slipping] * work[5][slipping] > 0)  # they slip on: the law's slope counts


def _eliminate(a, b):
    """Gaussian elimination with partial pivoting in plain Python (IEEE doubles): at each
    column the largest pivot below (the first of equals), the swap, every lower row's
    multiple of the pivot row taken off a and b; then back substitution. The order of
    operations the kernel's small solver documents."""
    a = [[float(x) for x in row] for row in a]
    b = [float(x) for x in b]
    n = len(b)
    for col in range(n):
        piv = max(range(col, n), key=lambda row: (abs(a[row][col]), -row))
        a[col], a[piv] = a[piv], a[col]
        b[col], b[piv] = b[piv], b[col]
        for row in range(col + 1, n):
            f = a[row][col] / a[col][col]
            for cc in range(col, n):
                a[row][cc] -= f * a[col][cc]
            b[row] -= f * b[col]
    for col in range(n - 1, -1, -1):
        acc = b[col]
        for cc in range(col + 1, n):
            acc -= a[col][cc] * b[cc]
        b[col] = acc / a[col][col]
    return np.array(b)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6])
def test_the_small_solver_is_the_elimination_bit_for_bit(n):
    """kernel._solve_small, which holds the vehicles' stuck friction elements and solves the
    coupled contacts' Newton steps, against the elimination written out in plain Python, bit
    for bit, on matrices over five binades that need pivots; and against numpy's solve, to
    the accuracy the matrix's condition allows."""
    rng = np.random.default_rng(40 + n)
    for _ in range(30):
        a = rng.standard_normal((n, n)) * 10.0 ** rng.integers(-2, 3, (n, n))
        b = rng.standard_normal(n)
        got = b.copy()
        kernel._solve_small(a.copy(), got, n)
        assert got.tobytes() == _eliminate(a, b).tobytes()
        np.testing.assert_allclose(got, np.linalg.solve(a, b), rtol=1e-8 * np.linalg.cond(a))


def _factor_blocks(wk, n, m, nc, lane):
    """The stuck set's factors of one lane, read back from the prediction's work array."""
    blocks = {}
    for name, k in (("sel", kernel.P_SEL), ("g", kernel.P_G), ("lower", kernel.P_L),
                    ("upper", kernel.P_U), ("place", kernel.P_PLACE)):  # fmt: skip
        first = kernel._prow.py_func(k, n, m, nc)
        rows = first + np.arange(m * m)
        blocks[name] = wk[rows * kernel.ROW_LANES + lane].reshape(m, m)
    return blocks


@pytest.mark.parametrize("m", [1, 2, 3, 4])
def test_the_stuck_factors_give_the_small_solvers_bits(m):
    """kernel._stuck_factors, the factors by which the vehicle step's prediction across the
    lanes holds the stuck elements: applied as it applies them (each row's right side in the
    pivots' order, the multipliers, back substitution, the forces' places) they give, bit for
    bit, the forces the elimination written out in plain Python gives for the stuck rows'
    system, Sum_f W[e, f] phi_f = base_e for stuck e with the slipping phi_f given; every
    slipping element's place is empty. Matrices over five binades that need pivots, every
    stuck set of m elements."""
    rng = np.random.default_rng(70 + m)
    n, nc, lane = 3, 2, 5
    shape = ((0,) * n, (0,) * m, (0,) * nc, (0,))
    rows = kernel.predict_rows(n, m, nc)
    small = np.zeros((m, 2 * m))
    order = np.zeros(2 * m, dtype=np.int64)
    for pattern in range(2**m):
        stuck = [(pattern >> e) & 1 == 1 for e in range(m)]
        for _ in range(10):
            g = rng.standard_normal((m, m)) * 10.0 ** rng.integers(-2, 3, (m, m))
            s = np.where(stuck, 0.0, rng.choice([-1.0, 1.0], m))
            base = rng.standard_normal(m)
            slip = s * rng.random(m) * 1e3  # the slipping forces (0 where stuck)
            wk = np.full(rows * kernel.ROW_LANES, np.nan)
            kernel._stuck_factors(shape, wk, lane, g, s, True, small, order)
            f = _factor_blocks(wk, n, m, nc, lane)
            b = [0.0] * m
            for k in range(m):
                acc = 0.0
                for e in range(m):
                    acc += f["sel"][k, e] * base[e]
                for e in range(m):
                    acc -= f["g"][k, e] * slip[e]
                b[k] = acc
            for c in range(m):
                for r in range(c + 1, m):
                    b[r] -= f["lower"][r, c] * b[c]
            for c in range(m - 1, -1, -1):
                acc = b[c]
                for cc in range(c + 1, m):
                    acc -= f["upper"][c, cc] * b[cc]
                b[c] = acc / f["upper"][c, c]
            got = np.array([sum(f["place"][e, k] * b[k] for k in range(m)) for e in range(m)])
            held = [e for e in range(m) if stuck[e]]
            if held:
                rhs = []
                for e in held:
                    acc = base[e]
                    for j in range(m):
                        if not stuck[j]:
                            acc -= g[e, j] * slip[j]
                    rhs.append(acc)
                want = _eliminate(g[np.ix_(held, held)], rhs)
                assert got[held].tobytes() == want.tobytes()
            assert not np.any(f["place"][[e for e in range(m) if not stuck[e]]])
