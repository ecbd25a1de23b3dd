"""Tests of frictionride.irregularity: ORE B176 spectrum, synthesis, measured profiles.

References are independent of the module: scipy.integrate.quad for band integrals,
Gauss-Legendre per bin and a direct sum of cosines for the synthesis, scipy.signal.welch and
numpy's FFT for spectra, analytic functions for measured profiles.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy import integrate, signal

from frictionride.errors import ParameterError, ProfileError
from frictionride.irregularity import (
    LEVEL_AMPLITUDES_M_RAD,
    OMEGA_C_RAD_PER_M,
    OMEGA_R_RAD_PER_M,
    Profile,
    band_variance_m2,
    level_amplitude_m_rad,
    ore_b176_psd,
    rescaled_to_rms,
    synthesize,
)
from frictionride.profile_file import read_profile

A_LOW = 4.032e-7
A_HIGH = 1.080e-6
W_MIN, W_MAX = 3.0, 120.0  # m, the paper's band
OMEGA_1, OMEGA_2 = 2 * np.pi / W_MAX, 2 * np.pi / W_MIN
PERIOD_M = 8192.0  # documented synthesis period
STEP_M = 0.1  # documented synthesis step for wavelength_min >= 3 m


# ------------------------------------------------------------------------------ spectrum


def test_constants_are_the_vertical_ore_b176_values():
    assert OMEGA_C_RAD_PER_M == 0.8246
    assert OMEGA_R_RAD_PER_M == 0.0206
    assert LEVEL_AMPLITUDES_M_RAD == {"low": 4.032e-7, "high": 1.080e-6}
    # the lateral amplitudes must not have slipped in
    assert not {2.119e-7, 6.125e-7} & set(LEVEL_AMPLITUDES_M_RAD.values())
    assert level_amplitude_m_rad("low") == A_LOW
    assert level_amplitude_m_rad("high") == A_HIGH


@pytest.mark.parametrize("level", ["medium", "LOW", None, 1])
def test_unknown_level_is_refused(level):
    with pytest.raises(ParameterError) as err:
        level_amplitude_m_rad(level)
    assert err.value.key == "irregularity.level"


def test_psd_formula_at_known_points():
    a = A_HIGH
    wc, wr = 0.8246, 0.0206
    assert_allclose(ore_b176_psd(0.0, a), a / wr**2, rtol=1e-14)
    w = np.array([0.01, 0.3, 2.0, 50.0])
    expected = a * wc**2 / ((w**2 + wr**2) * (w**2 + wc**2))
    assert_allclose(ore_b176_psd(w, a), expected, rtol=1e-14)
    assert_allclose(ore_b176_psd(w, 2 * a), 2 * expected, rtol=1e-14)


@pytest.mark.parametrize(
    "amplitude, w1, w2",
    [
        (A_LOW, OMEGA_1, OMEGA_2),
        (A_HIGH, OMEGA_1, OMEGA_2),
        (A_LOW, 0.0, 0.05),
        (A_LOW, 0.7, 0.9),
        (A_LOW, 1.0, 1.0 + 1e-6),  # a narrow bin: the closed form must not cancel
        (A_LOW, 0.0, np.inf),
        (A_HIGH, 0.5, np.inf),
    ],
)
def test_band_variance_matches_quad(amplitude, w1, w2):
    reference, abserr = integrate.quad(
        ore_b176_psd, w1, w2, args=(amplitude,), epsabs=0, epsrel=1e-12, limit=200
    )
    assert abserr < 1e-10 * reference
    assert_allclose(band_variance_m2(amplitude, w1, w2), reference, rtol=1e-10)


def test_band_variance_is_additive_and_vectorised():
    edges = np.linspace(OMEGA_1, OMEGA_2, 1001)
    pieces = band_variance_m2(A_LOW, edges[:-1], edges[1:])
    assert pieces.shape == (1000,) and np.all(pieces > 0)
    assert_allclose(pieces.sum(), band_variance_m2(A_LOW, OMEGA_1, OMEGA_2), rtol=1e-12)
    assert band_variance_m2(A_LOW, 0.3, 0.3) == 0.0


# ----------------------------------------------------------------------------- synthesis


def _direct_sum(amplitude, w_min, w_max, seed, x, period=PERIOD_M):
    """r and dr/dx from the documented line convention, one cosine at a time.

    Bin variances by 8-point Gauss-Legendre of the PSD (not the module's closed form).
    """
    d_omega = 2 * np.pi / period
    o1, o2 = 2 * np.pi / w_max, 2 * np.pi / w_min
    k = np.arange(max(1, math.floor(o1 / d_omega + 0.5)), math.ceil(o2 / d_omega - 0.5) + 1)
    lo = np.maximum((k - 0.5) * d_omega, o1)
    hi = np.maximum(np.minimum((k + 0.5) * d_omega, o2), lo)
    nodes, weights = np.polynomial.legendre.leggauss(8)
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    s = ore_b176_psd(mid[:, None] + half[:, None] * nodes, amplitude)
    variance = half * (s * weights).sum(axis=1)
    a = np.sqrt(2 * variance)
    phase = 2 * np.pi * np.random.default_rng(seed).random(k[-1])[k - 1]
    arg = np.outer(x, k * d_omega) + phase
    return np.cos(arg) @ a, -np.sin(arg) @ (a * k * d_omega)


@pytest.mark.parametrize(
    "amplitude, w_min, w_max, seed",
    [(A_LOW, 3.0, 120.0, 7), (A_HIGH, 1.0, 50.0, 123)],  # 1 m: the step is refined to 1/40 m
)
def test_synthesis_equals_direct_sum_of_cosines(amplitude, w_min, w_max, seed):
    x = np.random.default_rng(1).uniform(0.0, 300.0, 1500)
    prof = synthesize(amplitude, w_min, w_max, seed, 300.0)
    r_ref, slope_ref = _direct_sum(amplitude, w_min, w_max, seed, x)
    # docstring: max error ~4e-7 of the RMS of r and ~5e-5 of the RMS of dr/dx
    assert np.max(np.abs(prof(x) - r_ref)) < 1e-6 * np.std(r_ref)
    assert np.max(np.abs(prof.slope(x) - slope_ref)) < 2e-4 * np.std(slope_ref)


def test_one_period_has_exactly_the_band_lines():
    """Sampled at its knots over one full period, the profile's DFT is the line spectrum:
    each in-band line carries its bin's band variance, nothing is outside the band."""
    n = round(PERIOD_M / STEP_M)
    x = np.arange(n) * STEP_M
    r = synthesize(A_LOW, W_MIN, W_MAX, 5, PERIOD_M)(x)
    line_variance = 2 * np.abs(np.fft.rfft(r) / n) ** 2  # a_k^2 / 2
    d_omega = 2 * np.pi / PERIOD_M
    k = np.arange(line_variance.size)
    lo = np.clip((k - 0.5) * d_omega, OMEGA_1, OMEGA_2)
    hi = np.clip((k + 0.5) * d_omega, OMEGA_1, OMEGA_2)
    expected = np.array(
        [
            integrate.quad(ore_b176_psd, a, b, args=(A_LOW,))[0] if b > a else 0.0
            for a, b in zip(lo, hi)
        ]
    )
    expected[0] = 0.0  # no mean
    inside = expected > 0
    assert inside.sum() > 2000
    assert_allclose(line_variance[inside], expected[inside], rtol=1e-8)
    assert line_variance[~inside].sum() < 1e-20 * line_variance.sum()


def test_mean_square_over_seeds_matches_band_variance():
    """E[(1/L) Int r^2] equals the band variance for every window (uniform phases).

    A 500 m sample mean square scatters by ~26 % from seed to seed (the 120 m waves fit only
    four times), so 200 seeds give a standard error of ~1.9 %: too coarse for a 2 % test.
    Each seed therefore contributes 16 disjoint 500 m windows of one 8192 m profile; the
    windows of one seed are not independent, so the standard error is taken over seeds.
    """
    variance = band_variance_m2(A_LOW, OMEGA_1, OMEGA_2)
    per_seed = []
    first_window = []
    for seed in range(200):
        prof = synthesize(A_LOW, W_MIN, W_MAX, seed, PERIOD_M)
        ms = [prof.rms_m(500.0 * i, 500.0 * (i + 1)) ** 2 / variance for i in range(16)]
        per_seed.append(np.mean(ms))
        first_window.append(ms[0])
    per_seed, first_window = np.array(per_seed), np.array(first_window)

    standard_error = per_seed.std(ddof=1) / np.sqrt(per_seed.size)
    assert standard_error < 0.005  # so that 2 % is at least a 4-sigma test
    assert abs(per_seed.mean() - 1) < 0.02

    # one window per seed: unbiased too, within 4 standard errors
    se_single = first_window.std(ddof=1) / np.sqrt(first_window.size)
    assert 0.1 < first_window.std() < 0.5  # it does scatter (docs/theory/irregularity.md)
    assert abs(first_window.mean() - 1) < 4 * se_single


def test_welch_spectrum_follows_psd_in_band_and_vanishes_outside():
    """Averaged Welch estimate (Hann, 16384-sample segments, 50 % overlap, 9 segments per
    8192 m profile, 12 seeds) integrated over eight log-spaced groups of bins inside the band.

    Tolerance: 4 sigma with sigma = 1/sqrt(bins * segments * seeds), the chi-square scatter of
    a Gaussian process (random phases with fixed amplitudes scatter less).
    """
    fs = 1 / STEP_M
    n = round(PERIOD_M / STEP_M)
    x = np.arange(n) * STEP_M
    nperseg, n_seeds = 16384, 12
    n_segments = (n - nperseg) // (nperseg // 2) + 1
    estimates = []
    for seed in range(100, 100 + n_seeds):
        r = synthesize(A_LOW, W_MIN, W_MAX, seed, PERIOD_M)(x)
        f, p = signal.welch(
            r, fs=fs, window="hann", nperseg=nperseg, noverlap=nperseg // 2, detrend=False
        )
        estimates.append(p)  # m^2/(cycle/m)
    p = np.mean(estimates, axis=0)
    df = f[1] - f[0]
    omega = 2 * np.pi * f

    edges = np.geomspace(OMEGA_1 * 1.2, OMEGA_2 / 1.05, 9)
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = np.flatnonzero((omega >= lo) & (omega < hi))
        measured = p[sel].sum() * df
        expected = integrate.quad(
            ore_b176_psd,
            2 * np.pi * (f[sel[0]] - df / 2),
            2 * np.pi * (f[sel[-1]] + df / 2),
            args=(A_LOW,),
        )[0]
        tolerance = 4 / np.sqrt(sel.size * n_segments * n_seeds)
        assert abs(measured / expected - 1) < tolerance, (lo, hi, measured / expected)

    total = p.sum() * df
    assert_allclose(total, band_variance_m2(A_LOW, OMEGA_1, OMEGA_2), rtol=0.01)
    # what is left outside is the Hann window's leakage from the band edges
    assert p[omega < OMEGA_1 / 1.5].sum() * df < 1e-5 * total
    assert p[omega > OMEGA_2 * 1.3].sum() * df < 1e-10 * total


def test_same_seed_same_profile_whatever_the_length_or_speed():
    x = np.concatenate((np.linspace(0.0, 200.0, 4001), [0.0, 0.1, 199.9, 200.0]))
    short = synthesize(A_LOW, W_MIN, W_MAX, 42, 200.0)
    for length in (500.0, 500.0 + 2 * (120 / 3.6) / 20000, 1234.5, PERIOD_M):
        longer = synthesize(A_LOW, W_MIN, W_MAX, 42, length)
        assert_array_equal(longer(x), short(x))
        assert_array_equal(longer.slope(x), short.slope(x))
    # at any speed the oscillator reads r at x = V*t: two speeds read one function of x
    dt = 1 / 20000
    for speed_ms in (60 / 3.6, 120 / 3.6):
        xs = speed_ms * dt * np.arange(int(200 / (speed_ms * dt)))
        assert_array_equal(synthesize(A_LOW, W_MIN, W_MAX, 42, 200.0)(xs), short(xs))
    other = synthesize(A_LOW, W_MIN, W_MAX, 43, 200.0)
    assert np.max(np.abs(other(x) - short(x))) > 0.5 * short.rms_m(0, 200)


def test_long_runs_get_a_longer_period():
    # documented: above 8192 m the period is the next power of two, the draw differs
    long_run = synthesize(A_LOW, W_MIN, W_MAX, 3, 9000.0)
    assert long_run.x_max_m == 9000.0
    x = np.linspace(0, 200, 501)
    assert not np.allclose(long_run(x), synthesize(A_LOW, W_MIN, W_MAX, 3, 200.0)(x))
    ratio = long_run.rms_m(0, 9000) ** 2 / band_variance_m2(A_LOW, OMEGA_1, OMEGA_2)
    assert 0.85 < ratio < 1.15


def test_physics_md_rms_of_a_500_m_low_level_sample():
    """A 500 m low-level 3-120 m sample has an RMS scattering around 2.6 mm (docs/theory/irregularity.md,
    "Irregularity").

    The ensemble RMS is sqrt(band variance) = 2.568 mm; a 500 m sample sees the 120 m waves
    only ~4 times, so its RMS scatters by ~13 % and its mean sits slightly below 2.568 mm
    (the mean of a square root). The paper's single sample, 2.19 mm, is well inside that
    scatter.
    """
    assert_allclose(math.sqrt(band_variance_m2(A_LOW, OMEGA_1, OMEGA_2)), 2.568e-3, rtol=1e-3)
    rms_mm = np.array(
        [synthesize(A_LOW, W_MIN, W_MAX, s, 500.0).rms_m(0, 500) * 1e3 for s in range(200)]
    )
    assert 2.3 < rms_mm.mean() < 2.9
    assert 0.05 < rms_mm.std() / rms_mm.mean() < 0.25
    assert np.quantile(rms_mm, 0.025) < 2.19 < np.quantile(rms_mm, 0.975)


@pytest.mark.parametrize(
    "args, key",
    [
        ((0.0, 3, 120, 0, 500), "irregularity.amplitude_m_rad"),
        ((-1e-7, 3, 120, 0, 500), "irregularity.amplitude_m_rad"),
        ((math.nan, 3, 120, 0, 500), "irregularity.amplitude_m_rad"),
        ((math.inf, 3, 120, 0, 500), "irregularity.amplitude_m_rad"),
        ((A_LOW, 0.0, 120, 0, 500), "irregularity.wavelength_min_m"),
        ((A_LOW, -3, 120, 0, 500), "irregularity.wavelength_min_m"),
        ((A_LOW, math.nan, 120, 0, 500), "irregularity.wavelength_min_m"),
        ((A_LOW, 1e-4, 120, 0, 500), "irregularity.wavelength_min_m"),  # grid too large
        # the band's order is one rule of the parameters module, which names the shorter end
        ((A_LOW, 3, 3, 0, 500), "irregularity.wavelength_min_m"),
        ((A_LOW, 3, 2, 0, 500), "irregularity.wavelength_min_m"),
        ((A_LOW, 3, math.inf, 0, 500), "irregularity.wavelength_max_m"),
        ((A_LOW, 3, 10000.0, 0, 500), "irregularity.wavelength_max_m"),  # beyond the period
        ((A_LOW, 3, 120, -1, 500), "irregularity.seed"),
        ((A_LOW, 3, 120, 1.5, 500), "irregularity.seed"),
        ((A_LOW, 3, 120, 2**63, 500), "irregularity.seed"),
        ((A_LOW, 3, 120, True, 500), "irregularity.seed"),
        ((A_LOW, 3, 120, "three", 500), "irregularity.seed"),
        ((A_LOW, 3, 120, 0, 0.0), "length_m"),
        ((A_LOW, 3, 120, 0, -5.0), "length_m"),
        ((A_LOW, 3, 120, 0, math.inf), "length_m"),
    ],
)
def test_bad_synthesis_inputs_name_the_key(args, key):
    with pytest.raises(ParameterError) as err:
        synthesize(*args)
    assert err.value.key == key
    assert key in str(err.value)


def test_numpy_integer_seed_is_accepted():
    x = np.linspace(0, 100, 11)
    assert_array_equal(
        synthesize(A_LOW, 3, 120, np.int64(9), 100)(x), synthesize(A_LOW, 3, 120, 9, 100)(x)
    )


# ------------------------------------------------------------------------------- Profile


def test_profile_is_immutable_and_checks_its_range():
    prof = synthesize(A_LOW, W_MIN, W_MAX, 1, 500.0)
    assert (prof.x_min_m, prof.x_max_m) == (0.0, 500.0)
    assert prof.source.startswith("ore_b176 seed=1")
    with pytest.raises(AttributeError):
        prof.x_max_m = 1000.0
    with pytest.raises(AttributeError):
        prof.anything = 1
    assert isinstance(prof(10.0), float) and isinstance(prof.slope(10.0), float)
    assert prof(np.zeros((2, 3))).shape == (2, 3)
    prof(500.0 * (1 + 1e-12))  # rounding overshoot at the last step is tolerated
    with pytest.raises(ValueError, match="outside the profile"):
        prof(500.5)
    with pytest.raises(ValueError, match="outside the profile"):
        prof.slope([-1.0, 3.0])


def test_rms_and_peak_against_a_dense_grid():
    prof = synthesize(A_HIGH, W_MIN, W_MAX, 11, 500.0)
    x0, x1 = 12.345, 431.0
    x = np.linspace(x0, x1, 2_000_001)
    r = prof(x)
    dense_ms = integrate.trapezoid(r * r, x) / (x1 - x0)
    assert_allclose(prof.rms_m(x0, x1), math.sqrt(dense_ms), rtol=1e-9)
    peak = prof.peak_m(x0, x1)
    assert peak >= np.max(np.abs(r))
    assert peak - np.max(np.abs(r)) < 1e-9 * peak
    # a window inside a single spline piece
    inside_one_piece = np.linspace(100.01, 100.02, 1001)
    assert_allclose(prof.peak_m(100.01, 100.02), np.max(np.abs(prof(inside_one_piece))), rtol=1e-9)
    with pytest.raises(ValueError):
        prof.rms_m(300.0, 200.0)


def test_slope_is_the_derivative():
    prof = synthesize(A_LOW, W_MIN, W_MAX, 2, 500.0)
    x = np.linspace(1.0, 499.0, 777)
    h = 1e-4
    fd = (prof(x + h) - prof(x - h)) / (2 * h)
    assert_allclose(prof.slope(x), fd, atol=1e-7 * np.max(np.abs(fd)))


@pytest.mark.parametrize("target_m, x0, x1", [(2.19e-3, 0.0, 500.0), (1e-4, 37.5, 412.25)])
def test_rescaled_to_rms_hits_the_target(target_m, x0, x1):
    prof = synthesize(A_LOW, W_MIN, W_MAX, 8, 500.0)
    scaled = rescaled_to_rms(prof, target_m, x0, x1)
    assert abs(scaled.rms_m(x0, x1) / target_m - 1) < 1e-12
    x = np.linspace(0, 500, 1001)
    factor = target_m / prof.rms_m(x0, x1)
    assert_allclose(scaled(x), factor * prof(x), rtol=1e-13, atol=0)
    assert_allclose(scaled.slope(x), factor * prof.slope(x), rtol=1e-13, atol=0)
    assert (scaled.x_min_m, scaled.x_max_m) == (prof.x_min_m, prof.x_max_m)
    assert prof.rms_m(x0, x1) != pytest.approx(target_m)  # the original is untouched


@pytest.mark.parametrize("bad", [0.0, -1e-3, math.nan, math.inf])
def test_rescale_refuses_bad_rms(bad):
    prof = synthesize(A_LOW, W_MIN, W_MAX, 8, 500.0)
    with pytest.raises(ParameterError) as err:
        rescaled_to_rms(prof, bad, 0.0, 500.0)
    assert err.value.key == "irregularity.rms_mm"


# ----------------------------------------------------------------------- measured profiles


def _known(x):
    """Two sines; values, slopes and the fourth-derivative bound used by the error bounds."""
    a1, l1, a2, l2 = 1.0e-3, 37.0, 5.0e-4, 11.0
    w1, w2 = 2 * np.pi / l1, 2 * np.pi / l2
    r = a1 * np.sin(w1 * x) + a2 * np.sin(w2 * x + 0.3)
    slope = a1 * w1 * np.cos(w1 * x) + a2 * w2 * np.cos(w2 * x + 0.3)
    return r, slope, a1 * w1**4 + a2 * w2**4


@pytest.fixture
def samples():
    x = np.arange(-20.0, 600.0 + 1e-9, 0.5)
    return pd.DataFrame({"x_m": x, "r_m": _known(x)[0]})


@pytest.mark.parametrize("name", ["profile.csv", "profile.parquet", "profile.PQ"])
def test_measured_round_trip(tmp_path, samples, name):
    path = tmp_path / name
    if name.endswith(".csv"):
        samples.to_csv(path, index=False)
    else:
        samples.to_parquet(path, index=False)
    prof = read_profile(path, 500.0)
    assert prof.source == str(path)
    assert (prof.x_min_m, prof.x_max_m) == (-20.0, 600.0)
    x = np.linspace(0.0, 500.0, 20011)
    r, slope, d4 = _known(x)
    h = 0.5
    # cubic-spline bounds (Hall & Meyer) away from the ends: 5/384 h^4 |f''''|, 1/24 h^3 |f''''|
    err_r = np.max(np.abs(prof(x) - r))
    err_s = np.max(np.abs(prof.slope(x) - slope))
    assert err_r <= 5 / 384 * h**4 * d4
    assert err_s <= 1 / 24 * h**3 * d4
    assert err_r > 0  # a spline, not a lookup of the exact function


def _write_csv(path, x, r):
    pd.DataFrame({"x_m": x, "r_m": r}).to_csv(path, index=False)


def _make_missing(tmp_path):
    return tmp_path / "nothing_here.csv"


def _make_extension(tmp_path):
    p = tmp_path / "profile.txt"
    _write_csv(p, np.arange(10.0) * 100, np.zeros(10))
    return p


def _make_missing_column(tmp_path):
    p = tmp_path / "profile.csv"
    pd.DataFrame({"x_m": np.arange(10.0) * 100, "r_mm": np.zeros(10)}).to_csv(p, index=False)
    return p


def _make_nan(tmp_path):
    p = tmp_path / "profile.csv"
    r = np.zeros(10)
    r[4] = np.nan
    _write_csv(p, np.arange(10.0) * 100, r)
    return p


def _make_inf(tmp_path):
    p = tmp_path / "profile.parquet"
    x = np.arange(10.0) * 100
    x[9] = np.inf
    pd.DataFrame({"x_m": x, "r_m": np.zeros(10)}).to_parquet(p)
    return p


def _make_not_increasing(tmp_path):
    p = tmp_path / "profile.csv"
    x = np.arange(10.0) * 100
    x[5] = x[4]
    _write_csv(p, x, np.zeros(10))
    return p


def _make_three_points(tmp_path):
    p = tmp_path / "profile.csv"
    _write_csv(p, [0.0, 300.0, 600.0], np.zeros(3))
    return p


def _make_short_end(tmp_path):
    p = tmp_path / "profile.csv"
    _write_csv(p, np.linspace(0.0, 499.0, 50), np.zeros(50))
    return p


def _make_late_start(tmp_path):
    p = tmp_path / "profile.csv"
    _write_csv(p, np.linspace(0.5, 600.0, 50), np.zeros(50))
    return p


def _make_garbage_parquet(tmp_path):
    p = tmp_path / "profile.parquet"
    p.write_text("this is not parquet\n")
    return p


def _make_empty_csv(tmp_path):
    p = tmp_path / "profile.csv"
    p.write_text("")
    return p


def _make_text_values(tmp_path):
    p = tmp_path / "profile.csv"
    p.write_text("x_m,r_m\n0,0\n100,abc\n200,0\n300,0\n600,0\n")
    return p


def _make_directory(tmp_path):
    p = tmp_path / "folder.csv"
    p.mkdir()
    return p


@pytest.mark.parametrize(
    "make, message",
    [
        (_make_missing, "does not exist"),
        (_make_extension, "unsupported extension '.txt'"),
        (_make_missing_column, "missing column(s) ['r_m']"),
        (_make_nan, "column 'r_m' has 1 NaN/inf value(s), first at row 4"),
        (_make_inf, "column 'x_m' has 1 NaN/inf value(s), first at row 9"),
        (_make_not_increasing, "x_m is not strictly increasing: row 5"),
        (_make_three_points, "has 3 point(s)"),
        (_make_short_end, "too short"),
        (_make_late_start, "too short"),
        (_make_garbage_parquet, "cannot be read as parquet"),
        (_make_empty_csv, "cannot be read as csv"),
        (_make_text_values, "column 'r_m' is not numeric"),
        (_make_directory, "not a regular file"),
    ],
)
def test_malformed_profiles_raise_profile_error(tmp_path, make, message):
    path = make(tmp_path)
    with pytest.raises(ProfileError) as err:
        read_profile(path, 500.0)
    assert err.value.key == "irregularity.profile_path"
    assert err.value.value == str(path)
    assert message in str(err.value)
    assert str(err.value).startswith("irregularity.profile_path")


def test_profile_from_samples_refuses_bad_samples():
    with pytest.raises(ValueError):
        Profile.from_samples([0.0, 1.0, 1.0, 2.0], [0.0] * 4, source="t")
    with pytest.raises(ValueError):
        Profile.from_samples([0.0, 1.0, 2.0], [0.0] * 3, source="t")
