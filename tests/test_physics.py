"""Whole runs against the frequency domain, against themselves at finer steps, and against
the facts the paper states."""

import numpy as np
import pytest

import references
from frictionride import kernel, simulate, simulation
from util import harmonic_amplitude


def _harmonic_run(overrides, wavelength_m, amplitude_m=1e-4, duration_s=6.0, ramp_s=2.0):
    """A cosine profile whose amplitude rises smoothly over ``ramp_s``, so that the lightly
    damped wheel-on-track mode is barely excited and the steady state is reached."""
    params = simulation.resolve(
        "paper",
        {
            "run.lead_in_m": 0.0,
            **overrides,
            "run.distance_m": overrides["run.speed_kmh"] / 3.6 * duration_s,
        },
    )
    grid = simulation.time_grid(params)
    green = simulation.green_for(params)
    x = grid.t_s * params.speed_ms
    omega_x = 2 * np.pi / wavelength_m
    ramp = 0.5 * (1 - np.cos(np.pi * np.clip(grid.t_s / ramp_s, 0.0, 1.0)))
    r = amplitude_m * ramp * np.cos(omega_x * x)
    v0 = 0.0  # r'(0) = 0: the ramp starts flat
    out = simulation.run_kernel(params, green, r, v0)
    return params, grid, out, omega_x * params.speed_ms


def _vehicle_receptance(omega, mc, mw, ko, co, locked):
    """Wheel displacement per unit dQ (the force pressing the rail), N -> m, complex:
    Zw = beta dQ (the oscillator of docs/theory/oscillator.md, "Oscillator and friction", with
    e^{i omega t})."""
    if locked:
        return 1.0 / ((mc + mw) * omega**2)
    kc = ko + 1j * omega * co
    return 1.0 / (mw * omega**2 + kc * mc * omega**2 / (kc - mc * omega**2))


def _frequency_domain_dq(params, omega, amplitude_m, locked):
    """|dQ| from dQ (1/kH + alpha_track - beta_vehicle) = -R."""
    p = params
    alpha = references.moving_receptance(
        omega,
        p["track.bending_stiffness_nm2"],
        p["track.mass_per_length_kg_per_m"],
        p["track.foundation_stiffness_n_per_m2"],
        p["track.foundation_damping_ns_per_m2"],
        p.speed_ms,
    )
    beta = _vehicle_receptance(
        omega,
        p["vehicle.carbody_mass_kg"],
        p["vehicle.wheel_mass_kg"],
        p["vehicle.suspension_stiffness_n_per_m"],
        p["vehicle.suspension_damping_ns_per_m"],
        locked,
    )
    return amplitude_m / abs(1.0 / p["vehicle.contact_stiffness_n_per_m"] + alpha - beta)


@pytest.mark.parametrize("speed_kmh", [60.0, 120.0, 160.0])
@pytest.mark.parametrize("wavelength_m", [1.0, 3.0, 10.0])
def test_locked_suspension_matches_frequency_domain(speed_kmh, wavelength_m):
    """1/kH + moving-frame track receptance - vehicle receptance; 1 m at 60 km/h and 3 m at
    160 km/h sit on the wheel-on-track resonance (about 16 Hz), where the paper's trapezoid
    quadrature is 0.7 % off and the default sqrt-start quadrature 0.03 %."""
    params, grid, out, omega = _harmonic_run(
        {"run.speed_kmh": speed_kmh, "static_friction_kn": 1e9}, wavelength_m
    )
    assert np.all(out[kernel.STICK] == 1.0)
    steady = grid.t_s > 4.0
    got = harmonic_amplitude(grid.t_s[steady], out[kernel.DQ, steady], omega)
    want = _frequency_domain_dq(params, omega, 1e-4, locked=True)
    assert got == pytest.approx(want, rel=5e-3)


@pytest.mark.parametrize("speed_kmh,wavelength_m", [(60.0, 3.0), (120.0, 10.0), (160.0, 1.0)])
def test_viscous_suspension_matches_frequency_domain(speed_kmh, wavelength_m):
    """No friction, a viscous damper so that the car body's transient dies out."""
    params, grid, out, omega = _harmonic_run(
        {
            "run.speed_kmh": speed_kmh,
            "vehicle.friction": False,
            "vehicle.suspension_damping_ns_per_m": 1.5e5,
        },
        wavelength_m,
    )
    steady = grid.t_s > 4.0
    got = harmonic_amplitude(grid.t_s[steady], out[kernel.DQ, steady], omega)
    want = _frequency_domain_dq(params, omega, 1e-4, locked=False)
    assert got == pytest.approx(want, rel=5e-3)


def _dq_at(dt_s, quadrature, t_common):
    params, grid, out, omega = _harmonic_run(
        {
            "run.speed_kmh": 120.0,
            "static_friction_kn": 1e9,
            "run.dt_s": dt_s,
            "run.convolution_quadrature": quadrature,
        },
        3.0,
        duration_s=0.4,
        ramp_s=0.1,
    )
    return np.interp(t_common, grid.t_s, out[kernel.DQ])


@pytest.mark.parametrize("quadrature,order", [("sqrt", 2.0), ("trapezoid", 1.5)])
def test_time_step_convergence_of_a_linear_case(quadrature, order):
    """Halving dt shrinks the error by 2^order: about four with the sqrt-start quadrature;
    the paper's trapezoid keeps an O(dt^1.5) bias of the track compliance from g ~ sqrt(t)
    (docs/theory/green.md, "The sqrt(s) start"), so it converges more slowly."""
    dts = [2e-4, 1e-4, 5e-5, 2.5e-5]
    t = np.arange(0.05, 0.4, 2e-4)
    sols = [_dq_at(dt, quadrature, t) for dt in dts]
    diffs = [np.max(np.abs(a - b)) for a, b in zip(sols[:-1], sols[1:])]
    ratios = np.array(diffs[:-1]) / np.array(diffs[1:])
    assert np.all(np.abs(np.log2(ratios) - order) < 0.3), ratios


def test_stick_slip_effective_acceleration_converges_in_dt():
    """Averaged over seeds, a_eff at the paper's dt lies within 1e-3 of its value at dt/8."""
    rel = []
    for seed in range(3):
        base = {
            "run.speed_kmh": 120.0,
            "run.distance_m": 40.0,
            "irregularity.seed": seed,
            "track.green_tolerance": 1e-7,
            "run.lead_in_m": 0.0,
        }
        a = simulate("paper", {**base, "run.dt_s": 5e-5}, series=False).summary["a_eff_ms2"]
        b = simulate("paper", {**base, "run.dt_s": 5e-5 / 8}, series=False).summary["a_eff_ms2"]
        rel.append((a - b) / b)
    assert abs(np.mean(rel)) < 1e-3, rel


def test_no_friction_spectrum_peaks_at_car_body_resonance():
    """The paper, Figs. 4-5: without damping the car body acceleration peaks at 2.56 Hz."""
    s = simulate("paper", {"vehicle.friction": False, "run.speed_kmh": 60.0}, series=False).summary
    assert s["peak_frequency_hz"] == pytest.approx(2.56, abs=0.05)
    assert s["stick_fraction"] == 0.0


def test_suspension_stays_locked_at_60_kmh():
    """The paper, Fig. 8: with friction at 60 km/h the elastic force stays zero."""
    run = simulate("paper", {"run.speed_kmh": 60.0})
    assert run.summary["stick_fraction"] == 1.0
    assert run.summary["slip_events"] == 0
    assert np.all(run.series["elastic_n"] == 0.0)
    # nothing above the band the profile excites (V / 3 m), unlike at 120 km/h
    assert run.summary["hf_energy_fraction"] < 0.01


def test_stick_and_slip_alternate_at_120_kmh():
    """The paper, Figs. 9-11: at 120 km/h stick and slip alternate, stick over a large share
    of the section (248 m of 500 m for the paper's sample), and the spectrum gains
    stick-slip content above the band the profile excites."""
    run = simulate("paper", {"run.speed_kmh": 120.0})
    s = run.summary
    assert 0.2 < s["stick_fraction"] < 0.8
    assert s["slip_events"] > 20
    assert s["hf_energy_fraction"] > 0.05
    assert s["stick_distance_m"] == pytest.approx(s["stick_fraction"] * 500.0, rel=1e-3)
    lo = simulate("paper", {"run.speed_kmh": 60.0}, series=False).summary
    assert s["hf_energy_fraction"] > 10 * lo["hf_energy_fraction"]


def test_contact_loss_reported_for_harsh_profile(tmp_path):
    """A 1 m wavelength at 120 km/h (33 Hz) of 2 mm amplitude lifts the wheel (1 mm gives a
    dQ amplitude of about 63 kN < Qo here); the paper's case does not."""
    x = np.arange(0.0, 60.0, 0.02)
    path = tmp_path / "harsh.csv"
    np.savetxt(
        path,
        np.column_stack([x, 2e-3 * np.sin(2 * np.pi * x)]),
        delimiter=",",
        header="x_m,r_m",
        comments="",
    )
    s = simulate(
        "paper",
        {
            "run.speed_kmh": 120.0,
            "run.distance_m": 50.0,
            "run.lead_in_m": 0.0,
            "irregularity.profile_path": str(path),
        },
        series=False,
    ).summary
    assert s["contact_loss"] is True
    assert s["contact_loss_steps"] > 0
    assert s["dq_min_n"] < -100e3
    paper = simulate("paper", {"run.speed_kmh": 120.0}, series=False).summary
    assert paper["contact_loss"] is False
    assert paper["contact_loss_steps"] == 0
