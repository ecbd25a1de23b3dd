"""The vehicles with several bodies and wheels (frictionride.vehicle and the general kernel,
frictionride.kernel.run_vehicle_lanes) against independent references.

1. The locked and the free linear bogie and wagon on a sine profile, in the time domain,
   against the harmonic steady state of tests/naive_vehicle.py (the vehicles and the beam's
   moving-frame receptance derived again), on a rigid track and on the beam.
2. The bogie's wheelbase filter: a wavelength of twice the wheelbase puts the wheels in
   antiphase, so the frame's bounce is not excited.
3. Two eighths far apart in one vehicle (300 m on a rigid track, 50 m on the beam) are two
   independent eighths.
4. The general kernel on the paper's eighth against the fast lanes kernel.
5. The general kernel's time-step convergence through stick and slip.
"""

import math
import sys

import numba
import numpy as np
import pytest

import naive_vehicle as nv
from frictionride import irregularity, simulate, simulation, spec as spec_mod, sweep, vehicle
from frictionride.errors import ParameterError
from frictionride.parameters import resolve

AMPLITUDE_M = 1e-3
WAVELENGTHS_M = (3.0, 7.0, 20.0)
#: the free suspension's viscous damper: the start's free vibration dies within the run
FREE_DAMPING_NS_PER_M = 100e3
LOCKED = {"static_friction_kn": 1000.0}
FREE = {"vehicle.friction": False, "vehicle.suspension_damping_ns_per_m": FREE_DAMPING_NS_PER_M}


def _track(params):
    if params["track.model"] == "rigid":
        return None
    return (
        params["track.bending_stiffness_nm2"],
        params["track.mass_per_length_kg_per_m"],
        params["track.foundation_stiffness_n_per_m2"],
        params["track.foundation_damping_ns_per_m2"],
    )


def _naive(params):
    return {"bogie": nv.naive_bogie, "wagon": nv.naive_wagon}[params["vehicle.layout"]](params)


def _sine_run(
    preset,
    overrides,
    wavelengths,
    duration_s=5.0,
    ramp_s=1.0,
    model=None,
):
    """Run ``preset`` (its vehicle, or ``model``) through run_vehicle_group on the profile
    r(x) = ramp(t) Sum A sin(2 pi x / lambda), the wheel at x_i riding x = V t + x_i - x_rear;
    the smooth ramp starts the run at rest and leaves next to no free vibration."""
    params = resolve(
        preset,
        {
            "run.lead_in_m": 0.0,
            "run.distance_m": 10.0,
            "run.coupling_tolerance": 0.0,
            **overrides,
        },
    )
    dt = params.dt_s
    grid = simulation.TimeGrid(dt, int(round(duration_s / dt)), 0)
    model = vehicle.build(params) if model is None else model
    x = model.contact_positions_m
    coupling = simulation.coupling_for(params, grid.n_steps, x)
    t = grid.t_s
    ramp = nv.smooth_ramp(t, ramp_s)
    shift = x - x.min()
    r = np.array(
        [
            ramp
            * sum(
                AMPLITUDE_M * np.sin(2 * np.pi * (params.speed_ms * t + s) / lam)
                for lam in wavelengths
            )
            for s in shift
        ]
    )
    series = {}
    (summary,) = simulation.run_vehicle_group(
        [params],
        grid,
        coupling,
        r,
        np.zeros(len(x)),
        None,
        {},
        profile_stats={},
        series=series,
        models=[model],
    )
    return params, t, series, summary, x, coupling


def _fit_window(t, omegas, start_s):
    """The samples from ``start_s`` over whole periods of the slowest harmonic."""
    period = 2 * np.pi / min(omegas)
    n_periods = int((t[-1] - start_s) / period)
    assert n_periods >= 2
    return (t >= start_s) & (t < start_s + n_periods * period)


def _compare_harmonics(params, t, series, x, wavelengths, start_s=2.5):
    """For every harmonic: the time-domain amplitudes (least squares over the steady state)
    and the naive frequency-domain ones of each wheel's dQ and each car body output's
    acceleration; returns the largest relative errors (of |Y| and of the complex Y)."""
    veh = _naive(params)
    np.testing.assert_allclose(veh.x_wheels, x)
    v = params.speed_ms
    omegas = [2 * np.pi * v / lam for lam in wavelengths]
    sel = _fit_window(t, omegas, start_s)
    locked = bool(params["vehicle.friction"])
    fit_dq = np.array([nv.harmonic_fit(t[sel], y[sel], omegas) for y in series["dq"]])
    fit_acc = np.array([nv.harmonic_fit(t[sel], y[sel], omegas) for y in series["acc"]])
    errors = []
    for k, (w, lam) in enumerate(zip(omegas, wavelengths)):
        r = -1j * AMPLITUDE_M * np.exp(2j * np.pi * (x - x.min()) / lam)
        alpha = nv.receptance_matrix(_track(params), v, w, x)
        _, dq, acc = nv.harmonic_response(
            veh, w, r, alpha, kh=params["vehicle.contact_stiffness_n_per_m"], locked=locked
        )
        for got, ref in ((fit_dq[:, k], dq), (fit_acc[:, k], acc)):
            errors.append(
                (
                    lam,
                    float(np.max(np.abs(np.abs(got) - np.abs(ref)) / np.abs(ref))),
                    float(np.max(np.abs(got - ref) / np.abs(ref))),
                )
            )
    return errors


# --------------------------------------------------------------------------------------------
# 1. frequency domain


def test_naive_receptance_residues_against_the_integral():
    """The residue sum of the receptance against a numerical integral over the wavenumber,
    at the wheels' offsets ahead and behind."""
    params = resolve("bogie", {"run.speed_kmh": 120.0})
    tr = _track(params)
    v = params.speed_ms
    for w in (2 * np.pi * v / 3.0, 2 * np.pi * v / 20.0):
        for d in (0.0, 1.8, -1.8, -9.0):
            a = nv.beam_receptance(*tr, v, w, d)
            b = nv.beam_receptance_quad(*tr, v, w, d)
            assert abs(a - b) <= 1e-6 * abs(a), (w, d, a, b)
    # the cross receptance is not symmetric: the beam moves with the load
    a_ahead = nv.beam_receptance(*tr, v, 2 * np.pi * v / 7.0, 1.8)
    a_behind = nv.beam_receptance(*tr, v, 2 * np.pi * v / 7.0, -1.8)
    assert abs(a_ahead - a_behind) > 0.1 * abs(a_ahead)


CASES = [
    (preset, kmh, mode)
    for preset in ("bogie", "wagon")
    for kmh in (80.0, 120.0)
    for mode in ("locked", "free")
]


def _case_overrides(track, kmh, mode):
    return {"track.model": track, "run.speed_kmh": kmh, **(LOCKED if mode == "locked" else FREE)}


def _check_frequency_domain(track, preset, kmh, mode, tol):
    params, t, series, summary, x, _ = _sine_run(
        preset, _case_overrides(track, kmh, mode), WAVELENGTHS_M
    )
    if mode == "locked":
        assert summary["stick_fraction"] == 1.0
    else:
        assert summary["stick_fraction"] == 0.0
    errors = _compare_harmonics(params, t, series, x, WAVELENGTHS_M)
    worst_abs = max(e[1] for e in errors)
    worst_complex = max(e[2] for e in errors)
    assert worst_abs < tol, errors
    assert worst_complex < tol, errors
    return worst_abs, worst_complex


@pytest.mark.parametrize("preset,kmh,mode", CASES)
def test_frequency_domain_rigid_track(preset, kmh, mode):
    """On a rigid track (alpha = 0): measured 1e-6 (locked) to 2.4e-5 (free, the complex
    amplitudes) of |dQ_i| and of the accelerations."""
    _check_frequency_domain("rigid", preset, kmh, mode, 1e-4)


@pytest.mark.parametrize("preset,kmh,mode", CASES)
def test_frequency_domain_beam(preset, kmh, mode):
    """On the beam, with every pair of wheels coupled: measured 3e-5 of |dQ_i| and of the
    accelerations (4e-5 of the complex amplitudes); at lambda = 3 m the time step's (second
    order: 8e-6, 2.1e-6, 6.2e-7 at dt = 5e-5, 2.5e-5, 1.25e-5 on the locked bogie at 80
    km/h), at 20 m what the start leaves in the fitted window. The issue's target is 1e-3;
    2e-4 also catches the cross coupling taken the wrong way round (ahead for behind:
    3e-4 to 3e-3)."""
    _check_frequency_domain("beam", preset, kmh, mode, 2e-4)


# --------------------------------------------------------------------------------------------
# 2. the wheelbase filter


def _bogie_harmonics(track, wavelength, kmh):
    """The locked bogie on a sine of ``wavelength``: the harmonic amplitudes of the frame's
    bounce acceleration (the output "centre", m/s^2), its pitch (rad) and the front wheel's
    dQ (N)."""
    params, t, series, summary, x, _ = _sine_run(
        "bogie",
        {"track.model": track, "run.speed_kmh": kmh, **LOCKED},
        (wavelength,),
        duration_s=2.0,
        ramp_s=0.5,
    )
    assert summary["stick_fraction"] == 1.0
    omega = 2 * np.pi * params.speed_ms / wavelength
    sel = _fit_window(t, [omega], 1.0)
    pitch = vehicle.build(params).coordinates.index("frame_pitch_rad")

    def amplitude(y):
        return abs(nv.harmonic_fit(t[sel], y[sel], [omega])[0])

    return (
        amplitude(series["acc"][0]),
        amplitude(series["coordinates"][pitch]),
        amplitude(series["dq"][0]),
    )


def _wheelbase_filter(track):
    """(bounce ratio, pitch ratio, dQ ratio) of lambda = 2 L (the wheels in antiphase) at
    120 km/h to lambda = L (in phase) at 60 km/h: the same frequency V / lambda."""
    wb = resolve("bogie")["vehicle.wheelbase_m"]
    in_phase = _bogie_harmonics(track, wb, 60.0)
    antiphase = _bogie_harmonics(track, 2 * wb, 120.0)
    return tuple(a / b for a, b in zip(antiphase, in_phase))


@pytest.mark.parametrize("track", ["rigid", "beam"])
def test_wheelbase_filter(track):
    """The bounce for lambda = 2 L is below 5 % of that for lambda = L, while the frame
    pitches and the wheels are loaded. Measured bounce ratio: 3e-15 on a rigid track (the two
    wheels' forces cancel exactly), 2.7e-4 on the beam (its moving-frame coupling of the
    wheels is not symmetric ahead and behind). The dQ ratio, 0.09 and 0.06, is that of the
    pitch's inertia (I / (L/2)^2 over two wheels) to the bounce's mass."""
    bounce, pitch, dq = _wheelbase_filter(track)
    assert bounce < 0.05
    assert dq > 0.02
    assert pitch > 10.0  # in phase, the frame does not pitch


# --------------------------------------------------------------------------------------------
# 3. two eighths far apart are two eighths

#: How far apart the two eighths run: 300 m on a rigid track. On the beam 50 m, with the
#: coupling's tolerance raised to 1e-2: the beam's cross Green's function 300 m on takes
#: ~640 s to compute (50 m: ~16 s, once, then cached), and the coupling ratio (the L1 norm of
#: the cross weights, which the bending waves' fast chirp keeps up) falls only slowly with
#: the distance: 2.2e-2 at 25 m, 6.1e-3 at 50 m, 1.0e-3 at 100 m, 1.6e-5 at 300 m.
SEPARATION_M = {"rigid": 300.0, "beam": 50.0}
BEAM_COUPLING_TOLERANCE = 1e-2


def _two_eighths(eighth, separation_m, output):
    """A vehicle of two of ``eighth`` (a built eighth: car body over a wheel, its spring,
    damper and friction element, its contact), the front one ``separation_m`` ahead of the
    rear one, nothing between them. Coordinates: front car body, front wheel, rear car body,
    rear wheel; its one output ("centre"): the ``output`` ("front" or "rear") car body. (One
    output gives it the bogie's shape, whose compiled kernel the suite has already.)"""
    n = 4
    carbody, wheel = eighth.bodies
    (element,) = eighth.elements
    (contact,) = eighth.contacts
    bodies, elements, contacts, outputs = [], [], [], []
    for k, (x, name) in enumerate(((separation_m, "front"), (0.0, "rear"))):

        def embed(row, k=k):
            out = np.zeros(n)
            out[2 * k : 2 * k + 2] = row
            return out

        for body in (carbody, wheel):
            bodies.append(
                vehicle.Body(
                    f"{body.name}_{name}", body.mass_kg, 0.0, embed(body.bounce), np.zeros(n)
                )
            )
        elements.append(
            vehicle.Element(
                f"suspension_{name}",
                embed(element.deflection),
                element.stiffness_n_per_m,
                element.damping_ns_per_m,
                element.friction,
            )
        )
        contacts.append(
            vehicle.Contact(
                f"wheel_{name}",
                x,
                embed(contact.wheel),
                contact.static_load_n,
                contact.stiffness_n_per_m,
                contact.law,
            )
        )
        if name == output:
            outputs.append(("centre", embed(eighth.outputs[0][1])))
    coordinates = ("carbody_front_z_m", "wheel_front_z_m", "carbody_rear_z_m", "wheel_rear_z_m")
    return vehicle.Vehicle(
        "two_eighths", coordinates, tuple(bodies), tuple(elements), tuple(contacts), tuple(outputs)
    )


def _independent_runs(overrides, separation_m):
    """The two eighths ``separation_m`` apart in one run of the general kernel, and each eighth alone:
    through the general kernel (layout eighth) and through the fast one (``simulate`` for the
    rear, whose profile is the run's own; run_group on the front one's samples)."""
    params = resolve("paper", overrides)
    grid = simulation.time_grid(params)
    green = simulation.green_for(params)
    conv = simulation.convolution_for(params, green, grid.n_steps)
    # the same synthesised profile, long enough for the front wheel (a longer synthesis
    # starts bit for bit as the run's own)
    profile = irregularity.synthesize(
        params.irregularity_amplitude_m_rad,
        params["irregularity.wavelength_min_m"],
        params["irregularity.wavelength_max_m"],
        params["irregularity.seed"],
        params.total_length_m + separation_m + 10.0,
    )
    x = grid.t_s * params.speed_ms
    v = params.speed_ms
    rows = {"front": profile(x + separation_m), "rear": profile(x)}
    slopes = {
        "front": v * float(profile.slope(separation_m)),
        "rear": v * float(profile.slope(0.0)),
    }

    runs = {}
    for output in ("front", "rear"):  # the same run, its output each car body in turn
        two = _two_eighths(vehicle.build(params), separation_m, output)
        coupling = simulation.coupling_for(
            params, grid.n_steps, two.contact_positions_m, green, conv
        )
        numerics = simulation.vehicle_numerics(params, grid, green, conv, coupling)
        series = {}
        (summary,) = simulation.run_vehicle_group(
            [params],
            grid,
            coupling,
            np.ascontiguousarray([rows["front"], rows["rear"]]),
            np.array([slopes["front"], slopes["rear"]]),
            None,
            numerics,
            profile_stats={},
            series=series,
            models=[two],
        )
        runs[output] = summary, series
    # an output does not act on the run
    np.testing.assert_array_equal(runs["front"][1]["dq"], runs["rear"][1]["dq"])
    summary_both = {**runs["front"][0], "a_eff_rear_ms2": runs["rear"][0]["a_eff_ms2"]}
    both = {"dq": runs["front"][1]["dq"], "acc": [runs[k][1]["acc"][0] for k in ("front", "rear")]}
    alone, alone_summary, fast, fast_summary = {}, {}, {}, {}
    own = simulation.coupling_for(params, grid.n_steps, np.zeros(1), green, conv)
    for name in ("front", "rear"):
        series = {}
        (alone_summary[name],) = simulation.run_vehicle_group(
            [params],
            grid,
            own,
            np.ascontiguousarray(rows[name][None, :]),
            np.array([slopes[name]]),
            None,
            {},
            profile_stats={},
            series=series,
        )
        alone[name] = series
    run = simulate("paper", overrides)
    np.testing.assert_array_equal(run.series["r_m"].to_numpy(), rows["rear"])
    fast["rear"] = {"ac": run.series["ac_ms2"].to_numpy(), "dq": run.series["dq_n"].to_numpy()}
    fast_summary["rear"] = run.summary
    out = np.empty((len(simulation.kernel.SERIES), grid.n_steps + 1))
    (fast_summary["front"],) = simulation.run_group(
        [params],
        grid,
        conv,
        np.ascontiguousarray(rows["front"]),
        slopes["front"],
        None,
        {},
        profile_stats={},
        series=out,
    )
    fast["front"] = {"ac": out[simulation.kernel.AC], "dq": out[simulation.kernel.DQ]}
    return summary_both, both, coupling, alone_summary, alone, fast_summary, fast


def _rel(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b)))


def _check_independent(track, overrides):
    ov = {"track.model": track, "run.distance_m": 200.0, "run.speed_kmh": 80.0, **overrides}
    if track == "beam":
        ov["run.coupling_tolerance"] = BEAM_COUPLING_TOLERANCE
    summary, both, coupling, alone_summary, alone, fast_summary, fast = _independent_runs(
        ov, SEPARATION_M[track]
    )
    if track == "beam":
        # both cross pairs dropped, their coupling below the tolerance
        assert coupling.pairs == ((0, 0), (1, 1))
        assert summary["dropped_pairs"] == "1-2 2-1"
        assert summary["coupled_pairs"] == ""
        assert 0.0 < summary["dropped_coupling_max"] < BEAM_COUPLING_TOLERANCE
    diffs = {}
    for k, name in enumerate(("front", "rear")):
        diffs[name] = {
            "dq_general": _rel(both["dq"][k], alone[name]["dq"][0]),
            "acc_general": _rel(both["acc"][k], alone[name]["acc"][0]),
            "dq_fast": _rel(both["dq"][k], fast[name]["dq"]),
            "acc_fast": _rel(both["acc"][k], fast[name]["ac"]),
        }
    a_eff = {"front": summary["a_eff_ms2"], "rear": summary["a_eff_rear_ms2"]}
    a_eff_diffs = {
        name: (
            abs(a_eff[name] / alone_summary[name]["a_eff_ms2"] - 1.0),
            abs(a_eff[name] / fast_summary[name]["a_eff_ms2"] - 1.0),
        )
        for name in a_eff
    }
    return summary, diffs, a_eff_diffs


LINEAR_EIGHTH = {"vehicle.friction": False, "vehicle.suspension_damping_ns_per_m": 20e3}


@pytest.mark.parametrize("track", ["rigid", "beam"])
def test_far_apart_contacts_linear(track):
    """Each wheel's dQ and each car body's acceleration against the eighth alone: measured
    3.5e-12 (rigid; dQ = kH (zw - r) cancels) and bit for bit (beam) against the general
    kernel, 6e-12 (rigid) and 1e-12 (beam) against the fast one."""
    summary, diffs, a_eff_diffs = _check_independent(track, LINEAR_EIGHTH)
    for name, d in diffs.items():
        for key, value in d.items():
            assert value < 1e-10, (name, key, value)


@pytest.mark.parametrize("track", ["rigid", "beam"])
def test_far_apart_contacts_stick_slip(track):
    """a_eff of each car body against the eighth alone, both kernels locating every switch
    inside its step: measured 1.1e-6 and 3.6e-7 (rigid; 220 slip events) and 1.5e-11 and
    2.4e-10 (beam) against the general kernel, 1.1e-6, 3.3e-7, 3.1e-9 and 2.7e-9 against
    the fast one. A switch of one eighth splits the step of both (the rest of the step
    taken again from the switch), which moves the other's last bits, and stick-slip makes
    that 1e-6 over 200 m on the undamped rigid track (when the switches fell at the ends of
    steps: 1e-14 against the general kernel, 5e-6 to 1.1e-5 against the fast one)."""
    summary, diffs, a_eff_diffs = _check_independent(track, {"static_friction_kn": 1.5})
    assert 0.0 < summary["stick_fraction"] < 1.0
    for name, (general, fast) in a_eff_diffs.items():
        assert general < 2e-5, (name, general)
        assert fast < 2e-5, (name, fast)


# --------------------------------------------------------------------------------------------
# 4. the general kernel on the paper's eighth against the fast kernel

#: the fast kernel's series and the general kernel's
SERIES_PAIRS = (
    ("ac_ms2", "ac_ms2"),
    ("dq_n", "dq_n_1"),
    ("w_m", "w_m_1"),
    ("zc_m", "carbody_z_m"),
    ("zw_m", "wheel_z_m"),
    ("friction_n", "friction_n_1"),
)

BASE_EIGHTH = {"run.speed_kmh": 120.0, "run.distance_m": 200.0}


def _both_kernels(overrides):
    fast = simulate("paper", overrides)
    summary, frame = simulation.simulate_vehicle(resolve("paper", overrides))
    return fast, summary, frame


@pytest.mark.parametrize(
    "overrides",
    [
        {"vehicle.friction": False},
        {"vehicle.friction": False, "vehicle.suspension_damping_ns_per_m": 20e3},
        {**LOCKED},
        {**LOCKED, "run.speed_kmh": 60.0, "track.model": "rigid"},
    ],
    ids=["free", "free-damped", "locked", "locked-rigid"],
)
def test_general_kernel_on_the_eighth_linear(overrides):
    """Measured: 8e-13 of each series' largest value on the beam. On a rigid track with the
    suspension locked nothing damps the vehicle bouncing on its contact spring, and the two
    kernels' roundings (absolute against relative coordinates) add up over the run: 3e-11."""
    fast, summary, frame = _both_kernels({**BASE_EIGHTH, **overrides})
    tol = 1e-10 if overrides.get("track.model") == "rigid" else 1e-12
    for a, b in SERIES_PAIRS:
        x, y = fast.series[a].to_numpy(), frame[b].to_numpy()
        if not np.any(x):
            assert not np.any(y), b
            continue
        assert _rel(y, x) < tol, (a, _rel(y, x))
    np.testing.assert_array_equal(fast.series["stick"].to_numpy(), frame["stick_1"].to_numpy())


@pytest.mark.parametrize(
    "law",
    [{}, {"vehicle.friction_law": "lenoir"}, {"vehicle.friction_law": "stribeck"}],
    ids=["constant", "lenoir", "stribeck"],
)
def test_general_kernel_on_the_eighth_stick_slip(law):
    """Both kernels locate every switch inside its step, so they take the same switches and
    the runs agree as closely as stick-slip allows (a 1e-12 change of input moves a_eff by
    about 1e-4 of itself). Measured: a_eff 2.9e-9 (constant), 4.3e-9 (Lenoir) and 1.8e-8
    (Stribeck) apart, Wb 2.5e-9, 2.1e-9 and 7.3e-9; 67, 67 and 70 slip events in both, the
    same stick fraction. (Switching at the ends of steps, as the general kernel did, gave
    1.1e-5, 2.4e-6 and 7.1e-6.) The general kernel is the bogie's and the wagon's: their
    friction laws are checked here against the eighth's own. Lenoir's limits made blind to
    the spring's deflection would move a_eff by 1.9e-3 (its distance from the constant law
    here)."""
    ov = {"static_friction_kn": 1.5, "run.speed_kmh": 80.0, "run.distance_m": 200.0, **law}
    fast, summary, frame = _both_kernels(ov)
    assert 0.0 < fast.summary["stick_fraction"] < 1.0 and fast.summary["slip_events"] > 20
    assert abs(summary["a_eff_ms2"] / fast.summary["a_eff_ms2"] - 1.0) < 1e-7
    assert abs(summary["a_wb_rms_ms2"] / fast.summary["a_wb_rms_ms2"] - 1.0) < 1e-7
    assert summary["slip_events"] == fast.summary["slip_events"]
    assert abs(summary["stick_fraction"] - fast.summary["stick_fraction"]) < 1e-4


# --------------------------------------------------------------------------------------------
# 5. the general kernel's time step through stick and slip

DT_LADDER_S = (5e-5, 2.5e-5, 1.25e-5, 6.25e-6)


def _dt_ladder():
    """a_eff of the bogie in stick-slip at every step of :data:`DT_LADDER_S`."""
    out = {}
    for dt in DT_LADDER_S:
        ov = {
            "static_friction_kn": 1.5,
            "run.speed_kmh": 80.0,
            "run.distance_m": 150.0,
            "run.dt_s": dt,
        }
        summary, _ = simulation.simulate_vehicle(resolve("bogie", ov), series=False)
        out[dt] = summary
    return out


def test_dt_convergence_through_stick_slip():
    """The general kernel through stick and slip, 150 m with the lead-in: the error at the
    paper's step against the finest below 1e-3 and falling (the orders, which a lead-in
    rounded up to whole steps blurs, are in tests/test_vehicle_events.py)."""
    runs = _dt_ladder()
    a = np.array([runs[dt]["a_eff_ms2"] for dt in DT_LADDER_S])
    slips = [runs[dt]["slip_events"] for dt in DT_LADDER_S]
    assert all(0.0 < runs[dt]["stick_fraction"] < 1.0 for dt in DT_LADDER_S)
    assert all(runs[dt]["unsettled_steps"] == 0 for dt in DT_LADDER_S)
    errors = np.abs(a[:-1] / a[-1] - 1.0)
    assert errors[0] < 1e-3, errors
    assert errors[-1] < errors[0], errors
    assert max(slips) - min(slips) <= 3, slips


@pytest.mark.parametrize(
    "preset, entry",
    [("bogie", "run_vehicle_lanes"), ("paper", "run_lanes")],
    ids=["bogie", "eighth"],
)
@pytest.mark.parametrize("field", [0, 1], ids=["unsettled states", "unconverged contacts"])
def test_a_step_whose_solve_did_not_converge_refuses_the_run(monkeypatch, field, preset, entry):
    """An iterative solve that does not converge refuses the run (no summary of an
    unconverged answer), naming the run, the first such step (its time and place) and what
    to change; on every layout, the eighth's Newton solves as the vehicles' passes. The
    kernel's count and first step are forced here: its passes converge on every run the
    suite makes (tests/test_solves.py makes them miss for real)."""
    from frictionride import kernel as kernel_mod

    real = getattr(kernel_mod, entry)

    def unconverged(*args):
        real(*args)
        args[-1][0, field] = 3  # the counts of the first lane
        args[-1][0, len(kernel_mod.COUNT_FIELDS) + field] = 17  # its first such step

    monkeypatch.setattr(kernel_mod, entry, unconverged)
    overrides = {"run.speed_kmh": 80.0, "static_friction_kn": 1.5, "run.distance_m": 20.0}
    with pytest.raises(ParameterError) as info:
        simulate(preset, overrides)
    text = str(info.value)
    assert (
        info.value.key == "run.dt_s"
        and "3 " + kernel_mod.COUNT_FIELDS[field].replace("_", " ") in text
    )
    params = resolve(preset, overrides)
    dt = simulation.time_grid(params).dt_s
    assert f"the first at step 17 (t = {17 * dt:.6g} s, x = {17 * dt * 80 / 3.6:.6g} m)" in text
    layout = params["vehicle.layout"]
    assert f"{layout} run at run.speed_kmh = 80" in text and "static_friction_kn = 1.5" in text
    monkeypatch.setattr(kernel_mod, entry, real)
    if preset == "bogie":
        summary = simulate(preset, overrides).summary  # converged: the counts say so
        assert summary["unsettled_steps"] == 0 and summary["unconverged_contact_steps"] == 0
    else:
        assert simulate(preset, overrides).summary["a_eff_ms2"] > 0  # converged: no refusal


def test_the_car_body_measures_run_once_per_output_not_once_per_wheel(monkeypatch):
    """The car body's spectral measures (Wb, Sperling, the spectrum) are made once for each
    car body output, not again for every wheel; every wheel's contact keys are still those
    the whole metrics of its contact force give."""
    from frictionride import metrics

    calls = []
    real = metrics._spectral

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(metrics, "_spectral", counted)
    ov = {"static_friction_kn": 1.5, "run.speed_kmh": 80.0, "run.distance_m": 20.0}
    params = resolve("wagon", ov)
    summary, frame = simulation.simulate_vehicle(params, series=True)
    model = vehicle.build(params)
    assert len(model.contacts) == 4 and len(calls) == len(model.outputs)
    grid = simulation.time_grid(params)
    for i, contact in enumerate(model.contacts):
        full = metrics.summarize(
            ac=frame["ac_ms2"].to_numpy(),
            stick=frame["stick_1"].to_numpy().astype(np.uint8),
            dq=frame[f"dq_n_{i + 1}"].to_numpy(),
            dt_s=grid.dt_s,
            distance_m=params["run.distance_m"],
            n_lead=grid.n_lead,
            static_load_n=contact.static_load_n,
            hf_cutoff_hz=params.speed_ms / params["irregularity.wavelength_min_m"],
        )
        for key in ("dq_min_n", "dq_max_n", "dq_rms_n", "contact_loss_time_s"):
            if key in full:
                assert summary[f"{key}_{i + 1}"] == full[key], (i, key)


@pytest.mark.parametrize("preset", ["bogie", "wagon"])
@pytest.mark.parametrize("law", ["constant", "stribeck", "lenoir"])
def test_no_friction_element_holds_more_than_its_static_limit(preset, law):
    """At every sample of a bogie's and a wagon's run, every friction element's force is at
    most its static limit (the constant and the Stribeck laws: Fs = mu_s N; Lenoir's:
    max(0, Fs + ls d) at the element's deflection d at that sample, from the series'
    coordinates). Before a joined element could break away again within its step, the wagon
    at 200 km/h held up to 1.48 Fs for a step."""
    for kmh in (80.0, 120.0, 200.0):
        ov = {
            "run.speed_kmh": kmh,
            "static_friction_kn": 2.0,
            "run.distance_m": 100.0,
            "vehicle.friction_law": law,
        }
        params = resolve(preset, ov)
        summary, frame = simulation.simulate_vehicle(params, series=True)
        model = vehicle.build(params)
        assert summary["slip_events"] > 10
        q = np.array([frame[name].to_numpy() for name in model.coordinates])
        deflection = model.element_rows() @ q
        for e, row in enumerate(model.element_table()):
            force = frame[f"friction_n_{e + 1}"].to_numpy()
            fs = row[simulation.kernel.EFS]  # the element's Fs (N) at the static load
            slope = row[simulation.kernel.ELS]  # Lenoir's (N/m), 0 under the other laws
            assert (slope != 0.0) == (law == "lenoir")
            limit = np.maximum(0.0, fs + slope * deflection[e])
            assert fs > 0 and np.max(np.abs(force) - limit * (1 + 1e-12)) <= 0.0, (
                kmh,
                e,
                np.max(np.abs(force) / limit),
            )


@pytest.mark.parametrize("preset", ["bogie", "wagon"])
def test_the_coupled_linear_contacts_meet_their_equations_at_every_step(preset):
    """Each wheel's force meets its contact equation dQ_i = kH (zw_i - w_i - r_i) at every
    sample, w_i the rail's deflection under it with every wheel's current force in it (the
    wheels coupled through the beam: the kernel solves them together, directly for linear
    contacts). Stick-slip at 120 km/h; measured 1e-12 of the largest force."""
    params = resolve(
        preset, {"run.speed_kmh": 120.0, "static_friction_kn": 1.5, "run.distance_m": 40.0}
    )
    summary, frame = simulation.simulate_vehicle(params, series=True)
    model = vehicle.build(params)
    assert summary["coupled_pairs"] and summary["slip_events"] > 0
    q = np.array([frame[name].to_numpy() for name in model.coordinates])
    for i, contact in enumerate(model.contacts):
        dq = frame[f"dq_n_{i + 1}"].to_numpy()
        gap = (
            contact.wheel @ q - frame[f"w_m_{i + 1}"].to_numpy() - frame[f"r_m_{i + 1}"].to_numpy()
        )
        residual = dq[1:] - contact.stiffness_n_per_m * gap[1:]
        assert np.max(np.abs(residual)) <= 1e-9 * np.max(np.abs(dq)), (i, np.max(np.abs(residual)))


@pytest.mark.parametrize("preset", ["bogie", "wagon"])
def test_a_vehicle_lane_gives_the_same_bits_alone_as_beside_others(preset):
    """The vehicle kernel steps a work item's lanes side by side (their coupled histories
    summed across the lanes): each lane's results are bit for bit those it gives alone, so
    that no result depends on which runs share its work item. Stick-slip at thirteen friction
    levels: eight lanes summed two vectors at a time, four in one vector, one alone, as a lane
    alone is."""
    fixed = {"run.speed_kmh": 80.0, "run.distance_m": 30.0}
    axes = {"static_friction_kn": [0.25 * i for i in range(1, 14)]}
    (task,) = sweep.plan(spec_mod.SweepSpec("lanes", preset, fixed, axes))
    group = sweep.prepare_group(task)
    together = group.run(slice(0, 13))
    assert len(together) == 13 and sum(s["slip_events"] > 0 for s in together) >= 10
    for lane in (0, 7, 10, 12):
        (alone,) = group.run(slice(lane, lane + 1))
        for key, value in together[lane].items():
            other = alone[key]
            same = (value == other) or (
                isinstance(value, float) and math.isnan(value) and math.isnan(other)
            )
            assert same, (lane, key, value, other)


def test_the_vehicle_kernel_is_compiled_once_per_vehicle_shape():
    """The vehicle kernel's sizes (coordinates, elements, contacts, outputs) are constants of
    its compiled code: each layout has its own compiled kernel (its shape token's type), and
    a run of the same layout with other values reuses it."""
    from frictionride import kernel as kernel_mod

    def sizes():
        return {tuple(len(t) for t in sig[0]) for sig in kernel_mod._vehicle_steps.signatures}

    overrides = {"run.speed_kmh": 80.0, "static_friction_kn": 1.5, "run.distance_m": 5.0}
    for preset in ("bogie", "wagon"):
        simulate(preset, overrides)
    assert {(4, 2, 2, 1), (8, 4, 4, 3)} <= sizes()
    before = set(kernel_mod._vehicle_steps.signatures)
    simulate("bogie", {**overrides, "static_friction_kn": 2.5, "contact.law": "hertz"})
    assert set(kernel_mod._vehicle_steps.signatures) == before


def test_a_vehicle_shape_needs_rows_over_the_same_coordinates():
    """The shape token refuses element, contact and output rows of different widths (the
    compiled kernel would read past them)."""
    from frictionride import kernel as kernel_mod

    m = vehicle.build(resolve("bogie", {}))
    token = kernel_mod.vehicle_shape(m.element_rows(), m.contact_rows(), m.output_rows())
    assert [len(t) for t in token] == [4, 2, 2, 1]
    with pytest.raises(ValueError, match="same coordinates"):
        kernel_mod.vehicle_shape(m.element_rows(), m.contact_rows()[:, :3], m.output_rows())


def test_no_kernel_is_compiled_once_per_constant_it_is_called_with():
    """numba types a Python int constant as a literal, and a compiled function called with
    one is compiled for that value: the prediction's row offsets (kernel._prow, called with
    each block's index) were compiled 49 times per vehicle, about a third of the vehicle
    kernel's compilation. After runs of the paper's eighth, a bogie and a wagon no compiled
    function of the package has a literal among its argument types, neither in this process
    nor in numba's disk cache (a function called only from compiled code is loaded with its
    caller, not on its own: its signatures are read from its cache index, numba's
    ``IndexDataCacheFile._load_index``, an internal)."""
    for preset in ("paper", "bogie", "wagon"):
        short = {"run.distance_m": 2.0, "run.lead_in_m": 0.5}
        (task,) = sweep.plan(spec_mod.SweepSpec("s", preset, short, {"static_friction_kn": [1.0]}))
        sweep.compute_group(task)
    seen, literal = 0, []
    for name, module in list(sys.modules.items()):
        if not name.startswith("frictionride"):
            continue
        for attr, obj in vars(module).items():
            if isinstance(obj, numba.core.dispatcher.Dispatcher):
                cached = [key[0] for key in obj._cache._cache_file._load_index()]
                for sig in [*obj.overloads, *cached]:
                    seen += 1
                    if any(isinstance(t, numba.types.Literal) for t in sig):
                        literal.append(f"{name}.{attr}{sig}")
    assert seen > 20, "the runs compiled or loaded no kernel"
    assert not literal, literal
