"""One stretch of track for every ride measure, and the static load that follows the masses."""

import math

import numpy as np
import pytest
import scipy.fft

import frictionride
from frictionride import comfort
from frictionride.errors import ParameterError

SETTLE_S = math.log(1000.0) * math.sqrt(2.0) / (2.0 * math.pi * 0.4)  # the 0.4 Hz high pass


@pytest.fixture(scope="module")
def stick_slip_run():
    return frictionride.simulate(
        "paper", {"run.speed_kmh": 120.0, "static_friction_kn": 2.6, "run.distance_m": 200.0}
    )


def test_the_auto_lead_in_is_the_wb_filters_settling(stick_slip_run):
    s = stick_slip_run.summary
    step_m = 120.0 / 3.6 * 5e-5
    assert s["section_start_m"] >= 120.0 / 3.6 * SETTLE_S
    assert s["section_start_m"] < 120.0 / 3.6 * SETTLE_S + step_m
    assert s["lead_in_steps"] * step_m == pytest.approx(s["section_start_m"], rel=1e-12)


def test_every_measure_comes_from_the_same_samples(stick_slip_run):
    s = stick_slip_run.summary
    series = stick_slip_run.series
    sec = series.iloc[s["lead_in_steps"] :]
    assert len(sec) == round(200.0 / (120.0 / 3.6 * 5e-5)) + 1
    assert sec["x_m"].iloc[0] == pytest.approx(s["section_start_m"], rel=1e-12)
    ac = sec["ac_ms2"].to_numpy()
    assert s["stick_fraction"] == pytest.approx(sec["stick"].mean(), rel=1e-12)
    assert s["stick_distance_m"] == pytest.approx(200.0 * sec["stick"].mean(), rel=1e-12)
    stuck = sec["stick"].to_numpy()
    assert s["slip_events"] == int(np.sum(stuck[:-1] & ~stuck[1:]))
    assert s["dq_min_n"] == sec["dq_n"].min() and s["dq_max_n"] == sec["dq_n"].max()
    assert s["a_max_ms2"] == np.max(np.abs(ac))
    # a_eff: the trapezoid mean square of the same samples, corrected at the switches only
    trapezoid = np.sqrt((np.sum(ac**2) - 0.5 * (ac[0] ** 2 + ac[-1] ** 2)) / (ac.size - 1))
    assert s["a_eff_ms2"] == pytest.approx(trapezoid, rel=1e-3)
    # Wb: the whole run filtered, the RMS taken from the section's start
    fs = 1.0 / 5e-5
    wb = comfort.a_wb_rms_ms2(series["ac_ms2"].to_numpy(), fs, lead_in_s=s["lead_in_steps"] * 5e-5)
    assert s["a_wb_rms_ms2"] == pytest.approx(wb, rel=1e-12)
    # Sperling: the section's spectrum (resampled alone, the ends differ by the FIR's edges)
    assert s["sperling_wz"] == pytest.approx(comfort.sperling_wz(ac, fs), rel=1e-3)


def test_wb_rms_equals_the_frequency_domain_weighting_of_the_section():
    """Locked suspension, a stationary response: the time-domain filter's RMS over the section
    against |Wb(f)|^2 applied to the section's spectrum (Parseval), within 1 %."""
    run = frictionride.simulate(
        "paper", {"run.speed_kmh": 120.0, "static_friction_kn": 1e9, "run.distance_m": 400.0}
    )
    s = run.summary
    ac = run.series["ac_ms2"].to_numpy()[s["lead_in_steps"] :]
    x = ac - ac.mean()
    spectrum = scipy.fft.rfft(x)
    freq = scipy.fft.rfftfreq(x.size, 5e-5)
    weight = np.abs(comfort.wb_response(freq)) ** 2
    power = 2.0 * np.abs(spectrum) ** 2 / x.size**2
    power[0] /= 2.0
    rms = math.sqrt(np.sum(weight * power))
    assert s["a_wb_rms_ms2"] == pytest.approx(rms, rel=0.01)


def test_a_lead_in_shorter_than_the_settling_gives_no_wb():
    run = frictionride.simulate(
        "paper",
        {"run.speed_kmh": 120.0, "run.distance_m": 300.0, "run.lead_in_m": 10.0},
        series=False,
    )
    assert math.isnan(run.summary["a_wb_rms_ms2"])
    assert math.isfinite(run.summary["sperling_wz"])


# ------------------------------------------------------------------------------------------
# the static load


@pytest.mark.parametrize("mc,mw", [(9350.0, 650.0), (2750.0, 650.0), (2750.0, 1000.0)])
def test_the_static_load_follows_the_masses(mc, mw):
    p = frictionride.resolve("paper", {"vehicle.carbody_mass_kg": mc, "vehicle.wheel_mass_kg": mw})
    assert p.static_load_n == pytest.approx((mc + mw) * 9.81, rel=1e-15)
    given = frictionride.resolve(
        "paper",
        {
            "vehicle.carbody_mass_kg": mc,
            "vehicle.wheel_mass_kg": mw,
            "vehicle.static_load_n": (mc + mw) * 9.81,
        },
    )
    assert given.static_load_n == p.static_load_n


def test_a_static_load_other_than_the_weight_needs_a_preload():
    with pytest.raises(ParameterError) as info:
        frictionride.resolve(
            "paper", {"vehicle.carbody_mass_kg": 2750.0, "vehicle.static_load_n": 100e3}
        )
    assert info.value.key == "vehicle.static_load_n"
    assert "vehicle.preload_n" in str(info.value) and "33354" in str(info.value)
    p = frictionride.resolve("paper", {"vehicle.carbody_mass_kg": 2750.0, "vehicle.preload_n": 5e3})
    assert p.static_load_n == pytest.approx(3400.0 * 9.81 + 5e3, rel=1e-15)


def test_contact_loss_is_judged_against_the_derived_load():
    """A light wagon on a rough track: the loss count is that of Q_static + dQ < 0 with
    Q_static = (Mc + Mw) g, from the run's own dQ."""
    over = {
        "vehicle.carbody_mass_kg": 500.0,
        "vehicle.wheel_mass_kg": 200.0,
        "irregularity.level": "high",
        "run.speed_kmh": 160.0,
        "run.distance_m": 100.0,
        "vehicle.friction": False,
    }
    run = frictionride.simulate("paper", over)
    s = run.summary
    dq = run.series["dq_n"].to_numpy()[s["lead_in_steps"] :]
    assert s["static_load_kn"] == pytest.approx(700.0 * 9.81 / 1e3, rel=1e-12)
    assert s["contact_loss_steps"] == int(np.count_nonzero(700.0 * 9.81 + dq < 0))
    assert s["contact_loss_steps"] > 0
