"""The kernel's dry friction against analytic references that owe nothing to the paper's model.

Every case runs on a rigid track (``track.model = "rigid"``, w = 0), so the only dynamics are the
oscillator's:

- free decay of a mass on a spring with Coulomb friction on a fixed base (the wheel made
  immovable by a huge mass), released from rest: its turning points, the stop and its order of
  convergence in dt;
- Den Hartog's (1931) closed-form steady response of a base-excited oscillator with Coulomb and
  viscous friction (the wheel, made to follow a sine profile, is the base);
- a stick-slip run with breakaways, where switching at step boundaries (``naive.run_rigid``)
  converges at first order and the kernel's in-step switching at second;
- the in-step root finding against ``np.roots``.

The two in-step mutants of ``tests/mutants.py`` (the stick -> slip switch at the step's start,
the slip -> stick join at its end) fail here.
"""

import math

import numpy as np
import pytest
from scipy import optimize

import naive
from frictionride import kernel, simulation

MC_KG = 9350.0  # the paper's car body
KO_N_PER_M = 2.5e6  # and suspension spring
#: A wheel no force of the car body can move: with a rigid track it is a fixed base.
FIXED_WHEEL_KG = 1e12


def _params(overrides):
    return simulation.resolve("paper", {"track.model": "rigid", **overrides})


def _relative(out):
    """Relative displacement, velocity and acceleration zc - zw, vc - vw, ac - aw."""
    return (
        out[kernel.ZC] - out[kernel.ZW],
        out[kernel.VC] - out[kernel.VW],
        out[kernel.AC] - out[kernel.AW],
    )


def _orders(errors):
    """Observed orders log2(e_k / e_k+1) of errors at successively halved steps."""
    e = np.asarray(errors, dtype=float)
    return np.log2(e[:-1] / e[1:])


# ------------------------------------------------------------------------------------------
# 1. Free decay with Coulomb friction


def _in_step_turns(out, dt):
    """Every turning point of the relative motion that the run passes: ``(time_s, z_m,
    stops)``, one per step in which the relative velocity reaches zero (it reverses, or the
    bodies stick).

    The series holds step values only, and a step that turns records the state after the
    turn. The turn is placed where the velocity reconstructed from the last two slipping
    steps n-1, n-2 vanishes: v(tau) = v + a tau + j tau^2 / 2 with v, a at step n-1 and
    j = (a_{n-1} - a_{n-2})/dt, and z there by integrating that. The reconstruction's own
    error is O(dt^3) in v (j is a first difference of a smooth slipping acceleration), so the
    turn inherits the O(dt^2) of the integrated state: a second-order stop time. (The step
    index alone would be first order, and would fluctuate with where in the step the stop
    falls.)"""
    z, v, a = _relative(out)
    stick = out[kernel.STICK] > 0.5
    turns = []
    for n in range(2, v.size):
        if stick[n - 1] or stick[n - 2] or v[n - 1] == 0.0:
            continue  # (v = 0 at n-1: the turn was in step n-1, a restart from rest)
        if not (stick[n] or np.sign(v[n]) != np.sign(v[n - 1])):
            continue
        jerk = (a[n - 1] - a[n - 2]) / dt
        roots = np.roots([0.5 * jerk, a[n - 1], v[n - 1]])
        roots = roots[np.isreal(roots)].real
        tau = roots[(roots >= 0.0) & (roots <= 1.0001 * dt)].min()
        z_turn = z[n - 1] + v[n - 1] * tau + 0.5 * a[n - 1] * tau**2 + jerk * tau**3 / 6.0
        turns.append(((n - 1) * dt + tau, z_turn, bool(stick[n])))
    return turns


def _coulomb_free_decay(x0_m, k_n_per_m, mass_kg, fs_n, fk_n):
    """Closed form of m x'' + k x = -Fk sgn(x') from rest at x0 (|k x0| > Fs): each half cycle
    is a cosine about the offset +-Fk/k, so the turning points are x_n = (-1)^n (|x0| - 2 n Fk/k)
    at t_n = n pi / omega; the motion stops at the first x_n with |k x_n| <= Fs.
    Returns ``(t_n, x_n)`` for n = 1..N, the last one the stop."""
    omega = math.sqrt(k_n_per_m / mass_kg)
    decrement = 2.0 * fk_n / k_n_per_m
    times, positions = [], []
    n = 0
    while True:
        n += 1
        x = (-1) ** n * (abs(x0_m) - n * decrement) * math.copysign(1.0, x0_m)
        times.append(n * math.pi / omega)
        positions.append(x)
        if abs(k_n_per_m * x) <= fs_n:
            return np.array(times), np.array(positions)


#: Fs = 6 kN, so Fk = 5 kN (mu_k/mu_s = 0.15/0.18): the amplitude falls by 2 Fk/k = 4 mm a half
#: cycle, 17 -> -13 -> 9 -> -5 -> 1 mm, and the motion stops at the 4th turn, where
#: k |x| = 2.5 kN <= Fs (at the 3rd, 12.5 kN > Fs: the stop is decided with a wide margin).
DECAY = dict(x0_m=0.017, fs_kn=6.0, duration_s=0.9)


def _free_decay(dt_s):
    params = _params(
        {
            "vehicle.wheel_mass_kg": FIXED_WHEEL_KG,
            "static_friction_kn": DECAY["fs_kn"],
            "run.dt_s": dt_s,
        }
    )
    n = int(round(DECAY["duration_s"] / dt_s))
    out = simulation.run_kernel(params, None, np.zeros(n + 1), 0.0, zr0_m=DECAY["x0_m"])
    mc, mw = params["vehicle.carbody_mass_kg"], params["vehicle.wheel_mass_kg"]
    # the relative coordinate's mass Mc Mw / (Mc + Mw): Mc to 1e-8
    reference = _coulomb_free_decay(
        DECAY["x0_m"],
        params["vehicle.suspension_stiffness_n_per_m"],
        mc * mw / (mc + mw),
        params.static_friction_n,
        params.kinetic_friction_n,
    )
    return out, reference


def test_free_decay_turns_and_stops_as_the_closed_form_says():
    dt = 2.5e-4
    out, (t_ref, x_ref) = _free_decay(dt)
    assert t_ref.size == 4 and x_ref[-1] == pytest.approx(1e-3)
    turns = _in_step_turns(out, dt)
    assert [stops for *_, stops in turns] == [False, False, False, True]
    t = np.array([tt for tt, *_ in turns])
    x = np.array([xx for _, xx, _ in turns])
    # measured: 5e-14 m and 5.4e-7 s (the velocity Verlet's phase lag (omega dt)^2 t / 24)
    assert np.max(np.abs(x - x_ref)) < 1e-12
    assert np.max(np.abs(t - t_ref)) < 1e-6
    # stuck from the stop on: at rest, at the stop position, for the rest of the run
    z, v, _ = _relative(out)
    after = np.arange(z.size) * dt > t[-1] + dt
    assert np.all(out[kernel.STICK][after] == 1.0)
    assert np.all(v[after] == 0.0)
    # (zc - zw rebuilt from the kernel's centre of mass and relative motion: to rounding)
    assert np.ptp(z[after]) < 1e-17 and z[after][0] == pytest.approx(x_ref[-1], abs=1e-12)


def test_free_decay_stop_converges_at_second_order():
    """Stop time and stop position at dt = 2 ms / 2^j: omega dt <= 0.033 (omega = 16.4 rad/s),
    so the velocity Verlet's phase error is in its asymptotic (omega dt)^2 regime (the next
    term is 1e-3 of it), and the stop stays at the 4th turn for every dt (the margins above).

    The stop time (from the series, :func:`_in_step_turns`) converges at second order
    (measured orders 2.00 against the closed form and between successive halvings). The stop
    position (where the kernel holds the body once stuck) converges faster, at about fourth
    order (3.9-4.8 measured), because the scheme keeps the harmonic oscillator's amplitude
    between switches: it is asserted to be at least second order, on the steps where its
    error is still far above rounding (it is 5e-14 m at 0.25 ms)."""
    dts = [2e-3 / 2**j for j in range(5)]
    stop_t, stop_x = [], []
    for dt in dts:
        out, (t_ref, x_ref) = _free_decay(dt)
        turns = _in_step_turns(out, dt)
        assert len(turns) == 4 and turns[-1][2]
        stop_t.append(turns[-1][0])
        stop_x.append((out[kernel.ZC] - out[kernel.ZW])[-1])
        # the reconstruction of the series agrees (both are O(dt^3) within the step)
        assert turns[-1][1] == pytest.approx(stop_x[-1], abs=1e-4 * dt**2)
    stop_t, stop_x = np.array(stop_t), np.array(stop_x)
    t_err = np.abs(stop_t - t_ref[-1])
    assert np.all(np.abs(_orders(t_err) - 2.0) < 0.2), _orders(t_err)
    assert np.all(np.abs(_orders(np.abs(np.diff(stop_t))) - 2.0) < 0.2)
    x_err = np.abs(stop_x - x_ref[-1])[:4]
    assert np.all(_orders(x_err) >= 1.8), _orders(x_err)
    assert np.all(_orders(np.abs(np.diff(stop_x))[:3]) >= 1.8)


# ------------------------------------------------------------------------------------------
# 2. Den Hartog's steady forced response with Coulomb and viscous friction


def den_hartog_steady(mass_kg, k_n_per_m, c_ns_per_m, friction_n, force_n, omega):
    """Steady non-stop response of m z'' + c z' + k z + F sgn(z') = P0 sin(omega t) by
    Den Hartog's method: Den Hartog, J. P. (1931), "Forced vibrations with combined Coulomb
    and viscous friction", Trans. ASME 53 (APM-53-9), 107-115.

    The motion is taken antisymmetric over the period (z(t + T/2) = -z(t)) with one friction
    sign per half cycle. Counting time tau from the lowest point, z(0) = -X, z'(0) = 0, and
    the excitation there has phase phi: on the half cycle 0 < tau < T/2, where z' > 0,
        z = -F/k + B1 sin(omega tau + phi) + B2 cos(omega tau + phi)
            + exp(-sigma tau) (C1 cos(wd tau) + C2 sin(wd tau)),
    (B1, B2) the viscous harmonic solution, sigma = c/2m, wd^2 = k/m - sigma^2, and the half
    cycle must end at the top, z(T/2) = X, z'(T/2) = 0. For a given phi three of these four
    conditions are linear in X, C1, C2; the fourth is solved for phi. Of the roots, the one
    with X > 0 and z' > 0 inside the half cycle (no stop) is the solution.

    Returns ``(X, phi, z)``, ``z(tau) -> (z, z')`` on the half cycle [0, T/2]. With c = 0 it
    gives Den Hartog's closed form (tested below)."""
    m, k, c, f, p0 = mass_kg, k_n_per_m, c_ns_per_m, friction_n, force_n
    sigma = c / (2.0 * m)
    wd = math.sqrt(k / m - sigma**2)
    b1, b2 = np.linalg.solve(
        [[k - m * omega**2, -c * omega], [c * omega, k - m * omega**2]], [p0, 0.0]
    )
    half = math.pi / omega
    eh, ch, sh = math.exp(-sigma * half), math.cos(wd * half), math.sin(wd * half)

    def conditions(phi):
        zp0 = b1 * math.sin(phi) + b2 * math.cos(phi)
        vp0 = omega * (b1 * math.cos(phi) - b2 * math.sin(phi))  # the harmonic part's
        # velocity; at T/2 both harmonic parts have changed sign
        # z(0) = -X, z'(0) = 0, z'(T/2) = 0 for X, C1, C2
        a = [
            [1.0, 1.0, 0.0],
            [0.0, -sigma, wd],
            [0.0, eh * (-sigma * ch - wd * sh), eh * (wd * ch - sigma * sh)],
        ]
        x, c1, c2 = np.linalg.solve(a, [f / k - zp0, -vp0, vp0])
        z_half = -f / k - zp0 + eh * (c1 * ch + c2 * sh)
        return x, c1, c2, z_half - x

    def motion(phi, c1, c2):
        def z(tau):
            th = omega * tau + phi
            e, cw, sw = np.exp(-sigma * tau), np.cos(wd * tau), np.sin(wd * tau)
            pos = -f / k + b1 * np.sin(th) + b2 * np.cos(th) + e * (c1 * cw + c2 * sw)
            vel = omega * (b1 * np.cos(th) - b2 * np.sin(th)) + e * (
                (wd * c2 - sigma * c1) * cw - (wd * c1 + sigma * c2) * sw
            )
            return pos, vel

        return z

    grid = np.linspace(-math.pi, math.pi, 721)
    residual = np.array([conditions(p)[3] for p in grid])
    inside = np.linspace(0.0, half, 4001)[1:-1]
    found = []
    for i in np.flatnonzero(np.sign(residual[:-1]) != np.sign(residual[1:])):
        phi = optimize.brentq(lambda p: conditions(p)[3], grid[i], grid[i + 1], xtol=1e-15)
        x, c1, c2, _ = conditions(phi)
        z = motion(phi, c1, c2)
        if x > 0 and np.all(z(inside)[1] > 0):
            found.append((x, phi, z))
    assert len(found) == 1, f"{len(found)} non-stop solutions"
    return found[0]


@pytest.mark.parametrize("beta", [0.6, 0.8, 1.3, 2.0, 3.0])
@pytest.mark.parametrize("friction_ratio", [0.1, 0.3, 0.5])
def test_den_hartog_solver_gives_his_closed_form_without_viscous_friction(beta, friction_ratio):
    """Den Hartog (1931), eq. for c = 0: X k / P0 = sqrt(V0^2 - (F/P0)^2 U^2),
    V0 = 1/(1 - beta^2), U = sin(pi/beta) / (beta (1 + cos(pi/beta))). A check of the
    reference, not of the package."""
    k, m, p0 = KO_N_PER_M, MC_KG, 1e4
    omega = beta * math.sqrt(k / m)
    x, _, _ = den_hartog_steady(m, k, 0.0, friction_ratio * p0, p0, omega)
    v0 = 1.0 / (1.0 - beta**2)
    u = math.sin(math.pi / beta) / (beta * (1.0 + math.cos(math.pi / beta)))
    assert x * k / p0 == pytest.approx(math.sqrt(v0**2 - (friction_ratio * u) ** 2), rel=1e-10)


#: (beta = omega/omega_0, base amplitude Y m, static friction kN): F/P0 = 0.15, 0.30 and 0.16,
#: all in Den Hartog's continuous-motion regime (checked by the solution itself, with the
#: kernel's Fs = 1.2 Fk at the turns).
FORCED_CASES = [(0.6, 4e-3, 0.65), (1.0, 2e-3, 1.8), (1.6, 2e-3, 2.4)]


@pytest.mark.parametrize("beta,base_m,fs_kn", FORCED_CASES)
def test_steady_response_to_a_sine_profile_is_den_hartogs(beta, base_m, fs_kn):
    """The wheel following y = Y sin(omega t) is the base: z = zc - zw obeys
    Mc z'' + c z' + k z + Fk sgn(z') = Mc omega^2 Y sin(omega t). Den Hartog's Fs = Fk; here
    Fs > Fk, so the turns must also break away: k X + P0 sin(phi) > Fs.

    The wheel is made immovable by the car body (1e12 kg) and tied to the profile by a
    contact of 1e20 N/m (sqrt(kH/Mw) = 1e4 rad/s, dt = 0.5/that): it follows the profile to
    (omega/1e4)^2 < 1e-5. (The paper's 650 kg wheel on a 1e11 N/m contact rings, undamped on
    the rigid track, at every friction reversal, and the ringing makes the relative motion
    stick briefly at the turns; it still agrees to 4e-4, but not without stops.) The sine is
    ramped in over 1 s; the viscous damper (zeta = 0.1) lets the transient decay by 1e-5 in
    the 7 s after. Measured: amplitude and waveform within 1.3e-5 of X, phase within 6e-5 rad."""
    zeta = 0.1
    c = 2.0 * zeta * math.sqrt(KO_N_PER_M * MC_KG)
    dt, duration, ramp_s = 5e-5, 8.0, 1.0
    params = _params(
        {
            "vehicle.wheel_mass_kg": FIXED_WHEEL_KG,
            "vehicle.contact_stiffness_n_per_m": 1e20,
            "vehicle.suspension_damping_ns_per_m": c,
            "static_friction_kn": fs_kn,
            "run.dt_s": dt,
        }
    )
    omega = beta * math.sqrt(KO_N_PER_M / MC_KG)
    p0 = MC_KG * omega**2 * base_m
    fk, fs = params.kinetic_friction_n, params.static_friction_n
    amplitude, phi, half_cycle = den_hartog_steady(MC_KG, KO_N_PER_M, c, fk, p0, omega)
    assert KO_N_PER_M * amplitude + p0 * math.sin(phi) > 1.5 * fs  # the turns break away

    t = np.arange(int(round(duration / dt)) + 1) * dt
    ramp = 0.5 * (1.0 - np.cos(np.pi * np.clip(t / ramp_s, 0.0, 1.0)))
    out = simulation.run_kernel(params, None, base_m * ramp * np.sin(omega * t), 0.0)
    z = out[kernel.ZC] - out[kernel.ZW]
    period = 2.0 * math.pi / omega
    steady = t > duration - 2.0 * period
    assert np.all(out[kernel.STICK][t > ramp_s] == 0.0)  # no stops once the sine is in

    # Den Hartog's z at the run's times: the lowest point where the excitation's phase is phi
    s = (t[steady] - phi / omega) % period
    first = s < period / 2
    want = np.where(
        first,
        half_cycle(np.where(first, s, 0.0))[0],
        -half_cycle(np.where(first, 0.0, s - period / 2))[0],
    )
    # the top, refined by the parabola through the highest sample and its neighbours (the
    # sample alone is up to omega dt / 2 = 6.5e-4 rad off in phase)
    i = np.flatnonzero(steady)[0] + np.argmax(z[steady])
    lo, mid, hi = z[i - 1 : i + 2]
    shift = 0.5 * (lo - hi) / (lo - 2.0 * mid + hi)
    got_amplitude = mid - 0.25 * (lo - hi) * shift
    phase_at_top = (omega * (t[i] + shift * dt)) % (2 * math.pi)
    assert got_amplitude == pytest.approx(amplitude, rel=1e-3)
    assert abs(math.remainder(phase_at_top - (phi + math.pi), 2 * math.pi)) < 1e-3
    assert np.max(np.abs(z[steady] - want)) < 1e-3 * amplitude


# ------------------------------------------------------------------------------------------
# 3. Where switching at step boundaries is first order


SPEED_MS = 120.0 / 3.6
#: A 3 m wavelength (11.1 Hz at 120 km/h) of 1 mm, ramped in over 50 ms, for 0.3 s: 8
#: breakaways, each one a jump of the friction force from Fs to Fk.
STICK_SLIP = dict(wavelength_m=3.0, amplitude_m=1e-3, ramp_s=0.05, duration_s=0.3)


def _stick_slip_case(dt_s):
    params = _params({"run.speed_kmh": 120.0, "run.dt_s": dt_s})
    t = np.arange(int(round(STICK_SLIP["duration_s"] / dt_s)) + 1) * dt_s
    ramp = 0.5 * (1.0 - np.cos(np.pi * np.clip(t / STICK_SLIP["ramp_s"], 0.0, 1.0)))
    x = SPEED_MS * t
    r = STICK_SLIP["amplitude_m"] * ramp * np.cos(2 * np.pi * x / STICK_SLIP["wavelength_m"])
    return params, r  # r'(0) = 0: the ramp starts flat


def _naive_rigid(params, r):
    return naive.run_rigid(
        params["run.dt_s"],
        r,
        0.0,
        mc=params["vehicle.carbody_mass_kg"],
        mw=params["vehicle.wheel_mass_kg"],
        ko=params["vehicle.suspension_stiffness_n_per_m"],
        co=params["vehicle.suspension_damping_ns_per_m"],
        fs=params.static_friction_n,
        fk=params.kinetic_friction_n,
        kh=params["vehicle.contact_stiffness_n_per_m"],
        friction=params["vehicle.friction"],
    )


def _breakaways(stick):
    stick = np.asarray(stick) > 0.5
    return int(np.count_nonzero(stick[:-1] & ~stick[1:]))


@pytest.mark.parametrize(
    "extra", [{}, {"vehicle.suspension_damping_ns_per_m": 4e4}, {"vehicle.friction": False}]
)
def test_fast_naive_is_the_naive_on_a_rigid_track(extra):
    """``naive.run_rigid`` (for small steps) against ``naive.run`` with a zero Green's
    function, on the whole stick-slip case below at 5e-5 s (over its first third only, a
    breakaway threshold moved by 1 % went unnoticed)."""
    _, r = _stick_slip_case(5e-5)
    params = _params({"run.speed_kmh": 120.0, "run.dt_s": 5e-5, **extra})
    slow = naive.run(
        np.zeros(r.size + 2),
        5e-5,
        r,
        0.0,
        mc=params["vehicle.carbody_mass_kg"],
        mw=params["vehicle.wheel_mass_kg"],
        ko=params["vehicle.suspension_stiffness_n_per_m"],
        co=params["vehicle.suspension_damping_ns_per_m"],
        fs=params.static_friction_n,
        fk=params.kinetic_friction_n,
        kh=params["vehicle.contact_stiffness_n_per_m"],
        friction=params["vehicle.friction"],
    )
    fast = _naive_rigid(params, r)
    if params["vehicle.friction"]:
        assert _breakaways(slow["stick"]) >= 6
    for name in ("zc", "zw", "vc", "vw", "ac", "aw", "ff", "dq"):
        scale = max(np.max(np.abs(slow[name])), 1e-300)
        assert np.max(np.abs(fast[name] - slow[name])) <= 1e-11 * scale, name
    assert np.array_equal(fast["stick"], slow["stick"])


def test_in_step_switching_is_second_order_where_step_boundaries_are_first():
    """The paper's vehicle at 120 km/h on a short ramped-in cosine (rigid track): stick-slip
    with 8 breakaways. At each the friction force jumps from Fs to Fk, so a breakaway put at
    the step's end is up to dt late and leaves an O(dt) error in the relative velocity; a
    slip -> stick join at the step's end costs only O(dt^2) (the join zeroes the relative
    velocity anyway).

    The measure is the suspension deflection zc - zw, max over the common time grid: it is
    continuously differentiable through the switches, so no quadrature of the samples enters
    (zc alone is mostly the centre of mass, which friction does not drive; a_eff squares and
    sums an acceleration that jumps at every switch, and is only as good as that sum's
    treatment of the jumps). Kernel: orders from successive halvings 2e-5 ... 1.25e-6 s, measured
    1.98-2.01. Naive: error against a converged kernel run (dt = 6.25e-7 s), of first order
    with a coefficient that wanders with where in its step each switch falls (error/dt
    measured 0.006-0.010, single orders 1.31, 0.27, 1.02), so its order is taken over the
    three halvings together (measured 0.86); at 2.5e-6 s its error is 29 times the kernel's."""
    dts = [2e-5 / 2**j for j in range(5)]
    kernel_z, naive_err = [], []
    ref_dt = dts[-1] / 2
    ref_params, ref_r = _stick_slip_case(ref_dt)
    ref = simulation.run_kernel(ref_params, None, ref_r, 0.0)
    ref_z = ref[kernel.ZC] - ref[kernel.ZW]
    n_breakaways = _breakaways(ref[kernel.STICK])
    assert n_breakaways == 8
    for j, dt in enumerate(dts):
        params, r = _stick_slip_case(dt)
        out = simulation.run_kernel(params, None, r, 0.0)
        assert _breakaways(out[kernel.STICK]) == n_breakaways
        every = round(dts[0] / dt)
        kernel_z.append((out[kernel.ZC] - out[kernel.ZW])[::every])
        if j < 4:
            slow = _naive_rigid(params, r)
            assert _breakaways(slow["stick"]) == n_breakaways
            naive_z = slow["zc"] - slow["zw"]
            naive_err.append(np.max(np.abs(naive_z - ref_z[:: round(dt / ref_dt)])))
    diffs = [np.max(np.abs(a - b)) for a, b in zip(kernel_z[:-1], kernel_z[1:])]
    kernel_orders = _orders(diffs)
    assert np.all(np.abs(kernel_orders - 2.0) < 0.2), kernel_orders
    naive_order = math.log2(naive_err[0] / naive_err[-1]) / (len(naive_err) - 1)
    assert 0.5 < naive_order < 1.5, (naive_order, naive_err)
    # and at the smallest step the boundary switching is well behind
    kernel_err = np.max(np.abs(kernel_z[3] - ref_z[:: round(dts[0] / ref_dt)]))
    assert naive_err[-1] > 10 * kernel_err


# ------------------------------------------------------------------------------------------
# 4. The in-step root finding


def _random_crossings(n, seed):
    """Steps whose quadratic velocity v0 + a0 t + (a1 - a0) t^2 / (2 dt) changes sign in
    (0, dt): the case in which the kernel asks for the crossing. Magnitudes spread over
    decades, curvature from none to dominant."""
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < n:
        dt = 10.0 ** rng.uniform(-6, -2)
        v0 = rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-6, 0)
        scale = abs(v0) / dt * 10.0 ** rng.uniform(-0.3, 1.5)  # enough to reach zero
        a0 = -np.sign(v0) * scale * rng.uniform(-1.0, 2.0)
        a1 = -np.sign(v0) * scale * rng.uniform(-1.0, 3.0)
        v_end = v0 + 0.5 * dt * (a0 + a1)
        if v0 * v_end < 0.0:
            cases.append((v0, a0, a1, dt))
    return cases


def test_zero_crossing_is_the_root_of_the_steps_velocity():
    for v0, a0, a1, dt in _random_crossings(3000, seed=10):
        roots = np.roots([(a1 - a0) / (2.0 * dt), a0, v0])
        roots = roots[np.abs(roots.imag) <= 1e-12 * dt].real
        inside = roots[(roots > -1e-12 * dt) & (roots < dt * (1 + 1e-12))]
        assert inside.size == 1, (v0, a0, a1, dt, roots)
        got = kernel._zero_crossing(v0, a0, a1, dt)
        assert abs(got - inside[0]) <= 1e-9 * dt, (v0, a0, a1, dt, got, inside[0])


@pytest.mark.parametrize(
    "v0,a0,a1,dt,want",
    [
        (1.0, -2.0, -2.0, 1.0, 0.5),  # linear
        (-1.0, 0.0, 4.0, 1.0, math.sqrt(0.5)),  # from a standstill of the acceleration
        (1e-3, -1e3, -1e3, 1e-4, 1e-6),  # early in the step
        (1.0, -1.0, -1.0, 1.0 + 1e-12, 1.0),  # at its end
    ],
)
def test_zero_crossing_edge_cases(v0, a0, a1, dt, want):
    assert kernel._zero_crossing(v0, a0, a1, dt) == pytest.approx(want, rel=1e-12, abs=1e-15)
