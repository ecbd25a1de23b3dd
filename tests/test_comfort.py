"""Ride comfort indices: each Wb weighting against its own source, the Wb filter against its
analogue definition, sines against closed forms, a stationary section against the frequency
domain, the evaluated section after a lead-in, Sperling's continuous weighting against his
table, and the direction in which a weighting moves a measure when the energy moves in
frequency."""

import math

import numpy as np
import pytest
import scipy.signal

from frictionride import ParameterError, comfort, simulate

STANDARD_HZ = np.array([0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 31.5, 63.0])
DT_S = 5e-5  # the kernel's step: 1/DT_S is 19999.999999999996 in floating point
EVALUATED_S = 20.0  # a whole number of periods of every standard frequency
WEIGHTINGS = ("en12299", "iso2631")

# ISO 8041-1:2017 Annex B, Table B.1: the design-goal Wb weighting factor and phase (degrees)
# at the one-third-octave centres 10^(n/10) Hz, n = -10 (0.1 Hz) to 26 (398 Hz), four
# significant figures, as transcribed from the standard in jmrplens/phonometry,
# tests/reference_data/vibration.py (ISO8041_1_ANNEX_B_FACTORS["Wb"],
# ISO8041_1_ANNEX_B_PHASES_DEG["Wb"]).
# fmt: off
ISO8041_WB_TABLE_B1 = (  # (n, factor, phase_deg)
    (-10, 0.02494, 160.0), (-9, 0.03941, 154.5), (-8, 0.06198, 147.4), (-7, 0.09645, 138.1),
    (-6, 0.1464, 126.0), (-5, 0.2113, 110.7), (-4, 0.28, 93.14), (-3, 0.3347, 75.73),
    (-2, 0.3666, 60.94), (-1, 0.3808, 49.84), (0, 0.3853, 42.42), (1, 0.3864, 38.51),
    (2, 0.3916, 38.27), (3, 0.4168, 41.76), (4, 0.496, 46.57), (5, 0.6653, 45.79),
    (6, 0.885, 34.64), (7, 1.026, 17.75), (8, 1.054, 1.77), (9, 1.026, -11.94),
    (10, 0.9745, -24.56), (11, 0.9042, -37.1), (12, 0.8144, -49.93), (13, 0.7088, -62.89),
    (14, 0.5973, -75.75), (15, 0.4906, -88.55), (16, 0.395, -101.7), (17, 0.3118, -116.0),
    (18, 0.2389, -132.2), (19, 0.1734, -150.9), (20, 0.1154, -171.3), (21, 0.06929, -191.3),
    (22, 0.03818, -208.5), (23, 0.01999, -222.2), (24, 0.0102, -232.8),
    (25, 0.005154, -240.8), (26, 0.002591, -247.1),
)
# fmt: on


def en12299_definition(f_hz):
    """EN 12299 Wb with the coefficients the railway comfort codes give it (PyRidy
    ``pyridy/processing/comfort.py`` ``ComfortProcessor.Wb``, comfpy ``comfpy/filters.py``
    ``Wb``): f1..f6 = 0.4, 100, 16, 16, 2.5, 4 Hz, Q1 = 1/sqrt 2, Q(a-v) = 0.63, Q5 = Q6 =
    0.8, K = 0.4 multiplying the step written as (1 + s/(Q5 w5) + s^2/w5^2) / (1 + s/(Q6 w6)
    + s^2/w6^2). Evaluated here as one ratio of polynomials in s, independent of comfort."""
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    w1, w2, w3, w4, w5, w6 = (2 * np.pi * f for f in (0.4, 100.0, 16.0, 16.0, 2.5, 4.0))
    q1, q_av, q5, q6, k = 1 / math.sqrt(2), 0.63, 0.8, 0.8, 0.4
    numerator = [[w2**2], [1, 0, 0], [w4**2 / w3, w4**2], [k / w5**2, k / (q5 * w5), k]]
    denominator = [
        [1, w2 / q1, w2**2],
        [1, w1 / q1, w1**2],
        [1, w4 / q_av, w4**2],
        [1 / w6**2, 1 / (q6 * w6), 1],
    ]
    return np.prod([np.polyval(c, s) for c in numerator], axis=0) / np.prod(
        [np.polyval(c, s) for c in denominator], axis=0
    )


def iso2631_definition(f_hz):
    """ISO 8041 / ISO 2631-4 Wb from the parameters of the Larson Davis HVM200 manual, Table
    3.1 "(source: ISO 8041)": f1..f6 = 0.4, 100, 16, 16, 2.5, 4 Hz, Q1 = Q2 = 1/sqrt 2,
    Q4 = 0.55, Q5 = 0.9, Q6 = 0.95, K = 1.024, the step written as (w5^2/w6^2) (1 + s/(Q5 w5)
    + s^2/w5^2) / (1 + s/(Q6 w6) + s^2/w6^2), typed independently of comfort."""
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    w1, w2, w3, w4, w5, w6 = (2 * np.pi * f for f in (0.4, 100.0, 16.0, 16.0, 2.5, 4.0))
    hh = 1 / (1 + math.sqrt(2) * w1 / s + (w1 / s) ** 2)
    hl = 1 / (1 + math.sqrt(2) * s / w2 + (s / w2) ** 2)
    ht = (1 + s / w3) / (1 + s / (0.55 * w4) + (s / w4) ** 2)
    hs = (
        (w5 / w6) ** 2
        * (1 + s / (0.9 * w5) + (s / w5) ** 2)
        / (1 + s / (0.95 * w6) + (s / w6) ** 2)
    )
    return 1.024 * hh * hl * ht * hs


DEFINITION = {"en12299": en12299_definition, "iso2631": iso2631_definition}


def sine_for_wb(f_hz, fs_hz, amplitude=1.3, phase=0.7, offset=0.0):
    """A sine that, resampled, lasts the Wb settling time plus EVALUATED_S."""
    up, down, fs_work = comfort.working_rate(fs_hz)
    n_work = math.ceil(comfort.wb_settling_s() * fs_work) + round(EVALUATED_S * fs_work)
    t = np.arange(math.ceil(n_work * down / up)) / fs_hz
    return offset + amplitude * np.sin(2 * np.pi * f_hz * t + phase)


def band_noise(f_lo, f_hi, duration_s=40.0, fs_hz=1 / DT_S, rms=1.0, seed=0):
    """Gaussian-like noise with a flat spectrum in [f_lo, f_hi] Hz, scaled to ``rms``."""
    n = int(round(duration_s * fs_hz))
    freq = np.fft.rfftfreq(n, 1 / fs_hz)
    band = (freq >= f_lo) & (freq <= f_hi)
    phase = np.random.default_rng(seed).uniform(0, 2 * np.pi, band.sum())
    spectrum = np.zeros(freq.size, complex)
    spectrum[band] = np.exp(1j * phase)
    x = np.fft.irfft(spectrum, n)
    return x * rms / np.sqrt(np.mean(x * x))


def car_body_noise(duration_s, seed, fs_hz=1 / DT_S):
    """A Gaussian random acceleration (1 m/s^2 RMS) with the spectrum of a car body: fourth-
    order roll-offs below 1 Hz and above 20 Hz (independent normal Fourier coefficients)."""
    n = int(round(duration_s * fs_hz))
    freq = np.fft.rfftfreq(n, 1 / fs_hz)
    shape = np.zeros(freq.size)
    f = freq[1:]
    shape[1:] = 1 / np.sqrt((1 + (1.0 / f) ** 8) * (1 + (f / 20.0) ** 8))
    rng = np.random.default_rng(seed)
    x = np.fft.irfft(
        shape * (rng.standard_normal(freq.size) + 1j * rng.standard_normal(freq.size)), n
    )
    return x / np.sqrt(np.mean(x * x))


def frequency_domain_wb_rms(a, dt_s, weighting):
    """Wb RMS of ``a`` by Parseval: its one-sided FFT weighted by |Wb(f)|^2 (analogue)."""
    n = a.size
    spectrum = np.fft.rfft(a)
    freq = np.fft.rfftfreq(n, dt_s)
    one_sided = np.full(freq.size, 2.0)
    one_sided[0] = 1.0
    if n % 2 == 0:
        one_sided[-1] = 1.0
    weight = np.abs(comfort.wb_response(freq, weighting)) ** 2
    return np.sqrt(np.sum(one_sided * weight * np.abs(spectrum) ** 2)) / n


def test_en12299_is_the_set_the_railway_comfort_codes_implement():
    f = np.geomspace(0.1, 400.0, 200)
    np.testing.assert_allclose(comfort.wb_response(f), en12299_definition(f), rtol=1e-12)
    np.testing.assert_allclose(comfort.wb_response(f, "en12299"), en12299_definition(f), rtol=1e-12)
    # the other set is not it: 7.5 % at 4 Hz, 13 % at 16 Hz
    iso = comfort.wb_response(f, "iso2631")
    assert np.max(np.abs(np.abs(iso) / np.abs(en12299_definition(f)) - 1)) > 0.1
    # the upward step: gain K below it, K (f6/f5)^2 above
    assert abs(en12299_definition(1e-2)) < 1e-3 and abs(en12299_definition(8.0)) > 1.0


def test_iso2631_is_the_iso8041_parameter_set():
    f = np.geomspace(0.1, 400.0, 200)
    np.testing.assert_allclose(comfort.wb_response(f, "iso2631"), iso2631_definition(f), rtol=1e-12)
    en = comfort.wb_response(f, "en12299")
    assert np.max(np.abs(np.abs(en) / np.abs(iso2631_definition(f)) - 1)) > 0.1


@pytest.mark.parametrize("weighting", WEIGHTINGS)
def test_only_iso2631_reproduces_the_iso8041_wb_table(weighting):
    """The Wb table of ISO 8041-1:2017, Annex B, Table B.1, as transcribed in
    jmrplens/phonometry, tests/reference_data/vibration.py (ISO8041_WB_TABLE_B1): the
    factors to their print rounding (half a unit in the fourth significant figure, 5e-4
    relative at most) and the phases to theirs (0.05 degrees at the coarsest), at all 37
    one-third-octave centres from 0.1 to 398 Hz. The EN 12299 set misses them by up to 13 %
    and 6 degrees."""
    n, factor, phase_deg = np.array(ISO8041_WB_TABLE_B1).T
    h = comfort.wb_response(10.0 ** (n / 10), weighting)
    magnitude_error = np.abs(np.abs(h) / factor - 1)
    phase_error = np.abs((np.degrees(np.angle(h)) - phase_deg + 180.0) % 360.0 - 180.0)
    matches = bool(np.all(magnitude_error <= 5.01e-4) and np.all(phase_error <= 0.0501))
    assert matches == (weighting == "iso2631"), (magnitude_error.max(), phase_error.max())
    if weighting == "en12299":
        assert magnitude_error.max() > 0.1 and phase_error.max() > 5.0


@pytest.mark.parametrize("weighting, expected", [("iso2631", 0.8126), ("en12299", 0.9207)])
def test_gain_at_100_rad_s(weighting, expected):
    """ISO 2631-4 Wb at its reference frequency 100 rad/s (15.915 Hz) is 0.8126 (ZETLAB,
    "Frequency weighting functions", zetlab.com/en/shop/virtual-devices/frequency-weighting-
    functions, Wb "in compliance with ISO 2631-4"; ISO 8041-1 Table 1). The EN 12299 set
    gives 0.921 there instead."""
    gain = abs(comfort.wb_response(100.0 / (2 * np.pi), weighting))
    assert gain == pytest.approx(expected, abs=5e-5)
    assert (abs(gain - 0.8126) <= 5e-5) == (weighting == "iso2631")


def test_the_two_sets_share_corners_and_step_gains():
    en, iso = comfort.WB_EN12299, comfort.WB_ISO2631
    assert comfort.WB_DEFAULT == "en12299" and dict(comfort.WB_WEIGHTINGS) == {
        "en12299": en,
        "iso2631": iso,
    }
    for p in (en, iso):
        assert (p.f1_hz, p.f2_hz, p.f3_hz, p.f4_hz, p.f5_hz, p.f6_hz) == (
            0.4,
            100.0,
            16.0,
            16.0,
            2.5,
            4.0,
        )
        # the step goes from 0.4 to 1.024 in both; K is the low gain of one, the high of
        # the other
        assert p.step_gain_low == pytest.approx(0.4, rel=1e-12)
        assert p.step_gain_low * (p.f6_hz / p.f5_hz) ** 2 == pytest.approx(1.024, rel=1e-12)
        assert comfort.wb_settling_s(p.name) == pytest.approx(comfort.wb_settling_s())
    assert (en.q4, en.q5, en.q6, en.k) == (0.63, 0.8, 0.8, 0.4)
    assert (iso.q4, iso.q5, iso.q6, iso.k) == (0.55, 0.90, 0.95, 1.024)


def test_an_unknown_weighting_is_a_parameter_error():
    a = band_noise(1.0, 10.0, duration_s=8.0)
    calls = [
        lambda w: comfort.wb_parameters(w),
        lambda w: comfort.wb_sections(w),
        lambda w: comfort.wb_response(2.0, w),
        lambda w: comfort.wb_sos(1000.0, w),
        lambda w: comfort.wb_settling_s(w),
        lambda w: comfort.wb_weighted(a, 1 / DT_S, w),
        lambda w: comfort.a_wb_rms_ms2(a, 1 / DT_S, w),
        lambda w: comfort.a_wb_rms_ms2(a, 1 / DT_S, w, lead_in_s=4.0),
        lambda w: comfort.indices(a, DT_S, wb_weighting=w),
        lambda w: comfort.indices(a[:10], DT_S, wb_weighting=w),
    ]  # even if NaN anyway
    for call in calls:
        for bad in ("iso2631-1", "EN12299", None, ["en12299"]):
            with pytest.raises(ParameterError) as err:
                call(bad)
            assert err.value.key == "comfort.wb_weighting" and err.value.value == bad
            assert str(err.value).endswith(": must be one of en12299, iso2631")


@pytest.mark.parametrize("weighting", WEIGHTINGS)
@pytest.mark.parametrize("fs_hz", [1000.0, 1 / DT_S, 1500.0, 1999.0])
def test_wb_filter_magnitude_matches_the_definition(fs_hz, weighting):
    _, _, fs_work = comfort.working_rate(fs_hz)
    assert 1000.0 - 1e-6 <= fs_work < 2000.0
    _, h = scipy.signal.sosfreqz(comfort.wb_sos(fs_work, weighting), worN=STANDARD_HZ, fs=fs_work)
    ratio = np.abs(h) / np.abs(DEFINITION[weighting](STANDARD_HZ))
    np.testing.assert_allclose(ratio, 1.0, atol=0.0075)  # 0.72 % at 63 Hz and 1000 Hz
    np.testing.assert_allclose(ratio[STANDARD_HZ <= 16], 1.0, atol=1e-4)


@pytest.mark.parametrize("weighting", WEIGHTINGS)
@pytest.mark.parametrize("fs_hz", [1 / DT_S, 250.0])
def test_sine_gives_gain_times_amplitude_over_root_two(fs_hz, weighting):
    _, _, fs_work = comfort.working_rate(fs_hz)
    _, digital = scipy.signal.sosfreqz(
        comfort.wb_sos(fs_work, weighting), worN=STANDARD_HZ, fs=fs_work
    )
    for f, h in zip(STANDARD_HZ, np.abs(digital)):
        # an offset and a phase: the filter starts settled on the first sample, and the
        # transient of the onset is discarded
        a_wb = comfort.a_wb_rms_ms2(sine_for_wb(f, fs_hz, offset=0.4), fs_hz, weighting)
        expected = abs(DEFINITION[weighting](f)) * 1.3 / math.sqrt(2)
        assert a_wb == pytest.approx(expected, rel=0.01), f
        # the rest is the resampling's passband ripple (0.1 %) and the settling tail
        assert a_wb == pytest.approx(h * 1.3 / math.sqrt(2), rel=2e-3), f


def test_onset_transient_is_discarded():
    """At 0.5 Hz (the slowest mode) the phase of the onset leaves the result alone."""
    values = [
        comfort.a_wb_rms_ms2(sine_for_wb(0.5, 1 / DT_S, phase=p), 1 / DT_S)
        for p in np.linspace(0, np.pi, 5)
    ]
    np.testing.assert_allclose(values, values[0], rtol=2e-4)
    sigma = 2 * np.pi * 0.4 / math.sqrt(2)  # the 0.4 Hz Butterworth high pass
    assert comfort.wb_settling_s() == pytest.approx(math.log(1e3) / sigma)


@pytest.mark.parametrize("weighting", WEIGHTINGS)
def test_wb_over_the_section_equals_its_frequency_domain_weighting(weighting):
    """A stationary Gaussian car body acceleration at 20 kHz, a 5 s lead-in (longer than the
    3.89 s settling) and a 30 s section: the time-domain filter's RMS over the section is the
    |Wb(f)|^2-weighted spectrum of the section (Parseval) to 1 % (0.05 % seen); the other
    weighting's spectrum is 2 % off or more."""
    lead_s, section_s = 5.0, 30.0
    a = car_body_noise(lead_s + section_s, seed=3)
    n_lead = round(lead_s / DT_S)
    time_domain = comfort.indices(a, DT_S, evaluate_from=n_lead, wb_weighting=weighting)[
        "a_wb_rms_ms2"
    ]
    section = a[n_lead:]
    assert section.size * DT_S == pytest.approx(section_s)
    assert time_domain == pytest.approx(frequency_domain_wb_rms(section, DT_S, weighting), rel=0.01)
    assert comfort.a_wb_rms_ms2(a, 1 / DT_S, weighting, lead_in_s=lead_s) == time_domain
    other = WEIGHTINGS[1 - WEIGHTINGS.index(weighting)]
    assert abs(time_domain / frequency_domain_wb_rms(section, DT_S, other) - 1) > 0.02


def test_the_section_after_a_lead_in_is_evaluated_whole():
    """A 5 Hz sine: amplitude 3 over the 5 s lead-in, 2 over the section's first 4 s (the
    stretch the standalone form discards), 1 over its last 16 s. The Wb mean square is the
    section's, |H|^2/2 (4 * 2^2 + 16 * 1^2) / 20, nothing of the lead-in in it and nothing of
    the section left out (to 1 %: the two switches ring for a few hundredths of a second, 0.5 %
    in the RMS; leaving the first 3.89 s out gives 20 % less, taking the lead-in in 39 %
    more)."""
    f_hz, fs = 5.0, 1 / DT_S
    t = np.arange(round(25.0 / DT_S)) * DT_S
    amplitude = np.where(t < 5.0, 3.0, np.where(t < 9.0, 2.0, 1.0))  # whole periods
    a = amplitude * np.sin(2 * np.pi * f_hz * t)
    n_lead = round(5.0 / DT_S)
    _, h = scipy.signal.sosfreqz(comfort.wb_sos(1000.0), worN=[f_hz], fs=1000.0)
    expected = abs(h[0]) * math.sqrt((4 * 2.0**2 + 16 * 1.0**2) / 20 / 2)
    out = comfort.indices(a, DT_S, evaluate_from=n_lead)
    assert out["a_wb_rms_ms2"] == pytest.approx(expected, rel=0.01)
    assert comfort.a_wb_rms_ms2(a, fs, lead_in_s=5.0) == out["a_wb_rms_ms2"]
    # Sperling over the section only: the spectrum's power is the section's mean square
    section_ms = np.mean(a[n_lead:] ** 2)
    assert out["sperling_wz"] == pytest.approx(
        comfort.SPERLING_FACTOR * (comfort.sperling_weighting(f_hz) ** 2 * section_ms) ** 0.15,
        rel=2e-3,
    )
    # what the standalone form makes of the section alone: its first 3.89 s discarded
    standalone = comfort.indices(a[n_lead:], DT_S)["a_wb_rms_ms2"]
    assert standalone == comfort.a_wb_rms_ms2(a[n_lead:], fs)
    assert standalone < 0.85 * expected


def test_the_section_starts_at_the_nearest_working_rate_sample():
    """20 kHz to 1 kHz: lead-in sample 100 013 is at working-rate sample 5000.65, so the
    section starts at 5001 (not 5000); Wb and Wz are taken over exactly x[5001:]."""
    fs = 1 / DT_S
    a = band_noise(0.5, 30.0, duration_s=14.0, seed=4)
    n_lead = 100_013
    x, fs_work = comfort.resampled(a, fs)
    weighted, fs_work_wb = comfort.wb_weighted(a, fs)
    assert fs_work_wb == fs_work and weighted.size == x.size
    expected_wb = float(np.sqrt(np.mean(weighted[5001:] ** 2)))
    out = comfort.indices(a, DT_S, evaluate_from=n_lead)
    assert out["a_wb_rms_ms2"] == expected_wb
    assert out["sperling_wz"] == comfort.sperling_wz(x[5001:], fs_work)
    assert comfort.indices(a, DT_S, evaluate_from=n_lead, resampled_signal=(x, fs_work)) == out
    assert comfort.a_wb_rms_ms2(a, fs, lead_in_s=5.0006) == pytest.approx(expected_wb, rel=1e-15)
    # the full-rate section's own Wz differs only by the resampling at its edges
    assert out["sperling_wz"] == pytest.approx(comfort.sperling_wz(a[n_lead:], fs), rel=1e-3)


def test_a_short_lead_in_or_section_gives_nan():
    fs = 1 / DT_S
    a = band_noise(0.5, 30.0, duration_s=12.0, seed=5)
    settle_steps = math.ceil(comfort.wb_settling_s() / DT_S)
    for weighting in WEIGHTINGS:
        # a lead-in shorter than the settling time: the filter has not settled
        for n_lead in (0, settle_steps - 1):
            out = comfort.indices(a, DT_S, evaluate_from=n_lead, wb_weighting=weighting)
            assert math.isnan(out["a_wb_rms_ms2"]) and np.isfinite(out["sperling_wz"])
        out = comfort.indices(a, DT_S, evaluate_from=settle_steps, wb_weighting=weighting)
        assert np.isfinite(out["a_wb_rms_ms2"]) and np.isfinite(out["sperling_wz"])
    # sections of 3 s (Wb only) and 1.9 s (neither) after a settled lead-in
    n_lead = a.size - round(3.0 / DT_S)
    out = comfort.indices(a, DT_S, evaluate_from=n_lead)
    assert np.isfinite(out["a_wb_rms_ms2"]) and math.isnan(out["sperling_wz"])
    out = comfort.indices(a, DT_S, evaluate_from=a.size - round(1.9 / DT_S))
    assert all(math.isnan(v) for v in out.values())
    assert all(math.isnan(v) for v in comfort.indices(a, DT_S, evaluate_from=a.size).values())
    # an index that is not one is an error, not NaN
    for bad in (-1, a.size + 1, 5.0, "100", True):
        with pytest.raises(ParameterError, match="evaluate_from"):
            comfort.indices(a, DT_S, evaluate_from=bad)
    # the standalone form: a lead-in shorter than the settling time is refused
    with pytest.raises(ParameterError, match=r"lead_in_s = 3\.0: at least .* 3\.89 s"):
        comfort.a_wb_rms_ms2(a, fs, lead_in_s=3.0)
    with pytest.raises(ParameterError, match="lead_in_s"):
        comfort.a_wb_rms_ms2(a, fs, lead_in_s=math.nan)
    with pytest.raises(ParameterError, match=r"a_ms2.*lead-in 10.5 s plus 2 s"):
        comfort.a_wb_rms_ms2(a, fs, lead_in_s=10.5)


def test_sperling_sine_closed_form():
    t = np.arange(round(20.0 / DT_S)) * DT_S
    for f in (0.7, 1.0, 2.0, 5.0, 10.0, 30.0):
        amplitude_ms2 = 0.5
        wz = comfort.sperling_wz(amplitude_ms2 * np.sin(2 * np.pi * f * t + 0.3), 1 / DT_S)
        b_cms2 = 100 * amplitude_ms2
        assert wz == pytest.approx((b_cms2 * comfort.sperling_weighting(f)) ** 0.3, rel=5e-4), f
        if f in (1.0, 2.0, 5.0):  # the classical single-frequency value with the table F(f)
            classical = 0.896 * (b_cms2**3 * comfort.sperling_table(f) / f) ** 0.1
            assert wz == pytest.approx(classical, rel=0.01), f
    # the factor: (2 * 100^2)^0.15, amplitude from one-sided power, and cm/s^2
    assert comfort.SPERLING_FACTOR == pytest.approx(4.42, abs=5e-3)


def test_sperling_weighting_against_the_table():
    """The sine scaling (b B)^0.3 = 0.896 (b^3 F/f)^0.1 asks for B^3 = 0.896^10 F/f, i.e.
    B^2 = (0.896^10 F/f)^(2/3): B^2 follows F/f to the power 2/3, not F/f itself."""
    for f, tol in ((1.0, 0.03), (5.0, 0.01)):
        table = (0.896**10 * comfort.sperling_table(f) / f) ** (1 / 3)
        assert comfort.sperling_weighting(f) == pytest.approx(table, rel=tol), f
        assert comfort.sperling_weighting(f) ** 2 == pytest.approx(table**2, rel=2 * tol), f
    assert comfort.sperling_table(2.0) == pytest.approx(0.325 * 4)
    assert comfort.sperling_table(10.0) == pytest.approx(4.0)
    assert comfort.sperling_table(25.0) == 1.0


def test_energy_moved_in_frequency_moves_the_weighted_measures():
    fs = 1 / DT_S
    cases = {"0.5 Hz": (0.51, 0.6), "1-2 Hz": (1.0, 2.0), "4-8 Hz": (4.0, 8.0)}
    ratio, wz = {}, {}
    for name, (lo, hi) in cases.items():
        a = band_noise(lo, hi)
        evaluated = a[math.ceil(comfort.wb_settling_s() * fs) :]  # plain RMS over the same stretch
        ratio[name] = comfort.a_wb_rms_ms2(a, fs) / np.sqrt(np.mean(evaluated**2))
        wz[name] = comfort.sperling_wz(a, fs)
        # what the flat band and the analogue weighting say
        f = np.linspace(lo, hi, 2001)
        assert ratio[name] == pytest.approx(
            np.sqrt(np.mean(abs(en12299_definition(f)) ** 2)), rel=0.01
        )
        in_band = (f >= 0.5) & (f <= 40.0)
        assert wz[name] == pytest.approx(
            comfort.SPERLING_FACTOR * np.mean(in_band * comfort.sperling_weighting(f) ** 2) ** 0.15,
            rel=0.01,
        )
    # at one RMS: Wb lifts 4-8 Hz against 1-2 Hz and lowers 0.5 Hz; Sperling likewise
    assert ratio["4-8 Hz"] > ratio["1-2 Hz"] > ratio["0.5 Hz"]
    assert wz["4-8 Hz"] > wz["1-2 Hz"] > wz["0.5 Hz"]


def test_paper_case_at_120_kmh_reports_both_in_the_direction_of_its_spectrum():
    run = simulate("paper", {"run.speed_kmh": 120.0, "static_friction_kn": 2.6})
    s = run.summary
    a_eff, a_wb, wz = s["a_eff_ms2"], s["a_wb_rms_ms2"], s["sperling_wz"]
    assert np.isfinite(a_wb) and np.isfinite(wz) and a_wb > 0 and wz > 0
    ac = run.series["ac_ms2"].to_numpy()[s.get("lead_in_steps", 0) :]  # the section
    power = np.abs(np.fft.rfft(ac - ac.mean())) ** 2
    freq = np.fft.rfftfreq(ac.size, DT_S)
    predicted = a_eff * np.sqrt(
        np.sum(abs(en12299_definition(freq[1:])) ** 2 * power[1:]) / np.sum(power[1:])
    )
    assert np.sign(a_wb - a_eff) == np.sign(predicted - a_eff)
    # the filter settled on the lead-in, the RMS over the section: 0.2 % from its spectrum
    assert a_wb == pytest.approx(predicted, rel=0.01)
    # Sperling from the raw 20 kHz spectrum, and against its unweighted form
    band = (freq >= 0.5) & (freq <= 40.0)
    density = 2 * power * DT_S / ac.size
    df = freq[1]
    weighted = np.sum(comfort.sperling_weighting(freq[band]) ** 2 * density[band]) * df
    plain = np.sum(density[band]) * df
    assert wz == pytest.approx(comfort.SPERLING_FACTOR * weighted**0.15, rel=2e-3)
    assert np.sign(wz - comfort.SPERLING_FACTOR * plain**0.15) == np.sign(weighted - plain)


def test_bad_input_is_a_clear_error():
    fs = 1 / DT_S
    with pytest.raises(ParameterError, match="fs_hz") as err:
        comfort.a_wb_rms_ms2(np.zeros(10_000), 249.0)
    assert isinstance(err.value, ValueError) and "250 Hz" in str(err.value)
    with pytest.raises(ParameterError, match="fs_hz"):
        comfort.sperling_wz(np.zeros(10_000), 100.0)
    short = np.sin(np.arange(round(5.0 / DT_S)) * DT_S * 2 * np.pi)  # 5 s < 3.89 + 2 s
    with pytest.raises(ParameterError, match="a_ms2.*settling time 3.89 s"):
        comfort.a_wb_rms_ms2(short, fs)
    with pytest.raises(ParameterError, match="a_ms2.*settling"):
        comfort.wb_weighted(short, fs)
    with pytest.raises(ParameterError, match="a_ms2.*at least 4 s"):
        comfort.sperling_wz(short[: round(3.0 / DT_S)], fs)
    assert np.isfinite(comfort.sperling_wz(short, fs))
    with pytest.raises(ParameterError, match="a_ms2"):
        comfort.a_wb_rms_ms2(np.full(200_000, np.nan), fs)
    with pytest.raises(ParameterError, match="a_ms2"):
        comfort.a_wb_rms_ms2(np.zeros((2, 200_000)), fs)
    # the summary of a short section: NaN where an index is undefined
    assert all(math.isnan(v) for v in comfort.indices(short[:1000], DT_S).values())
    out = comfort.indices(short, DT_S)
    assert math.isnan(out["a_wb_rms_ms2"]) and np.isfinite(out["sperling_wz"])


def test_indices_share_one_resampling():
    """The form without a lead-in (the whole signal evaluated, Wb after its settling time),
    as the run summary called it before the lead-in: the same as the standalone functions,
    with the resampled signal handed over or not."""
    a = band_noise(0.5, 20.0, duration_s=12.0)
    out = comfort.indices(a, DT_S)
    assert out["a_wb_rms_ms2"] == comfort.a_wb_rms_ms2(a, 1 / DT_S)
    assert out["sperling_wz"] == comfort.sperling_wz(a, 1 / DT_S)
    x, fs_work = comfort.resampled(a, 1 / DT_S)
    assert fs_work == pytest.approx(1000.0) and x.size == round(a.size / 20)
    assert comfort.indices(a, DT_S, resampled_signal=(x, fs_work)) == out
    iso = comfort.indices(a, DT_S, wb_weighting="iso2631", resampled_signal=(x, fs_work))
    assert iso["a_wb_rms_ms2"] == comfort.a_wb_rms_ms2(a, 1 / DT_S, "iso2631")
    assert iso["a_wb_rms_ms2"] != out["a_wb_rms_ms2"] and iso["sperling_wz"] == out["sperling_wz"]
