"""The vehicle kernel's switches and contact losses, located inside the step.

1. Convergence through stick and slip: a_eff of the bogie and the wagon at halving steps
   falls at second order (each switch located inside its step, the rest of the step taken
   in the new state), and the switches are the same at every step.
2. ``run.dt_s = auto`` for the bogie and the wagon: within ``run.accuracy`` of a run at a
   quarter of its step.
3. A vehicle's contact losses (frictionride.metrics.contact_losses): against a naive
   reference that samples every wheel's gap finely between the kernel's samples; Hertz on a
   wagon never pulls; on a bogie, the vehicle's time between the longest wheel's and the
   wheels' sum; on the paper's eighth, the lanes kernel's located time.
4. The bogie and the wagon in stick-slip against tests/naive_stick_slip.py, an
   event-driven reference integrated by scipy: second-order convergence of the motion, the
   same switches element by element (under Stribeck's law, whose stops can graze, at the
   finest step), under every friction law (Coulomb, Lenoir, Stribeck) and both contact laws
   (linear, Hertzian), on both vehicles.
"""

import math

import numpy as np
import pytest

from frictionride import convergence, metrics, simulate, simulation, vehicle
from frictionride.parameters import resolve

# --------------------------------------------------------------------------------------------
# 1. convergence through stick and slip

#: halving steps from four times the paper's: the three finest are the steps of the
#: event-driven reference's tests below (section 4), whose cross functions at 80 km/h the
#: session's cache then holds; docs/theory/vehicles.md's table goes on to 6.25e-6 s
LADDER_S = (2e-4, 1e-4, 5e-5, 2.5e-5)
FRICTION_KN = (1.0, 1.5, 2.5)


@pytest.mark.parametrize("kmh", [80.0, 120.0])
@pytest.mark.parametrize("preset", ["bogie", "wagon"])
def test_stick_slip_converges_at_second_order(preset, kmh):
    """The differences of a_eff between successive halvings fall fourfold (second order);
    switches at the ends of steps fall twofold. Measured orders in the closing table of
    docs/theory/vehicles.md; the test asks the median of each ladder's two observed orders
    over the friction levels to be above 1.6, and no run's differences to grow."""
    runs = convergence.vehicle_ladder(preset, kmh, FRICTION_KN, LADDER_S)
    orders = []
    for k in range(len(FRICTION_KN)):
        a = np.array([runs[dt][k]["a_eff_ms2"] for dt in LADDER_S])
        events = {runs[dt][k]["slip_events"] for dt in LADDER_S}
        assert len(events) == 1 and events.pop() > 2, (k, events)
        assert 0.0 < runs[LADDER_S[-1]][k]["stick_fraction"] < 1.0
        d = np.abs(np.diff(a))
        assert d[-1] < d[0], (k, d)
        orders.extend(np.log2(d[:-1] / d[1:]))
    assert np.median(orders) > 1.6, orders
    assert all(r["switch_order"] == 2 for r in runs[LADDER_S[0]])


# --------------------------------------------------------------------------------------------
# 2. the automatic step


@pytest.mark.parametrize("preset", ["bogie", "wagon"])
def test_the_automatic_step_meets_its_accuracy_on_the_vehicles(preset):
    """run.dt_s = auto (which was refused for the bogie and the wagon while their switches
    fell at the ends of steps): a_eff within run.accuracy (1e-3) of the same run at a
    quarter of the step, in stick-slip at 120 km/h."""
    ov = {"run.speed_kmh": 120.0, "static_friction_kn": 1.5, "run.distance_m": 60.0}
    auto = resolve(preset, {**ov, "run.dt_s": "auto"})
    summary, _ = simulation.simulate_vehicle(auto, series=False)
    fine = resolve(preset, {**ov, "run.dt_s": auto.dt_s / 4})
    reference, _ = simulation.simulate_vehicle(fine, series=False)
    assert 0.0 < summary["stick_fraction"] < 1.0 and summary["slip_events"] > 5
    error = abs(summary["a_eff_ms2"] / reference["a_eff_ms2"] - 1.0)
    assert error < auto["run.accuracy"], error
    assert summary["dt_accuracy"] == auto["run.accuracy"]


# --------------------------------------------------------------------------------------------
# 3. contact losses


def _naive_losses(gaps, fine=4000):
    """Every wheel's gap sampled ``fine`` times per step (midpoints, linear between the
    samples): the time in steps any wheel is out, and the number of intervals it is."""
    n_c, n = gaps.shape
    u = (np.arange(fine) + 0.5) / fine
    dense = gaps[:, :-1, None] + (gaps[:, 1:, None] - gaps[:, :-1, None]) * u
    out = (dense <= 0.0).any(axis=0).ravel()
    time = out.sum() / fine
    starts = np.count_nonzero(out[1:] & ~out[:-1]) + int(out[0])
    return time, starts


def test_contact_losses_against_fine_sampling():
    """Three wheels' gaps that cross zero often, alone and together, some losses
    overlapping, some one wheel's ending where another's begins inside a step: the time
    any wheel is out to the fine sampling's resolution (a crossing's share at most half a
    sample of 1/4000 step), the number of intervals exactly, and each wheel's own time."""
    rng = np.random.default_rng(7)
    n = 300
    t = np.arange(n)
    gaps = np.array(
        [np.sin(0.11 * t + p) + 0.6 + 0.4 * rng.standard_normal(n) for p in (0.0, 1.9, 4.1)]
    )
    gaps[:, 0] = 1.0  # in contact at the first sample, as the reference's count assumes
    wheels, (steps, time, events) = metrics.contact_losses(gaps)
    want_time, want_events = _naive_losses(gaps)
    crossings = np.count_nonzero(np.diff(np.sign(gaps), axis=1))
    assert events == want_events and events > 10
    assert abs(time - want_time) <= crossings / 4000.0, (time, want_time)
    assert steps == int(np.count_nonzero((gaps <= 0.0).any(axis=0)))
    for i, (w_time, w_events) in enumerate(wheels):
        one_time, one_events = _naive_losses(gaps[i : i + 1])
        assert w_events == one_events
        assert abs(w_time - one_time) <= crossings / 4000.0
    assert max(w for w, _ in wheels) <= time <= sum(w for w, _ in wheels)


#: A rough track at 160 km/h under Hertzian contact: wheels leave the rail.
ROUGH_HERTZ = {
    "run.speed_kmh": 160.0,
    "static_friction_kn": 2.0,
    "run.distance_m": 60.0,
    "irregularity.rms_mm": 10.0,
    "irregularity.wavelength_min_m": 1.0,
    "contact.law": "hertz",
}


def test_hertz_on_a_wagon_never_pulls():
    """Under Hertzian contact a wheel's force Q0 + dQ is never negative: at every sample of
    every wheel of a wagon on a rough track at 160 km/h, dQ >= -Q0 (exactly -Q0 in flight),
    and each wheel's dq_min_n_i says the same. The run must lose contact somewhere, so that
    the bound is met by flight and not only by a light track."""
    ov = ROUGH_HERTZ
    params = resolve("wagon", ov)
    summary, frame = simulation.simulate_vehicle(params, series=True)
    model = vehicle.build(params)
    flights = 0
    for i, contact in enumerate(model.contacts):
        q0 = contact.static_load_n
        dq = frame[f"dq_n_{i + 1}"].to_numpy()
        assert q0 > 0 and np.min(dq) >= -q0, (i, np.min(dq), q0)
        assert summary[f"dq_min_n_{i + 1}"] >= -q0
        flights += int(np.count_nonzero(dq == -q0))
        if summary[f"contact_loss_time_s_{i + 1}"] > 0:
            assert np.min(dq) == -q0, i  # in flight the wheel carries nothing
    assert summary["contact_loss"] and flights > 0


def test_a_vehicles_contact_loss_is_the_time_any_wheel_is_out():
    """A bogie on a rough track at 160 km/h under Hertzian contact loses contact at both
    wheels: the vehicle's time without contact lies between the longest wheel's and their
    sum (the wheels are out together some of the time), and the vehicle's intervals are no
    more than the wheels' together."""
    ov = ROUGH_HERTZ
    summary, _ = simulation.simulate_vehicle(resolve("bogie", ov), series=False)
    times = [summary[f"contact_loss_time_s_{i}"] for i in (1, 2)]
    assert all(t > 0 for t in times) and summary["contact_loss"]
    assert max(times) < summary["contact_loss_time_s"] < sum(times)
    assert 0 < summary["contact_loss_events"]
    assert summary["contact_loss_steps"] * simulation.time_grid(
        resolve("bogie", ov)
    ).dt_s == pytest.approx(summary["contact_loss_time_s"], rel=0.2)
    assert math.isfinite(summary["a_eff_ms2"])


def test_the_vehicle_kernel_locates_the_eighths_losses_as_the_lanes_kernel_does():
    """The paper's eighth through the vehicle kernel, without friction, under Hertzian
    contact on a rough track at 160 km/h: its wheel leaves the rail three times, and the
    time without contact is the lanes kernel's, which locates each loss and re-contact on
    the compression between samples (measured 1.8e-12 apart; the force Q0 + dQ, which
    stays at 0 in flight, would lose up to a step at each end of every flight: 1e-3)."""
    ov = {
        "run.speed_kmh": 160.0,
        "vehicle.friction": False,
        "run.distance_m": 60.0,
        "irregularity.rms_mm": 10.0,
        "irregularity.wavelength_min_m": 1.0,
        "contact.law": "hertz",
    }
    fast = simulate("paper", ov).summary
    general, _ = simulation.simulate_vehicle(resolve("paper", ov), series=False)
    assert fast["contact_loss_events"] >= 2
    for key in ("contact_loss_events", "contact_loss_steps"):
        assert general[key] == fast[key], key
    assert general["contact_loss_time_s_1"] == general["contact_loss_time_s"]
    assert abs(general["contact_loss_time_s"] / fast["contact_loss_time_s"] - 1.0) < 1e-9


# --------------------------------------------------------------------------------------------
# 4. an independent stick-slip reference


def _switches(flags):
    """Every element's switches in its stick flags (one row per element, one column per
    sample): (the sample the new state starts at, 1 stuck or 0 slipping), in order."""
    out = []
    for row in flags.astype(int):
        at = np.flatnonzero(np.diff(row)) + 1
        out.append([(int(k), int(row[k])) for k in at])
    return out


def _switch_offset(kernel, reference):
    """The largest offset, in samples, between each of the kernel's switches and the
    reference's of the same element (:func:`_switches` of each, on the same samples), or
    None where an element's switches are not the same sequence."""
    worst = 0
    for mine, theirs in zip(kernel, reference, strict=True):
        if len(mine) != len(theirs) or any(a[1] != b[1] for a, b in zip(mine, theirs)):
            return None
        worst = max([worst] + [abs(a[0] - b[0]) for a, b in zip(mine, theirs)])
    return worst


def _reference(preset, params, x):
    """tests/naive_stick_slip.py's model of the vehicle ``preset`` with the parameters
    ``params`` and the laws they name, its wheels at ``x`` (m) riding the profile of
    test_vehicles._sine_run."""
    import naive_stick_slip as nss
    import naive_vehicle as nv
    from test_vehicles import AMPLITUDE_M, WAVELENGTHS_M

    shift = x - x.min()
    wavenumbers = 2 * np.pi / np.asarray(WAVELENGTHS_M)
    speed_ms = params.speed_ms

    def profile(tt):
        """Every wheel's profile at t (a time, or an array of them): the run's
        ramp(t) Sum A sin(2 pi (V t + x_i - x_rear) / lambda)."""
        tt = np.asarray(tt, dtype=float)
        ramp = 1.0 if (tt.ndim == 0 and tt >= 1.0) else nv.smooth_ramp(tt, 1.0)
        place = shift.reshape(-1, *([1] * tt.ndim)) + speed_ms * tt
        waves = np.sin(np.multiply.outer(place, wavenumbers)).sum(axis=-1)
        return ramp * AMPLITUDE_M * waves

    laws = {}
    if params["vehicle.friction_law"] == "lenoir":
        dn = params["vehicle.lenoir_factor"] * params["vehicle.suspension_stiffness_n_per_m"]
        laws["lenoir"] = (params["vehicle.mu_static"] * dn, params["vehicle.mu_kinetic"] * dn)
    if params["vehicle.friction_law"] == "stribeck":
        laws["stribeck"] = (
            params["vehicle.stribeck_velocity_ms"],
            params["vehicle.stribeck_exponent"],
        )
    if params["contact.law"] == "hertz":
        # every wheel's static load: the vehicle's weight shared by its wheels
        laws["hertz_q0"] = [params.static_load_n] * len(x)
    naive = {"bogie": nv.naive_bogie, "wagon": nv.naive_wagon}[preset]
    return nss.StickSlipVehicle(
        naive(params),
        params["vehicle.contact_stiffness_n_per_m"],
        params.static_friction_n,
        params.kinetic_friction_n,
        profile,
        **laws,
    )


def _against_the_reference(extra, fs_kn=2.0, dts=(1e-4, 5e-5, 2.5e-5), preset="bogie"):
    """The bogie (or ``preset``) on a rigid track over a ramped sine profile for 2 s, with
    ``extra`` parameters, at each step of ``dts`` (each a whole multiple of the last),
    against tests/naive_stick_slip.py with the same laws, sampled at the last step. At each
    step: the largest error of the frame's bounce and of the wheels' dQ, as fractions of
    their largest values (on the first step's samples); the kernel's slip events; and the
    largest offset (s) of the kernel's switches from the reference's sampled at that step
    (:func:`_switch_offset`; None where they are not the same switches)."""
    from test_vehicles import WAVELENGTHS_M, _sine_run

    errors, events, dq_errors, offsets = [], [], [], []
    for dt in dts:
        ov = {
            "track.model": "rigid",
            "static_friction_kn": fs_kn,
            "run.speed_kmh": 80.0,
            "run.dt_s": dt,
            **extra,
        }
        params, t, series, summary, x, _ = _sine_run(preset, ov, WAVELENGTHS_M, duration_s=2.0)
        fine = int(round(dt / dts[-1]))  # this step in the reference's samples
        if dt == dts[0]:
            reference = _reference(preset, params, x)
            t_fine = simulation.TimeGrid(dts[-1], (t.size - 1) * fine, 0).t_s
            q_fine, stick_fine, _ = reference.run(t_fine)
            t_ref, q_ref = t_fine[::fine], q_fine[:, ::fine]
            assert np.allclose(t_ref, t, rtol=0.0, atol=1e-12)
            scale = np.max(np.abs(q_ref[0]))
            dq_ref = reference.contact(t_ref, q_ref)
            dq_scale = np.max(np.abs(dq_ref))
        every = int(round(dts[0] / dt))
        frame_z = series["coordinates"][0, ::every]
        assert frame_z.size == t_ref.size
        errors.append(np.max(np.abs(frame_z - q_ref[0])) / scale)
        dq_errors.append(np.max(np.abs(series["dq"][:, ::every] - dq_ref)) / dq_scale)
        events.append(summary["slip_events"])
        sampled = stick_fine[:, ::fine]
        assert sampled.shape == series["stick"].shape
        offset = _switch_offset(_switches(series["stick"]), _switches(sampled))
        offsets.append(None if offset is None else offset * dt)
    return errors, events, offsets, dq_errors


#: the largest offset (s) of a switch from the reference's at the finest step of a ladder
#: (measured at most 3.8e-5 s)
SWITCH_OFFSET_S = 1e-4


def _assert_second_order(errors, events, offsets, dq_errors=None):
    """The kernel against the reference (:func:`_against_the_reference`): at every step
    the reference's switches, element by element, in the same order, so the same
    break-aways at every step; at the finest step each within SWITCH_OFFSET_S of the
    reference's; the motion (and the wheels' forces, where given) at second order, the
    finest step within 2e-4 of the bounce."""
    assert all(o is not None for o in offsets), (offsets, events)
    assert offsets[-1] <= SWITCH_OFFSET_S, offsets
    assert len(set(events)) == 1 and events[0] > 30, events
    _assert_the_motion(errors)
    if dq_errors is not None:  # the contact's oscillation on the rigid track
        assert dq_errors[0] / dq_errors[1] > 3.0 and dq_errors[1] / dq_errors[2] > 3.0, dq_errors


def _assert_the_motion(errors):
    """The motion's errors against the reference at second order, the finest step within
    2e-4 of the largest bounce."""
    assert errors[0] / errors[1] > 3.0 and errors[1] / errors[2] > 3.0, errors
    assert errors[-1] < 2e-4, errors


def _assert_grazing_stops(errors, events, offsets):
    """Under Stribeck's law a stopping element's holding force starts at its limit, so a
    stop can graze it: a switch too short to move the motion may come or go as the step
    falls. The motion at second order; at the finest step the reference's switches, each
    within SWITCH_OFFSET_S."""
    assert offsets[-1] is not None and offsets[-1] <= SWITCH_OFFSET_S, (offsets, events)
    assert min(events) > 30, events
    _assert_the_motion(errors)


def test_the_reference_agrees_with_itself():
    """The reference at a hundred times looser tolerance takes the same switches and the same
    motion, to 1e-7 of the frame's largest bounce: the bogie at Fs 3 kN, where the reference
    once missed switches (cascades, and excursions past a limit within one of scipy's steps)
    and its two runs took different ones (8e-3 apart on the wagon at 2 kN). Measured 8.6e-9,
    135 switches in both."""
    from test_vehicles import WAVELENGTHS_M, _sine_run

    ov = {"track.model": "rigid", "static_friction_kn": 3.0, "run.speed_kmh": 80.0}
    params, t, _, _, x, _ = _sine_run("bogie", {**ov, "run.dt_s": 1e-4}, WAVELENGTHS_M, 2.0)
    runs = [
        _reference("bogie", params, x).run(t, rtol=rtol, atol=1e-3 * rtol) for rtol in (1e-11, 1e-9)
    ]
    (q_tight, stick_tight, n_tight), (q_loose, stick_loose, n_loose) = runs
    assert n_tight == n_loose > 100, (n_tight, n_loose)
    assert _switch_offset(_switches(stick_tight), _switches(stick_loose)) == 0
    apart = np.max(np.abs(q_tight[0] - q_loose[0])) / np.max(np.abs(q_tight[0]))
    assert apart < 1e-7, apart


def test_the_bogie_converges_to_an_event_driven_reference_through_stick_slip():
    """The bogie on a rigid track, both friction elements in stick-slip (Fs 2 kN) over a
    ramped sine profile for 2 s, against tests/naive_stick_slip.py: the same model written
    again in the naive vehicle's own coordinates and integrated by scipy's DOP853 between
    the switches scipy locates (131 of them; the reference itself agrees with its run at a
    hundred times looser tolerance to 8e-9 of the frame's largest bounce). The kernel's frame
    bounce follows it at second order: measured 3.1e-4, 7.5e-5 and 1.9e-5 of the largest
    bounce at dt = 5e-5, 2.5e-5 and 1.25e-5 s (the contact spring's (omega dt)^2 / 12 on the
    rigid track), the reference's switches at every step, the last within 1.3e-5 s; the
    wheels' dQ at second order too, 2.7e-2, 6.8e-3, 1.7e-3 of its largest value (its
    high-frequency part on the rigid track). At the paper's 1e-4 s (1.7e-3 off) two near
    misses go the other way, a slip of 1.7 ms missed and one of 1.5 ms added, the same 66
    break-aways by chance. (At Fs 3 kN the reference's switches from 2.5e-5 s: 1.8e-3,
    8.9e-5 and 2.2e-5 of the bounce at 5e-5, 2.5e-5 and 1.25e-5 s.)"""
    errors, events, offsets, dq_errors = _against_the_reference({}, dts=(5e-5, 2.5e-5, 1.25e-5))
    _assert_second_order(errors, events, offsets, dq_errors)


def test_hertzian_contact_on_the_bogie_converges_to_the_reference():
    """As above under Hertzian contact (every wheel's force C_H delta^(3/2) of its total
    compression, written again in the reference): measured 2.1e-3, 5.3e-4 and 1.3e-4 of the
    frame's largest bounce, order 2.0, the same 64 break-aways at every step (127 switches
    in the reference); the wheels' dQ 9.7e-2, 2.5e-2, 6.4e-3 of its largest value."""
    errors, events, offsets, dq_errors = _against_the_reference({"contact.law": "hertz"})
    _assert_second_order(errors, events, offsets, dq_errors)


def test_stribeck_friction_on_the_bogie_converges_to_the_reference():
    """As above under Stribeck's law (a slipping element's force falling from Fs at rest
    towards Fk as it speeds up, written again in the reference): measured 6.9e-4, 1.8e-4 and
    4.6e-5 of the frame's largest bounce at 5e-5, 2.5e-5 and 1.25e-5 s, orders 1.9 and 2.0
    (2.3e-3 at 1e-4 s). Under this law a stopping element's holding force starts at its
    limit, so a stop can graze it: the kernel's count moves by one a halving (131, 132, 133
    from 1e-4 s) while the motion converges, a switch too short to move it. From 2.5e-5 s
    the kernel's switches are the reference's 265, each within 1.5e-4 s and then 3.8e-5 s."""
    errors, events, offsets, _ = _against_the_reference(
        {"vehicle.friction_law": "stribeck"}, dts=(5e-5, 2.5e-5, 1.25e-5)
    )
    _assert_grazing_stops(errors, events, offsets)


def test_lenoir_friction_on_the_bogie_converges_to_the_reference():
    """As above under Lenoir's law (each element's limits grow with its spring's
    deflection, written again in the reference). Here a slipping element's rate falls to
    1.5 um/s at t = 0.8669 s in the reference and turns back without stopping: at 2.5e-5 s
    and above the kernel's rate, its error second order in the step, reaches zero there and
    the element sticks for 0.6 ms, another sequence (71, 73, 72 break-aways at 1e-4, 5e-5,
    2.5e-5 s). From 1.25e-5 s the reference's 139 switches at every step, the same 70
    break-aways: measured 2.1e-5, 6.3e-6, 1.7e-6 of the frame's largest bounce at 1.25e-5,
    6.25e-6, 3.125e-6 s; the wheels' dQ 2.7e-3, 8.0e-4, 2.2e-4."""
    errors, events, offsets, dq_errors = _against_the_reference(
        {"vehicle.friction_law": "lenoir"}, dts=(1.25e-5, 6.25e-6, 3.125e-6)
    )
    _assert_second_order(errors, events, offsets, dq_errors)


def test_the_wagon_converges_to_the_reference_through_stick_slip():
    """The wagon, its four friction elements in stick-slip (Fs 3 kN, where the reference
    agrees with its own run at a hundred times looser tolerance to 2e-8 of the car body's
    largest bounce, the same 278 switches), against the reference with the naive wagon:
    measured 2.4e-3, 5.2e-4 (and at 1.25e-5 s below) of the largest bounce at dt = 5e-5
    and 2.5e-5 s, the same 140 break-aways. At the paper's 1e-4 s the kernel takes another
    sequence (135 break-aways, 1.3e-2 off): a stuck element's holding force peaks 22 N
    below its 3 kN limit at t = 0.629 s in the reference, and the kernel's, 60 N high at
    that step (the rigid track's contact oscillation, second order in dt), passes it. So
    the ladder starts at half the paper's step."""
    errors, events, offsets, dq_errors = _against_the_reference(
        {}, fs_kn=3.0, dts=(5e-5, 2.5e-5, 1.25e-5), preset="wagon"
    )
    _assert_second_order(errors, events, offsets)


#: halving steps for the wagon under the other laws, from a quarter of the paper's
WAGON_FINE_S = (2.5e-5, 1.25e-5, 6.25e-6)


def test_lenoir_friction_on_the_wagon_converges_to_the_reference():
    """The wagon at Fs 3 kN under Lenoir's law against the reference: the same 143
    break-aways at 2.5e-5, 1.25e-5 and 6.25e-6 s (284 switches in the reference; at 5e-5 s,
    141), measured 3.4e-3, 6.2e-4, 1.3e-4 of the car body's largest bounce; the wheels' dQ
    1.4e-1, 6.7e-3, 1.4e-3."""
    errors, events, offsets, dq_errors = _against_the_reference(
        {"vehicle.friction_law": "lenoir"}, fs_kn=3.0, dts=WAGON_FINE_S, preset="wagon"
    )
    _assert_second_order(errors, events, offsets, dq_errors)


def test_hertzian_contact_on_the_wagon_converges_to_the_reference():
    """The wagon at Fs 3 kN under Hertzian contact against the reference: the same 133
    break-aways at every step (264 switches in the reference; 131 at 5e-5 s, 1.4e-2 off),
    measured 6.0e-4, 1.6e-4, 4.2e-5 of the car body's largest bounce, order 1.9 and 2.0;
    the wheels' dQ 1.3e-2, 3.6e-3, 9.3e-4."""
    errors, events, offsets, dq_errors = _against_the_reference(
        {"contact.law": "hertz"}, fs_kn=3.0, dts=WAGON_FINE_S, preset="wagon"
    )
    _assert_second_order(errors, events, offsets, dq_errors)


def test_stribeck_friction_on_the_wagon_converges_to_the_reference():
    """The wagon at Fs 3 kN under Stribeck's law against the reference: measured 1.5e-3,
    4.2e-4, 1.1e-4 of the car body's largest bounce, orders 1.9 and 2.0; 269, 271, 271
    break-aways (a grazing stop at 2.5e-5 s, as on the bogie). From 1.25e-5 s the kernel's
    switches are the reference's 539, each within 1e-4 s and then 3.1e-5 s; among them
    cascades (a join whose hold pushes another stuck element past its limit: it breaks away
    at the same instant) and an element's slip of 26 us between two other elements'
    switches."""
    errors, events, offsets, _ = _against_the_reference(
        {"vehicle.friction_law": "stribeck"}, fs_kn=3.0, dts=WAGON_FINE_S, preset="wagon"
    )
    _assert_grazing_stops(errors, events, offsets)
