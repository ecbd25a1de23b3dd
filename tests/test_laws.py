"""The friction laws beyond the paper's (``vehicle.friction_law``: lenoir, stribeck) and the
Hertzian contact (``contact.law = hertz``) against references that do not use the kernel's
formulas:

1. limits that must give the paper's law bit for bit (Lenoir without a link, Stribeck with an
   infinite velocity), and the Stribeck law's approach to the constant law as v_s -> 0, whose
   rate (first order in v_s for the motion, second for the stop) is argued, not fitted;
2. ``naive.run_laws``: absolute coordinates, the paper's eq. (15), every implicit equation
   solved by ``scipy.optimize.brentq``, switching at step boundaries only; to rounding where
   nothing switches, statistically through stick and slip;
3. Hertz against linear contact to first order in the amplitude;
4. free flight off a step down of the rail against its closed form;
5. the Lenoir law's switching, second order in dt like the constant law's;
6. the refusals of the new keys; 7. the laws as axes of a sweep.

Units SI. The normal force at the static load, the static wheel load and the Hertz constants
are computed here from the keys' definitions (``frictionride keys``), not read from the
package.
"""

import math
import re
import subprocess
import sys

import numpy as np
import pytest
from scipy import optimize

import frictionride
import naive
from frictionride import kernel, simulation
from frictionride.errors import ParameterError
from frictionride.track import compute_green_function
from util import rel_max_diff

#: g of the static loads (frictionride.parameters.GRAVITY_MS2), m/s^2
G_MS2 = 9.81
SPEED_KMH = 120.0
SPEED_MS = SPEED_KMH / 3.6


def _normal_force_n(p):
    """The friction element's normal force at the static load (N), from the keys: under the
    Lenoir law N_0 + kappa F_spring at the spring's static force Mc g + preload, else
    ``vehicle.normal_force_n``."""
    if p["vehicle.friction_law"] == "lenoir":
        spring_n = p["vehicle.carbody_mass_kg"] * G_MS2 + p["vehicle.preload_n"]
        return p["vehicle.lenoir_base_force_n"] + p["vehicle.lenoir_factor"] * spring_n
    return p["vehicle.normal_force_n"]


def _static_load_n(p):
    """Q0 = (Mc + Mw) g + preload (N)."""
    return (p["vehicle.carbody_mass_kg"] + p["vehicle.wheel_mass_kg"]) * G_MS2 + p[
        "vehicle.preload_n"
    ]


def _setup(overrides):
    """Parameters, time grid, Green's function (None on a rigid rail), profile samples and
    start velocity; the paper's eq. (15) (trapezoid weights) and the direct sum, as the naive
    reference writes them."""
    params = frictionride.resolve(
        "paper",
        {
            "run.convolution_quadrature": "trapezoid",
            "run.convolution": "direct",
            "run.lead_in_m": 0.0,
            **overrides,
        },
    )
    grid = simulation.time_grid(params)
    green = None
    if params["track.model"] == "beam":
        green = compute_green_function(
            params["track.bending_stiffness_nm2"],
            params["track.mass_per_length_kg_per_m"],
            params["track.foundation_stiffness_n_per_m2"],
            params["track.foundation_damping_ns_per_m2"],
            params.speed_ms,
            params["run.dt_s"],
            params["track.green_tolerance"],
        )
    prof = simulation.profile_for(params)
    r = prof(grid.t_s * params.speed_ms)
    return params, grid, green, r, params.speed_ms * float(prof.slope(0.0))


def _naive(params, green, r, v0, **extra):
    p = params
    friction = p["vehicle.friction"]
    n_static = _normal_force_n(p)
    return naive.run_laws(
        None if green is None else green.g_m_per_ns,
        p["run.dt_s"],
        r,
        v0,
        mc=p["vehicle.carbody_mass_kg"],
        mw=p["vehicle.wheel_mass_kg"],
        ko=p["vehicle.suspension_stiffness_n_per_m"],
        co=p["vehicle.suspension_damping_ns_per_m"],
        fs=p["vehicle.mu_static"] * n_static if friction else 0.0,
        fk=p["vehicle.mu_kinetic"] * n_static if friction else 0.0,
        kh=p["vehicle.contact_stiffness_n_per_m"],
        friction=friction,
        law=p["vehicle.friction_law"],
        kappa=p["vehicle.lenoir_factor"],
        normal_n=n_static,
        vs=p["vehicle.stribeck_velocity_ms"],
        dex=p["vehicle.stribeck_exponent"],
        contact=p["contact.law"],
        q0=_static_load_n(p),
        **extra,
    )


PAIRS = (
    ("zc", kernel.ZC),
    ("zw", kernel.ZW),
    ("vc", kernel.VC),
    ("vw", kernel.VW),
    ("ac", kernel.AC),
    ("aw", kernel.AW),
    ("dq", kernel.DQ),
    ("w", kernel.W),
    ("ff", kernel.FF),
)


def _breakaways(stick):
    stick = np.asarray(stick) > 0.5
    return int(np.count_nonzero(stick[:-1] & ~stick[1:]))


def _orders(errors):
    e = np.asarray(errors, dtype=float)
    return np.log2(e[:-1] / e[1:])


# ------------------------------------------------------------------------------------------
# 1. Limits of the laws


#: the paper's vehicle at 120 km/h on 100 m of its profile scaled to 2.19 mm RMS: stick-slip
STICK_SLIP_RUN = {
    "run.speed_kmh": SPEED_KMH,
    "run.distance_m": 100.0,
    "irregularity.rms_mm": 2.19,
    "run.lead_in_m": 0.0,
}


def _assert_same_run(a, b, allowed_to_differ):
    """Every series equal (signed zeros aside, see below) and every summary value equal
    (NaN where both are NaN: the Wb metrics without a lead-in) but those named."""
    for column in a.series.columns:
        x, y = a.series[column].to_numpy(), b.series[column].to_numpy()
        assert np.array_equal(x, y), column
        if x.dtype.kind == "f":
            # the bits differ only where both are zero: elastic_n in stick is
            # -ko*zr - co*v_rel with v_rel = +-0 (0 * a predicted slip velocity of either sign)
            differ = x.view(np.uint64) != y.view(np.uint64)
            assert np.all(x[differ] == 0.0), column
    keys = set(a.summary) | set(b.summary)
    for key in keys - set(allowed_to_differ) - {"elapsed_s"}:
        u, v = a.summary[key], b.summary[key]
        same = u == v or (
            isinstance(u, float) and isinstance(v, float) and math.isnan(u) and math.isnan(v)
        )
        assert same, (key, u, v)


def test_lenoir_without_a_link_is_the_constant_law_bit_for_bit():
    """kappa = 0 with N_0 the constant law's N: the limits mu (N_0 + 0 ko zr) are the
    constant ones exactly, on a case that sticks and slips."""
    const = frictionride.simulate("paper", STICK_SLIP_RUN)
    assert 0.2 < const.summary["stick_fraction"] < 0.8 and const.summary["slip_events"] > 20
    lenoir = frictionride.simulate(
        "paper",
        {
            **STICK_SLIP_RUN,
            "vehicle.friction_law": "lenoir",
            "vehicle.lenoir_factor": 0.0,
            "vehicle.lenoir_base_force_n": frictionride.resolve("paper")["vehicle.normal_force_n"],
        },
    )
    assert lenoir.summary["friction_law"] == "lenoir"
    _assert_same_run(const, lenoir, {"friction_law"})


def test_stribeck_with_an_infinite_velocity_is_constant_friction_at_mu_s():
    """v_s = 1e300: (|v|/v_s)^2 underflows to 0 at every speed, so the kinetic force is
    mu_s N exactly, which the constant law with mu_k = mu_s gives too (it takes the
    vectorised step, the Stribeck lane the scalar one with its Newton solve)."""
    const = frictionride.simulate("paper", {**STICK_SLIP_RUN, "vehicle.mu_kinetic": 0.18})
    assert 0.2 < const.summary["stick_fraction"] < 0.8 and const.summary["slip_events"] > 20
    stribeck = frictionride.simulate(
        "paper",
        {
            **STICK_SLIP_RUN,
            "vehicle.friction_law": "stribeck",
            "vehicle.stribeck_velocity_ms": 1e300,
            "vehicle.stribeck_exponent": 2.0,
        },
    )
    assert stribeck.summary["kinetic_friction_kn"] < const.summary["kinetic_friction_kn"]
    _assert_same_run(const, stribeck, {"friction_law", "kinetic_friction_kn"})


#: Free decay with Coulomb friction (tests/test_friction_references.py): the car body released
#: 17 mm above an immovable wheel on a rigid rail, Fs = 6 kN, Fk = 5 kN; it turns three times
#: and stops at the fourth turn.
DECAY = {
    "track.model": "rigid",
    "vehicle.wheel_mass_kg": 1e12,
    "static_friction_kn": 6.0,
    "run.dt_s": 2.5e-5,
}
DECAY_ZR0_M, DECAY_S = 0.017, 0.9


def _decay(extra):
    params = frictionride.resolve("paper", {**DECAY, **extra})
    n = int(round(DECAY_S / params["run.dt_s"]))
    out = simulation.run_kernel(params, None, np.zeros(n + 1), 0.0, zr0_m=DECAY_ZR0_M)
    stick = out[kernel.STICK]
    # released at step 1, stuck from the stop on: one slip, one stop
    assert stick[0] == 1.0 and stick[1] == 0.0 and stick[-1] == 1.0
    assert np.count_nonzero(np.diff(stick) != 0.0) == 2
    return out[kernel.ZC] - out[kernel.ZW]


def test_stribeck_tends_to_the_constant_law_as_v_s_falls():
    """As v_s -> 0 the Stribeck excess (Fs - Fk) e(|v|/v_s) acts only within a time
    ~ v_s/|a| of each v_rel = 0 (the release and the turns, where the relative acceleration a
    is 3 to 5 m/s^2 here). Its impulse there, (Fs - Fk) (v_s/|a|) Gamma(1 + 1/delta), does not
    cancel at a turn (|a| jumps with the friction's sign), so it shifts the phase of the
    motion by O(v_s): the largest difference of zc - zw from the constant law's must fall in
    proportion to v_s. Its work, ~ (Fs - Fk) v_s^2/|a|, is O(v_s^2), and so is the change of
    the turning amplitudes, hence of the stop position.

    Measured (dt = 2.5e-5 s, and the same to 4 digits at 5e-5 and 1e-5: the friction layer,
    v_s/|a| = 0.25 ms at v_s = 1e-3, is resolved): max|dz| = 8.29e-5, 2.45e-5, 8.14e-6 m, i.e.
    8.29e-3, 8.15e-3, 8.14e-3 m per m/s of v_s, ratios / the v_s ratio 1.017 and 1.001; the stop
    moves by 2.2e-5, 1.96e-6, 2.17e-7 m, orders 2.02 and 2.00. The band on the first
    ratios, [0.95, 1.10], leaves room for the O(v_s^2) term (+1.7 % at v_s = 1e-2) and refuses
    anything but first order (an O(1) difference would give 0.3, an O(v_s^2) one 3.3)."""
    z_const = _decay({})
    v_s = np.array([1e-2, 3e-3, 1e-3])
    motion, stop = [], []
    for v in v_s:
        z = _decay({"vehicle.friction_law": "stribeck", "vehicle.stribeck_velocity_ms": v})
        motion.append(np.max(np.abs(z - z_const)))
        stop.append(abs(z[-1] - z_const[-1]))
    motion, stop = np.array(motion), np.array(stop)
    assert np.all(np.diff(motion) < 0.0) and np.all(np.diff(stop) < 0.0)
    v_ratio = v_s[:-1] / v_s[1:]
    first = (motion[:-1] / motion[1:]) / v_ratio
    assert np.all((first > 0.95) & (first < 1.10)), (motion, first)
    second = np.log(stop[:-1] / stop[1:]) / np.log(v_ratio)
    assert np.all(np.abs(second - 2.0) < 0.2), (stop, second)
    # and the difference is the Stribeck layer's, not rounding: well above it, well below z
    assert 1e-6 < motion[-1] < 1e-3 * DECAY_ZR0_M


# ------------------------------------------------------------------------------------------
# 2. Against the naive reference


#: The car body released 12 mm above the wheel with a damper (6e5 N s/m, about twice the
#: critical 2 sqrt(ko Mc)) that keeps it sliding down the whole run: v_rel < 0 from the first
#: step to the last, no switch. The naive starts it sliding from rest with the slip's
#: accelerations, which is what the kernel's release (a breakaway at the start of step 1) is.
RELEASE = {
    "track.model": "beam",
    "run.speed_kmh": SPEED_KMH,
    "run.distance_m": SPEED_MS * 0.15,
    "irregularity.rms_mm": 1.0,
    "vehicle.suspension_damping_ns_per_m": 6e5,
}
RELEASE_ZR0_M = 0.012
PERMANENT_SLIP = {
    "lenoir": {"vehicle.friction_law": "lenoir", "vehicle.lenoir_factor": 0.4},
    "stribeck": {"vehicle.friction_law": "stribeck", "vehicle.stribeck_velocity_ms": 3e-3},
    # delta = 1: the curve's slope at v = 0 is finite, -(Fs - Fk)/v_s, where the slip starts
    "stribeck-delta-1": {
        "vehicle.friction_law": "stribeck",
        "vehicle.stribeck_velocity_ms": 3e-3,
        "vehicle.stribeck_exponent": 1.0,
    },
    "stribeck-delta-3.5": {
        "vehicle.friction_law": "stribeck",
        "vehicle.stribeck_velocity_ms": 3e-3,
        "vehicle.stribeck_exponent": 3.5,
    },
    "lenoir-hertz": {
        "vehicle.friction_law": "lenoir",
        "vehicle.lenoir_factor": 0.4,
        "contact.law": "hertz",
    },
}


@pytest.mark.parametrize("case", sorted(PERMANENT_SLIP))
def test_permanent_slip_matches_naive_to_rounding(case):
    """No switch, so the two must agree to rounding (measured 1e-12): the Lenoir limit
    following zr through the slip (the kinetic force falls 9 % as zr falls from 12 to 7.9 mm),
    the Stribeck force from Fs at the release down the curve towards Fk (v_rel reaches
    0.04 m/s = 13 v_s) with the trapezoid's implicit v_rel by brentq, and Hertz's contact by
    brentq. Step 0 is left out: the kernel records no forces there."""
    params, grid, green, r, v0 = _setup({**RELEASE, **PERMANENT_SLIP[case]})
    out = simulation.run_kernel(params, green, r, v0, zr0_m=RELEASE_ZR0_M)
    ref = _naive(params, green, r, v0, zr0=RELEASE_ZR0_M, start_slip=-1.0)
    v_rel = out[kernel.VC] - out[kernel.VW]
    assert np.all(out[kernel.STICK][1:] == 0.0) and np.all(v_rel[1:] < 0.0)
    assert np.all(ref["stick"] == 0.0)
    for name, row in PAIRS:
        assert rel_max_diff(out[row][1:], ref[name][1:]) < 1e-9, name
    ff = out[kernel.FF][1:]
    n_static = _normal_force_n(params)
    fs, fk = params["vehicle.mu_static"] * n_static, params["vehicle.mu_kinetic"] * n_static
    if params["vehicle.friction_law"] == "stribeck":
        assert ff.max() > fk + 0.4 * (fs - fk) and ff.min() < fk + 0.05 * (fs - fk)
    else:
        assert ff.max() - ff.min() > 0.05 * fk


#: 1 m waves of 4 mm at 120 km/h (33 Hz): the wheel leaves the rail, free and locked alike
HARSH_AMPLITUDE_M = 4e-3


@pytest.fixture(scope="module")
def harsh_profile(tmp_path_factory):
    x = np.arange(0.0, 12.0, 0.01)
    path = tmp_path_factory.mktemp("profiles") / "harsh.csv"
    np.savetxt(
        path,
        np.column_stack([x, HARSH_AMPLITUDE_M * np.sin(2 * np.pi * x)]),
        delimiter=",",
        header="x_m,r_m",
        comments="",
    )
    return path


@pytest.mark.parametrize("case", ["no friction", "locked"])
def test_hertz_contact_matches_naive_to_rounding_through_flight(case, harsh_profile):
    """Without switching of the suspension (no friction; or locked by a static friction
    nothing reaches) the Hertz contact's nonlinear equation is the only difference from the
    linear cases of tests/test_kernel.py: solved by Newton in the kernel, by brentq in the
    naive, with dQ = -Q0 in flight; the wheel's flights and landings (one each, 166 and 2383
    steps off the rail) agree to rounding (measured 1e-12), and so does the kernel's count of
    the steps that end off the rail."""
    extra = {"vehicle.friction": False} if case == "no friction" else {"static_friction_kn": 1e9}
    params, grid, green, r, v0 = _setup(
        {
            "run.speed_kmh": SPEED_KMH,
            "run.distance_m": SPEED_MS * 0.15,
            "irregularity.profile_path": str(harsh_profile),
            "contact.law": "hertz",
            **extra,
        }
    )
    loss = np.zeros((1, 3))
    out = simulation.run_kernel(params, green, r, v0, loss_out=loss)
    ref = _naive(params, green, r, v0, locked=case == "locked")
    for name, row in PAIRS:
        if name == "ff" and case != "locked":
            continue
        assert rel_max_diff(out[row], ref[name]) < 1e-9, name
    off = ref["gap"] <= 0.0
    q0 = _static_load_n(params)
    assert np.count_nonzero(off) > 100
    assert np.array_equal(off, out[kernel.DQ] == -q0)
    assert out[kernel.DQ].min() == -q0
    assert loss[0, 2] == np.count_nonzero(off)
    assert loss[0, 1] == np.count_nonzero(off[1:] & ~off[:-1])


STATISTICAL_LAWS = {
    "lenoir": {"vehicle.friction_law": "lenoir", "vehicle.lenoir_factor": 0.4},
    "stribeck": {"vehicle.friction_law": "stribeck", "vehicle.stribeck_velocity_ms": 0.01},
    "hertz": {"contact.law": "hertz"},
}


@pytest.mark.parametrize("law", sorted(STATISTICAL_LAWS))
def test_stick_slip_under_each_law_agrees_statistically_with_naive(law):
    """Stick and slip on the beam (120 km/h, 40 m, dt = 2e-4 s): the naive switches at step
    boundaries only, so it is first order in dt and its switching instants wander by up to a
    step; compare the RMS car body acceleration and the stick fraction over seeds, not
    series. Measured: a_eff within 3e-4 run by run (stick fractions equal to 1e-3), for the
    constant law 1e-4 to 3e-4 alike; the bound is 1e-3."""
    rel = []
    for seed in range(3):
        params, grid, green, r, v0 = _setup(
            {
                "run.speed_kmh": SPEED_KMH,
                "run.distance_m": 40.0,
                "run.dt_s": 2e-4,
                "run.convolution": "recursive",
                "irregularity.seed": seed,
                **STATISTICAL_LAWS[law],
            }
        )
        out = simulation.run_kernel(params, green, r, v0)
        ref = _naive(params, green, r, v0, history=green.g_m_per_ns.size - 2)
        stick = out[kernel.STICK] > 0.5
        assert 0.1 < stick.mean() < 0.9 and _breakaways(stick) > 10
        assert abs(stick.mean() - ref["stick"].mean()) < 0.01
        a_k = np.sqrt(np.mean(out[kernel.AC] ** 2))
        a_n = np.sqrt(np.mean(ref["ac"] ** 2))
        rel.append((a_k - a_n) / a_n)
    assert np.all(np.abs(rel) < 1e-3), rel


# ------------------------------------------------------------------------------------------
# 3. Hertz against linear contact


def test_hertz_departs_from_linear_in_proportion_to_the_amplitude():
    """Q0 + dQ = Q0 (1 + d/d0)^(3/2) = Q0 + kH d + (3/8) (Q0/d0^2) d^2 + ...: Hertz is the
    linear law plus a term of relative size d/(4 d0), stiffer in compression, softer in
    unloading. With the suspension locked (a static friction of 10 MN) on the beam, the
    relative difference of the largest dQ (and of the smallest) from the linear law's must
    halve with the profile's amplitude.

    Measured at 2 and 1 mm RMS: +1.24e-3 and +6.18e-4 for max dQ (11.4 and 5.7 kN), ratio
    2.01; -1.46e-3 and -7.19e-4 for min dQ, ratio 2.03 (and 2.01, 2.00 on halving again). It
    is small because the contact is 1/16 of the compliance in series with the track's."""
    rel, dq = {}, {}
    for rms in (2.0, 1.0):
        for law in ("linear", "hertz"):
            run = frictionride.simulate(
                "paper",
                {
                    "run.speed_kmh": SPEED_KMH,
                    "run.distance_m": 60.0,
                    "run.lead_in_m": 0.0,
                    "static_friction_kn": 1e4,
                    "irregularity.rms_mm": rms,
                    "contact.law": law,
                },
            )
            assert run.summary["stick_fraction"] == 1.0
            dq[rms, law] = run.series["dq_n"].to_numpy()
        lin, hz = dq[rms, "linear"], dq[rms, "hertz"]
        rel[rms] = ((hz.max() - lin.max()) / lin.max(), (hz.min() - lin.min()) / -lin.min())
    # the linear law is linear: twice the profile, twice the force, to rounding
    assert rel_max_diff(2.0 * dq[1.0, "linear"], dq[2.0, "linear"]) < 1e-12
    for i in (0, 1):
        assert rel[2.0][i] > 0.0 and rel[1.0][i] > 0.0  # stiffer up, softer down
        ratio = rel[2.0][i] / rel[1.0][i]
        assert 1.8 < ratio < 2.2, (rel, ratio)
    assert 1e-4 < rel[2.0][0] < 1e-2


# ------------------------------------------------------------------------------------------
# 4. Free flight


MC_KG, MW_KG, KO_N_PER_M, KH_N_PER_M = 9350.0, 650.0, 2.5e6, 1.68e9
FLIGHT_DT_S = 5e-5


def _flight_time_s(drop_m):
    """The closed-form time from the loss of contact to the landing after the rail drops by
    ``drop_m`` under a vehicle at rest in static equilibrium (rigid rail, no friction, no
    damper; dynamic coordinates from static equilibrium, positive downward).

    In flight Q0 + dQ = 0, i.e. dQ = -Q0 = -M g (M = Mc + Mw). The centre of mass,
    M zg'' = -dQ = M g, falls freely: zg = g t^2/2. The relative coordinate zr = zc - zw,
    mu zr'' = -ko zr + (Mc/M) dQ = -ko zr - Mc g (mu = Mc Mw/M), from rest at zr = 0:
    zr = -(Mc g/ko)(1 - cos(w t)), w^2 = ko/mu (the spring, relieved of the wheel's support,
    pushes the wheel away from the car body). The wheel zw = zg - (Mc/M) zr =
    g t^2/2 + (Mc/M)(Mc g/ko)(1 - cos(w t)) (initially zw'' = g M/Mw: it falls faster than
    g). It lands where its compression d0 + zw - h returns to 0, d0 = 1.5 Q0/kH the static
    compression of the Hertz law whose stiffness at Q0 is kH."""
    m_tot = MC_KG + MW_KG
    q0 = m_tot * G_MS2
    d0 = 1.5 * q0 / KH_N_PER_M
    omega = math.sqrt(KO_N_PER_M * m_tot / (MC_KG * MW_KG))

    def compression(t):
        zw = 0.5 * G_MS2 * t * t + (MC_KG / m_tot) * (MC_KG * G_MS2 / KO_N_PER_M) * (
            1.0 - math.cos(omega * t)
        )
        return d0 + zw - drop_m

    assert compression(0.0) < 0.0 < compression(0.1)  # off the rail at once, down in 0.1 s
    return optimize.brentq(compression, 0.0, 0.1, xtol=1e-16, rtol=1e-15)


def _smoothstep(s):
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def _step_profile(path, drop_m, x_mid_m, width_m=5e-5):
    """A measured profile with the rail dropping by drop_m (r grows: positive downward) over
    width_m (0.03 V dt at 120 km/h) centred on x_mid_m, flat elsewhere; sampled every 10 um,
    so that the spline's ringing at the ramp's ends dies within a few um."""
    x = np.arange(0.0, 0.4, 1e-5)
    r = drop_m * _smoothstep((x - x_mid_m) / width_m + 0.5)
    np.savetxt(
        path, np.column_stack([x, r]), delimiter=",", header="x_m,r_m", comments="", fmt="%.17g"
    )
    return str(path)


def _flight_run(profile, law, distance_m):
    return frictionride.simulate(
        "paper",
        {
            "track.model": "rigid",
            "vehicle.friction": False,
            "contact.law": law,
            "run.speed_kmh": SPEED_KMH,
            "run.dt_s": FLIGHT_DT_S,
            "run.distance_m": distance_m,
            "run.lead_in_m": 0.0,
            "irregularity.profile_path": profile,
        },
        series=False,
    ).summary


def test_free_flight_after_a_step_down_lands_at_the_closed_form_time(tmp_path):
    """The rail drops by 1 mm (11 d0, d0 = 0.088 mm) at x = 5 cm (1.5 ms at rest first):
    one flight of T = 3.484 ms (:func:`_flight_time_s`). The run ends 6 ms in, after the
    landing (5.0 ms) and before the rebound of the undamped rigid-rail contact leaves the rail
    again (6.9 ms).

    Measured: 3.5003 ms, 0.33 dt long (0.42 dt with the drop elsewhere in its step). The
    rail drops inside one step, which no step sample sees: the compression's linear
    interpolation puts the loss d0/h = 0.09 of the way into that step, and the velocity
    Verlet step responds as if the force had vanished at mid-step, each up to a step off
    where the rail really dropped (the next test puts the drop where neither is). Under the
    linear law the same step puts the contact in tension, dQ ~ -kH h = -1.7 MN."""
    profile = _step_profile(tmp_path / "drop.csv", 1e-3, 0.05)
    flight = _flight_time_s(1e-3)
    hertz = _flight_run(profile, "hertz", 0.2)
    q0 = (MC_KG + MW_KG) * G_MS2
    assert hertz["contact_loss_events"] == 1
    assert abs(hertz["contact_loss_time_s"] - flight) < FLIGHT_DT_S, (hertz, flight)
    assert abs(hertz["contact_loss_steps"] - flight / FLIGHT_DT_S) <= 1.0
    assert hertz["dq_min_n"] >= -q0 and hertz["dq_min_n"] == pytest.approx(-q0, rel=1e-12)
    assert hertz["contact_loss"] is True
    linear = _flight_run(profile, "linear", 0.2)
    assert linear["dq_min_n"] < -q0 and linear["dq_min_n"] < -0.5 * KH_N_PER_M * 1e-3


def test_loss_and_landing_are_located_inside_their_steps(tmp_path):
    """The rail drops by 2 d0 with its middle, where the compression reaches 0, at the middle
    of a step. Then the compression goes from d0 to -d0 over that step and its linear
    interpolation puts the loss at mid-step, where it is; velocity Verlet's trapezoid is exact
    for a force that vanishes at mid-step; the flight (T = 1.078 ms, 21.6 steps) ends inside
    a step, located there by the same interpolation. Counting whole steps would be off by
    about half a step; measured 0.0046 dt (1e-4 dt at dt/2). The run ends before the
    rebound (5.2 ms)."""
    m_tot = MC_KG + MW_KG
    d0 = 1.5 * m_tot * G_MS2 / KH_N_PER_M
    profile = _step_profile(tmp_path / "drop2.csv", 2.0 * d0, SPEED_MS * FLIGHT_DT_S * 30.5)
    flight = _flight_time_s(2.0 * d0)
    s = _flight_run(profile, "hertz", 0.11)
    assert s["contact_loss_events"] == 1
    assert abs(s["contact_loss_time_s"] - flight) < 0.05 * FLIGHT_DT_S, (s, flight)


# ------------------------------------------------------------------------------------------
# 5. The Lenoir law's switching is second order in dt


#: tests/test_friction_references.py's stick-slip case (rigid rail, a 3 m cosine of 1 mm ramped
#: in over 50 ms, 0.3 s, 8 breakaways) under the Lenoir law with kappa = 0.4: the normal force
#: kappa ko zr moves by -1.2 to +1.0 kN about its 36.7 kN as zr moves
LENOIR_CASE = {"vehicle.friction_law": "lenoir", "vehicle.lenoir_factor": 0.4}


def _lenoir_stick_slip(dt_s):
    params = frictionride.resolve(
        "paper",
        {"track.model": "rigid", "run.speed_kmh": SPEED_KMH, "run.dt_s": dt_s, **LENOIR_CASE},
    )
    t = np.arange(int(round(0.3 / dt_s)) + 1) * dt_s
    ramp = 0.5 * (1.0 - np.cos(np.pi * np.clip(t / 0.05, 0.0, 1.0)))
    return params, 1e-3 * ramp * np.cos(2 * np.pi * SPEED_MS * t / 3.0)


def test_lenoir_switching_is_second_order_where_step_boundaries_are_first():
    """As tests/test_friction_references.py does for the constant law: the largest difference
    of zc - zw between successive halvings of dt (2e-5 ... 1.25e-6 s) falls at second order
    in the kernel (measured 2.01, 2.00, 2.01), with the breakaway where |F_req| reaches the
    Lenoir limit mu_s (N_0 + kappa F_spring) at the stuck zr; the naive Lenoir (switching at
    step boundaries) converges to the same motion at first order, its error against a kernel
    run at dt = 6.25e-7 s taken over three halvings together (measured 1.7e-7 ... 3.2e-8 m,
    order 0.79; at 2.5e-6 s 30 times the kernel's 1.1e-9 m). A limit off by a factor in its
    slope would leave the naive's error standing at the two models' difference."""
    dts = [2e-5 / 2**j for j in range(5)]
    ref_dt = dts[-1] / 2
    ref_params, ref_r = _lenoir_stick_slip(ref_dt)
    ref = simulation.run_kernel(ref_params, None, ref_r, 0.0)
    ref_z = ref[kernel.ZC] - ref[kernel.ZW]
    n_breakaways = _breakaways(ref[kernel.STICK])
    assert n_breakaways == 8
    n_static = _normal_force_n(ref_params)
    dn = LENOIR_CASE["vehicle.lenoir_factor"] * ref_params["vehicle.suspension_stiffness_n_per_m"]
    assert dn * (ref_z.max() - ref_z.min()) > 0.05 * n_static  # the limit moves
    kernel_z, naive_err = [], []
    for j, dt in enumerate(dts):
        params, r = _lenoir_stick_slip(dt)
        out = simulation.run_kernel(params, None, r, 0.0)
        assert _breakaways(out[kernel.STICK]) == n_breakaways
        kernel_z.append((out[kernel.ZC] - out[kernel.ZW])[:: round(dts[0] / dt)])
        if j < 4:
            slow = _naive(params, None, r, 0.0)
            assert _breakaways(slow["stick"]) == n_breakaways
            naive_err.append(np.max(np.abs(slow["zc"] - slow["zw"] - ref_z[:: round(dt / ref_dt)])))
    diffs = [np.max(np.abs(a - b)) for a, b in zip(kernel_z[:-1], kernel_z[1:])]
    orders = _orders(diffs)
    assert np.all(np.abs(orders - 2.0) < 0.2), orders
    naive_order = math.log2(naive_err[0] / naive_err[-1]) / (len(naive_err) - 1)
    assert 0.5 < naive_order < 1.5, (naive_order, naive_err)
    kernel_err = np.max(np.abs(kernel_z[3] - ref_z[:: round(dts[0] / ref_dt)]))
    assert naive_err[-1] > 10 * kernel_err


# ------------------------------------------------------------------------------------------
# 6. Refusals


def _stribeck_dt_limit_s(params):
    """The Stribeck law's time step limit restated: the slip step's equation for v_rel,
    v = v0 + dt/2 (a0 - (co v + s F(|v|) + ...)/mu), has a derivative in v of at least 1/2
    while dt <= mu v_s / ((Fs - Fk) max|e'|), e(x) = exp(-x^delta); max|e'| by a bounded
    scalar search here (1 at x = 0 for delta = 1)."""
    p = params
    mc, mw = p["vehicle.carbody_mass_kg"], p["vehicle.wheel_mass_kg"]
    delta = p["vehicle.stribeck_exponent"]
    drop = (p["vehicle.mu_static"] - p["vehicle.mu_kinetic"]) * _normal_force_n(p)
    best = optimize.minimize_scalar(
        lambda x: -delta * x ** (delta - 1) * math.exp(-(x**delta)),
        bounds=(0.0, 3.0),
        method="bounded",
        options={"xatol": 1e-12},
    )
    slope = max(-best.fun, 1.0 if delta == 1.0 else 0.0)
    return mc * mw / (mc + mw) * p["vehicle.stribeck_velocity_ms"] / (drop * slope)


@pytest.mark.parametrize(
    "overrides,key,value,allowed",
    [
        (
            {"vehicle.friction_law": "bogus"},
            "vehicle.friction_law",
            "bogus",
            "constant | lenoir | stribeck",
        ),
        ({"vehicle.stribeck_exponent": 0.5}, "vehicle.stribeck_exponent", 0.5, "[1, 10]"),
        ({"vehicle.stribeck_exponent": 10.5}, "vehicle.stribeck_exponent", 10.5, "[1, 10]"),
        ({"vehicle.stribeck_velocity_ms": 0.0}, "vehicle.stribeck_velocity_ms", 0.0, "> 0"),
        ({"vehicle.lenoir_factor": -0.1}, "vehicle.lenoir_factor", -0.1, "[0, 10]"),
        ({"contact.law": "x"}, "contact.law", "x", "linear | hertz"),
    ],
)
def test_bad_law_values_are_refused_naming_key_value_and_rule(overrides, key, value, allowed):
    with pytest.raises(ParameterError) as info:
        frictionride.resolve("paper", overrides)
    assert info.value.key == key and info.value.value == value
    assert allowed in str(info.value) and key in str(info.value)


@pytest.mark.parametrize("delta", [1.0, 2.0, 4.0])
def test_a_stribeck_velocity_too_small_for_the_step_is_refused_at_the_limit(delta):
    """dt = 5e-5 s: v_s set so that the limit falls a millionth above and below dt; refused
    below, with an error naming run.dt_s, its value, v_s and the limit."""
    over = {"vehicle.friction_law": "stribeck", "vehicle.stribeck_exponent": delta}
    unit = frictionride.resolve("paper", {**over, "vehicle.stribeck_velocity_ms": 1.0})
    dt = unit["run.dt_s"]
    v_at_limit = dt / _stribeck_dt_limit_s(unit)  # the limit is proportional to v_s
    ok = frictionride.resolve(
        "paper", {**over, "vehicle.stribeck_velocity_ms": v_at_limit * (1 + 1e-6)}
    )
    assert _stribeck_dt_limit_s(ok) > dt
    v_small = v_at_limit * (1 - 1e-6)
    with pytest.raises(ParameterError) as info:
        frictionride.resolve("paper", {**over, "vehicle.stribeck_velocity_ms": v_small})
    err = info.value
    assert err.key == "run.dt_s" and err.value == dt
    text = str(err)
    assert "stribeck" in text and "v_s" in text
    limit = _stribeck_dt_limit_s(unit) * v_small  # here the limit is just below dt
    numbers = [float(m) for m in re.findall(r"\d+(?:\.\d+)?e[-+]?\d+|\d+\.\d+", text)]
    assert any(abs(n - limit) <= 1e-5 * limit for n in numbers), (limit, text)
    # no falling friction, no limit: mu_k = mu_s, or no friction at all
    for extra in ({"vehicle.mu_kinetic": 0.18}, {"vehicle.friction": False}):
        frictionride.resolve("paper", {**over, "vehicle.stribeck_velocity_ms": v_small, **extra})


def test_the_cli_refuses_a_bad_law_with_exit_status_2():
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "frictionride.cli",
            "simulate",
            "--set",
            "run.distance_m=5",
            "--set",
            "vehicle.stribeck_exponent=0.5",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert "vehicle.stribeck_exponent" in proc.stderr and "[1, 10]" in proc.stderr
    assert "Traceback" not in proc.stderr


# ------------------------------------------------------------------------------------------
# 7. The laws as axes of a sweep


def test_law_axes_sweep_as_simulate_runs_them(tmp_path):
    """friction_law x contact.law x static friction: vehicle keys all, so one group of 12
    lanes, the paper's laws beside the others in the same chunks; each row's a_eff is
    ``simulate``'s for its point (a lane's arithmetic is the same whatever its neighbours)."""
    fixed = {
        "run.speed_kmh": SPEED_KMH,
        "run.distance_m": 30.0,
        "run.lead_in_m": 0.0,
        "run.dt_s": 2e-4,
        "vehicle.stribeck_velocity_ms": 0.02,
    }
    spec = {
        "name": "laws",
        "set": fixed,
        "axes": {
            "vehicle.friction_law": ["constant", "lenoir", "stribeck"],
            "contact.law": ["linear", "hertz"],
            "static_friction_kn": [2.0, 5.0],
        },
    }
    runs = frictionride.sweep(spec, out=tmp_path / "laws", jobs=1)
    assert len(runs) == 12 and runs["group_id"].nunique() == 1
    assert set(zip(runs["friction_law"], runs["contact_law"])) == {
        (f, c) for f in ("constant", "lenoir", "stribeck") for c in ("linear", "hertz")
    }
    for row in runs.itertuples():
        one = frictionride.simulate(
            "paper",
            {
                **fixed,
                "vehicle.friction_law": row.friction_law,
                "contact.law": row.contact_law,
                "static_friction_kn": row.static_friction_kn,
            },
            series=False,
        ).summary
        assert one["friction_law"] == row.friction_law and one["contact_law"] == row.contact_law
        assert row.a_eff_ms2 == pytest.approx(one["a_eff_ms2"], rel=1e-12, abs=0.0)
        assert row.stick_fraction == one["stick_fraction"]
    # the laws reached the kernel: at one static friction, six different rides
    at = runs[runs["static_friction_kn"] == 5.0]
    assert at["a_eff_ms2"].nunique() == 6
