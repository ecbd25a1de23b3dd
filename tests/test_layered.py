"""The layered track (frictionride.layered, docs/theory/layered.md) against references that do
not share its code: Hetenyi's closed form, the receptance integrated by quad over the
wavenumber (tests/references.py), the Kelvin track it tends to, the undamped dispersion
relation solved by scipy, and the frequency domain for a whole locked-vehicle run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import linalg

import references
from frictionride import ParameterError, layered, resolve, simulation
from frictionride.parameters import (
    CONSTRUCTIONS,
    LAYERED_KEYS,
    layered_critical_speeds_ms,
    layered_decay_rate_per_s,
    layered_values,
)
from util import locked_dq_amplitude, locked_want

T = references.LAYERED_TRACK
VALUES = tuple(T.values())  # (EI, m, kp, cp, ms, kb, cb), as frictionride.layered orders them
K_SERIES = T["kp"] * T["kb"] / (T["kp"] + T["kb"])
DT_S = 2e-4  # coarse enough to keep each Green's function near a second
#: The uic60-ballasted construction with its rail taken as an Euler-Bernoulli beam: the
#: layered foundation these tests check (the Timoshenko rail: tests/test_timoshenko.py).
UIC60_EB = {"track.construction": "uic60-ballasted", "track.rail": "euler-bernoulli"}


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    """Every test computes its Green's functions afresh, in a cache folder of its own."""
    monkeypatch.setenv("FRICTIONRIDE_CACHE_DIR", str(tmp_path / "cache"))


_MOVING = {}


def _green(speed_ms, offset_m=0.0, dt_s=DT_S, values=VALUES):
    return layered.compute_green_function(values, speed_ms, dt_s, 1e-10, offset_m=offset_m)


def _moving(speed_ms, offset_m):
    """The production Green's function at DT_S, computed once in this module (two tests read
    the same ones)."""
    key = (speed_ms, offset_m)
    if key not in _MOVING:
        _MOVING[key] = _green(speed_ms, offset_m)
    return _MOVING[key]


def test_construction_values_are_the_references():
    """The uic60-ballasted construction holds the values the references here are built on."""
    got = resolve("paper", {**UIC60_EB})
    assert layered_values(got) == pytest.approx(VALUES, rel=1e-15)


# --------------------------------------------------------------------------------------------
# the moving receptance


@pytest.mark.parametrize(
    "omega,speed_ms,offset_m",
    [(0.0, 0.0, 0.0), (0.0, 33.3, 1.8), (420.0, 33.3, 0.0), (420.0, 33.3, 1.8), (-300, 80, -1.8)],
)
def test_moving_receptance_matches_quadrature(omega, speed_ms, offset_m):
    """Residues of the degree-6 polynomial in b against quad of the numerically solved 2x2
    system over the real wavenumber line."""
    want = references.layered_moving_receptance(omega, speed_ms, offset_m, **T)
    got = layered.moving_receptance(layered.LayeredTrack(*VALUES), omega, speed_ms, offset_m)
    assert abs(got[0] - want) <= 1e-11 * abs(want)


@pytest.mark.parametrize("omega,speed_ms", [(0.0, 0.0), (100.0, 30.0), (400.0, 40.0)])
def test_tends_to_the_kelvin_track_as_the_pad_stiffens(omega, speed_ms):
    """With kp -> infinity and ms -> 0 the layered track is the Kelvin track (kb, cb). The
    difference falls as kb/kp: at rest exactly (3/4) kb/kp to first order, since the
    Winkler deflection goes as k^(-3/4) and the series stiffness is kb (1 - kb/kp)."""
    ei, m, kb, cb = 6.4e6, 268.0, 70e6, 54.821e3
    want = references.moving_receptance(omega, ei, m, kb, cb, speed_ms)
    diffs = []
    for ratio in (1e3, 1e4, 1e5):
        t = layered.LayeredTrack(ei, m, ratio * kb, 1.0, 10.0 / ratio, kb, cb)
        got = layered.moving_receptance(t, omega, speed_ms)[0]
        diffs.append(abs(got - want) / abs(want) * ratio)
    # the relative difference times kp/kb is the same constant at each stiffness
    assert diffs[1] == pytest.approx(diffs[2], rel=2e-3)
    assert diffs[0] == pytest.approx(diffs[2], rel=2e-2)
    assert diffs[2] < 2.0
    if speed_ms == 0.0:
        assert diffs[2] == pytest.approx(0.75, rel=1e-3)


# --------------------------------------------------------------------------------------------
# the Green's function's weights


@pytest.mark.parametrize("offset_m", [0.0, 1.8])
def test_static_weights_sum_to_hetenyi(offset_m):
    """At rest the sleepers' mass does not count: the rail lies on pads and ballast in series,
    k = kp kb/(kp + kb), and the weights sum to Hetenyi's deflection at the offset."""
    g = _green(0.0, offset_m)
    want = references.hetenyi_deflection_m_per_n(T["EI"], K_SERIES, offset_m)
    assert g.integral_m_per_n == pytest.approx(want, rel=1e-7)
    assert g.weights_error <= layered.ACCURACY


@pytest.mark.parametrize(
    "speed_kmh,offset_m", [(120.0, 0.0), (120.0, 1.8), (120.0, -1.8), (300.0, 0.0)]
)
def test_moving_weights_sum_to_the_steady_deflection(speed_kmh, offset_m):
    """The weights sum to the steady deflection under a constant moving load, the receptance
    at Omega = 0 integrated by quad (the Green's function's cut at 1e-10 leaves less)."""
    v = speed_kmh / 3.6
    g = _moving(v, offset_m)
    want = references.layered_moving_receptance(0.0, v, offset_m, **T).real
    assert g.integral_m_per_n == pytest.approx(want, rel=1e-7)


def test_the_trough_lags_behind_a_moving_load():
    """Damping puts the deflection's basin behind the load: less deflection 1.8 m ahead than
    1.8 m behind, and both below the deflection at the load."""
    v = 120 / 3.6
    ahead, behind, under = (_moving(v, d).integral_m_per_n for d in (1.8, -1.8, 0.0))
    assert ahead < 0.8 * behind < 0.8 * under


def test_weights_do_not_depend_on_the_reference_split(monkeypatch):
    """The weights are an exact Kelvin track's (mode by mode in closed form) plus the layered
    track's difference from it (residues, FFT). Another Kelvin reference moves the share
    between the two routes; the weights stay to the estimated error."""
    v = 80 / 3.6
    t = layered.LayeredTrack(*VALUES)
    n = 1000
    first, _, err1 = layered.green_weights(t, v, DT_S, n, 1.8)
    ei, m = T["EI"], T["m"]
    monkeypatch.setattr(
        layered.LayeredTrack, "reference", lambda self, dt: (ei, m, 1.2 * T["kp"], T["cp"])
    )
    second, _, err2 = layered.green_weights(t, v, DT_S, n, 1.8)
    scale = np.max(np.abs(first))
    assert np.max(np.abs(second - first)) / scale <= err1 + err2
    assert max(err1, err2) < 1e-7


def test_the_error_estimate_bounds_the_folds_error():
    """The estimate (the change from half as many aliases, the imaginary and the wrapped
    parts) is not below the change that four times as many folds of aliases make."""
    v = 80 / 3.6
    t = layered.LayeredTrack(*VALUES)
    few, _, estimate = layered.green_weights(t, v, DT_S, 1000, 0.0, folds=layered.FOLDS)
    many, _, _ = layered.green_weights(t, v, DT_S, 1000, 0.0, folds=4 * layered.FOLDS)
    change = np.max(np.abs(few - many)) / np.max(np.abs(many))
    assert change <= estimate <= layered.ACCURACY


def test_a_missed_accuracy_is_refused(monkeypatch):
    """A Green's function whose estimated error exceeds the stated accuracy is refused,
    naming the step, not returned."""
    monkeypatch.setattr(layered, "ACCURACY", 1e-14)
    monkeypatch.setattr(layered, "FOLDS", 2)  # cheaper; the retry at twice as many fails too
    with pytest.raises(ParameterError) as err:
        _green(80 / 3.6)
    assert err.value.key == "run.dt_s"
    assert "estimated error" in str(err.value)


def test_samples_and_cut():
    """The samples start at g(0) = 0; the function is cut where the slowest mode's envelope exp(-sigma t) reaches the tolerance."""
    g = _green(80 / 3.6)
    assert g.g_m_per_ns[0] == 0.0
    assert g.truncation_time_s == pytest.approx(
        math.log(1e10) / layered_decay_rate_per_s(*VALUES), rel=1e-12
    )


# --------------------------------------------------------------------------------------------
# the rules: critical speeds and decay rate against the dispersion relation by scipy


def _undamped_branches(b):
    """The undamped layered track's two frequencies (rad/s) at each wavenumber, by scipy's
    symmetric generalized eigensolver of K(b) q = w^2 M q."""
    out = np.empty((b.size, 2))
    mass = np.diag([T["m"], T["ms"]])
    for i, x in enumerate(b):
        stiff = np.array(
            [[T["EI"] * x**4 + T["kp"], -T["kp"]], [-T["kp"], T["kp"] + T["kb"]]], dtype=float
        )
        out[i] = np.sqrt(linalg.eigh(stiff, mass, eigvals_only=True))
    return out


def test_critical_speed_is_the_least_phase_velocity():
    """One critical speed: the upper branch's least phase velocity w/b over a dense grid. The
    lower branch's phase velocity falls monotonically (it tends to the sleepers' own
    frequency over b), so it has none."""
    b = np.linspace(0.05, 20.0, 20000)
    w = _undamped_branches(b)
    lower, upper = w[:, 0] / b, w[:, 1] / b
    assert np.all(np.diff(lower) < 0)
    (got,) = layered_critical_speeds_ms(T["EI"], T["m"], T["kp"], T["ms"], T["kb"])
    i = int(np.argmin(upper))
    assert 0 < i < b.size - 1
    assert got == pytest.approx(upper[i], rel=1e-6)
    assert got <= upper[i]


def test_critical_speed_tends_to_the_kelvin_one():
    """As the pad stiffens and the sleepers lighten, the lowest critical speed tends to the
    Kelvin track's (4 kb EI/m^2)^(1/4)."""
    ei, m, kb = 6.4e6, 268.0, 70e6
    want = references.critical_speed_ms(ei, m, kb)
    got = min(layered_critical_speeds_ms(ei, m, 1e5 * kb, 1e-4, kb))
    assert got == pytest.approx(want, rel=1e-4)


def test_decay_rate_is_the_slowest_mode():
    """The slowest decay over the wavenumbers, against scipy's eigenvalues of the damped
    first-order system on a dense linear grid."""
    ei, m, kp, cp, ms, kb, cb = VALUES
    rates = []
    for x in np.linspace(0.0, 30.0, 3001):
        mass = np.diag([m, ms])
        damp = np.array([[cp, -cp], [-cp, cp + cb]])
        stiff = np.array([[ei * x**4 + kp, -kp], [-kp, kp + kb]])
        a = np.block(
            [[np.zeros((2, 2)), np.eye(2)], [-linalg.solve(mass, stiff), -linalg.solve(mass, damp)]]
        )
        rates.append(-np.max(linalg.eigvals(a).real))
    assert layered_decay_rate_per_s(*VALUES) == pytest.approx(min(rates), rel=1e-4)
    assert layered_decay_rate_per_s(*VALUES) <= min(rates) * (1 + 1e-12)


def test_keys_and_rules():
    """The construction sets the track over any preset, single keys override it, the
    Kelvin keys are refused under layered naming the layered ones, and a speed at or above
    the critical speed or an undamped pad is refused naming its key."""
    wagon = resolve("wagon", {**UIC60_EB})
    assert wagon["vehicle.layout"] == "wagon"
    assert wagon["track.foundation"] == "layered"
    assert wagon["track.mass_per_length_kg_per_m"] == 60.4
    stiff = resolve("paper", {**UIC60_EB, LAYERED_KEYS[0]: 5e8})
    assert stiff[LAYERED_KEYS[0]] == 5e8
    paper = resolve("paper", {"track.construction": "paper"})
    assert dict(paper) == dict(resolve("paper"))
    with pytest.raises(ParameterError) as err:
        resolve(
            "paper",
            {**UIC60_EB, "track.foundation_stiffness_n_per_m2": 7e7},
        )
    assert err.value.key == "track.foundation_stiffness_n_per_m2"
    assert all(key in str(err.value) for key in LAYERED_KEYS)
    with pytest.raises(ParameterError) as err:
        resolve("paper", {**UIC60_EB, "run.speed_kmh": 5000})
    assert err.value.key == "run.speed_kmh"
    assert "critical speeds" in str(err.value)
    with pytest.raises(ParameterError) as err:
        resolve("paper", {**UIC60_EB, "track.pad_damping_ns_per_m2": 0})
    assert err.value.key == "track.pad_damping_ns_per_m2"
    assert set(CONSTRUCTIONS) == {"paper", "uic60-ballasted"}


def test_auto_step_reads_the_sleepers():
    """run.dt_s = auto takes the sleepers' own motion between pads and ballast, which is
    faster than anything on the paper's track: a smaller step."""
    paper = resolve("paper", {"run.dt_s": "auto"})
    layered_ = resolve("paper", {"run.dt_s": "auto", **UIC60_EB})
    assert layered_.dt_s < paper.dt_s
    # light sleepers (20 kg/m): their own frequency, above the rail-on-pad one, sets the step
    light = resolve(
        "paper",
        {
            "run.dt_s": "auto",
            **UIC60_EB,
            "track.sleeper_mass_kg_per_m": 20.0,
        },
    )
    sleepers = math.sqrt((T["kp"] + T["kb"]) / 20.0)
    assert sleepers > math.sqrt(T["kp"] / T["m"])
    assert light.dt_s < layered_.dt_s
    assert light.dt_s * sleepers <= math.sqrt(12 * light["run.accuracy"])


# --------------------------------------------------------------------------------------------
# a whole run in the frequency domain


@pytest.mark.parametrize("speed_kmh,wavelength_m", [(80.0, 1.0), (120.0, 0.5)])
def test_locked_vehicle_matches_frequency_domain(speed_kmh, wavelength_m):
    """The suspension locked, a cosine profile rising smoothly: the steady dQ amplitude is
    R / |1/kH + alpha - beta| with the track's moving receptance alpha by quad
    (tests/references.py) and the locked vehicle's beta = 1/((Mc + Mw) w^2). 120 km/h over
    0.5 m is 67 Hz, in the pad-sleeper range."""
    amplitude = 1e-5
    params = resolve(
        "paper",
        {
            **UIC60_EB,
            "run.lead_in_m": 0.0,
            "run.speed_kmh": speed_kmh,
            "run.dt_s": 1e-4,
            "static_friction_kn": 1e9,
            "run.distance_m": speed_kmh / 3.6 * 3.0,
        },
    )
    got, omega = locked_dq_amplitude(params, wavelength_m, amplitude)
    alpha = references.layered_moving_receptance(omega, params.speed_ms, 0.0, **T)
    assert got == pytest.approx(locked_want(params, alpha, omega, amplitude), rel=2e-3)


def test_a_sweep_over_the_construction(tmp_path):
    """track.construction as a sweep axis: one group per track, its column `construction`,
    each run what simulate gives alone on that track."""
    import tomllib

    import pandas as pd

    from frictionride import simulate, spec as spec_mod, sweep

    text = """
name = "tracks"
preset = "paper"
[set]
"run.distance_m" = 15.0
"run.dt_s" = 2e-4
"run.speed_kmh" = 80.0
[axes]
"track.construction" = ["paper", "uic60-ballasted"]
static_friction_kn = [1.5, 3.0]
"""
    report = sweep.run_sweep(spec_mod.parse(tomllib.loads(text)), tmp_path / "d", progress=False)
    assert report.groups_total == 2
    runs = pd.read_parquet(tmp_path / "d" / "runs")
    assert sorted(set(runs["construction"])) == ["paper", "uic60-ballasted"]
    assert runs.groupby("construction")["group_id"].nunique().tolist() == [1, 1]
    for _, row in runs.iterrows():
        one = simulate(
            "paper",
            {
                "run.distance_m": 15.0,
                "run.dt_s": 2e-4,
                "run.speed_kmh": 80.0,
                "track.construction": row["construction"],
                "static_friction_kn": row["static_friction_kn"],
            },
            series=False,
        ).summary
        assert row["a_eff_ms2"] == one["a_eff_ms2"]
        assert row["exponential_terms"] == one["exponential_terms"]
    terms = runs.groupby("construction")["exponential_terms"].first()
    assert terms["uic60-ballasted"] != terms["paper"]


@pytest.mark.parametrize("rail", ["euler-bernoulli", "timoshenko"])
def test_locked_bogie_matches_frequency_domain(rail):
    """The locked bogie (two wheels 1.8 m apart, coupled through the rail) on the layered
    track over a sum of three sines, against the naive harmonic steady state
    (tests/naive_vehicle.py) with the receptance matrix alpha_ij = G(w, x_i - x_j) by quad
    (tests/references.py; the Timoshenko rail's solved in its own variables): every wheel's
    dQ and the frame's acceleration, each harmonic. Measured 3.1e-6 on the Euler-Bernoulli
    rail (at 3 m; the step's error); the cross coupling taken the wrong way round (alpha
    transposed) is 1.1e-3 off, none at all 9e-3."""
    import naive_vehicle as nv
    from test_vehicles import AMPLITUDE_M, LOCKED, WAVELENGTHS_M, _naive, _sine_run

    overrides = {**UIC60_EB, "track.rail": rail, "run.speed_kmh": 80.0, **LOCKED}
    overrides["run.dt_s"] = 1e-4
    if rail == "timoshenko":
        track = {**T, **references.RAIL}
        receptance = references.timoshenko_moving_receptance
    else:
        track, receptance = T, references.layered_moving_receptance
    params, t, series, summary, x, _ = _sine_run("bogie", overrides, WAVELENGTHS_M)
    assert summary["stick_fraction"] == 1.0
    veh = _naive(params)
    v = params.speed_ms
    omegas = [2 * np.pi * v / lam for lam in WAVELENGTHS_M]
    period = 2 * np.pi / min(omegas)
    sel = (t >= 2.5) & (t < 2.5 + int((t[-1] - 2.5) / period) * period)
    fit_dq = np.array([nv.harmonic_fit(t[sel], y[sel], omegas) for y in series["dq"]])
    fit_acc = np.array([nv.harmonic_fit(t[sel], y[sel], omegas) for y in series["acc"]])
    for k, (w, lam) in enumerate(zip(omegas, WAVELENGTHS_M)):
        alpha = np.array([[receptance(w, v, xi - xj, **track) for xj in x] for xi in x])
        r = -1j * AMPLITUDE_M * np.exp(2j * np.pi * (x - x.min()) / lam)
        _, dq, acc = nv.harmonic_response(
            veh, w, r, alpha, kh=params["vehicle.contact_stiffness_n_per_m"], locked=True
        )
        for got, want in ((fit_dq[:, k], dq), (fit_acc[:, k], acc)):
            assert np.max(np.abs(got - want) / np.abs(want)) < 2e-5, (lam, got, want)


def test_far_cross_functions_keep_their_recursive_tail():
    """The wagon's wheels 9 m apart on the layered track, at the paper's step: the cross
    function's exact head spans the long waves' chirp (rail and sleepers together on pads
    and ballast in series), so its tail fits and the pair runs recursively, not as the whole
    direct sum. (With the head from the rail-on-pad reference, 6 of the wagon's 12 cross
    pairs fell back to direct sums: 8332 ns per step-run against 1987.)"""
    params = resolve(
        "wagon",
        {**UIC60_EB, "run.speed_kmh": 80.0, "run.distance_m": 20.0},
    )
    n_steps = simulation.time_grid(params).n_steps
    own = simulation.convolution_for(params, simulation.green_for(params), n_steps)
    green = simulation.green_for(params, offset_m=9.0)
    conv, ratio = simulation.cross_convolution(params, green, n_steps, own, 1e-3)
    assert ratio > 1e-3
    assert conv.method == "recursive"
    assert 0 < conv.n_terms and conv.head.size < 0.5 * conv.history_steps


# --------------------------------------------------------------------------------------------
# the receptance polynomials' roots


def _matched(got, want):
    """The largest distance from a root of ``want`` to the nearest of ``got``, relative to
    that root, each row's roots matched one to one (n = 6 or 8: every pairing is cheap to
    search greedily, the roots being far apart relative to their errors)."""
    worst = 0.0
    for g, w in zip(got, want):
        free = list(g)
        for root in w:
            k = int(np.argmin([abs(root - f) for f in free]))
            worst = max(worst, abs(root - free.pop(k)) / abs(root))
    return worst


@pytest.mark.parametrize("timoshenko", [False, True])
def test_the_roots_continued_along_frequency_are_the_polynomials_roots(timoshenko):
    """The layered track's receptance denominators on a Green's function's frequency grid
    (its band and two aliases on each side): the roots that :func:`layered._roots` continues
    from row to row are each row's roots as numpy.roots finds them (eigenvalues of another
    companion matrix, taken row by row), and most rows are continued, not solved."""
    kga = (2.0e8, 0.24) if timoshenko else ()
    t = layered.LayeredTrack(*VALUES, *kga)
    dt = 1e-4
    base = 2.0 * math.pi * np.fft.fftfreq(512, d=dt)
    omega = (base[None, :] + 2.0 * math.pi / dt * np.arange(-2, 3)[:, None]).ravel()
    _, den = layered._receptance_polynomials(t, omega, 30.0, True)
    got = layered._roots(den)
    want = [np.roots(row[::-1]) for row in den]
    assert _matched(got, want) <= 1e-10
    done = np.zeros(den.shape[0], dtype=np.int64)
    roots = np.empty((den.shape[0], den.shape[1] - 1), dtype=np.complex128)
    anchors = np.arange(0, den.shape[0], layered.ANCHOR_EVERY)
    roots[anchors] = layered._eigen_roots(den[anchors])
    done[anchors] = 1
    layered._continued_roots(den, roots, done)
    continued = int(done.sum()) - anchors.size
    assert continued >= 0.9 * (den.shape[0] - anchors.size)


def test_rows_that_cannot_be_continued_take_the_eigenvalues():
    """Unrelated polynomials row after row, each's roots far from the row before's, some
    with roots close together: every row's roots are still its own (numpy.roots), whether
    Aberth's iteration reached them from the row before or the row was left to the
    eigenvalues."""
    rng = np.random.default_rng(7)
    rows = []
    for i in range(200):
        roots = (rng.normal(size=6) + 1j * rng.normal(size=6)) * 10.0 ** rng.uniform(-3, 3)
        if i % 5 == 0:
            roots[1] = roots[0] * (1.0 + 1e-6)  # two roots nearly one
        rows.append(np.polynomial.polynomial.polyfromroots(roots))
    coef = np.array(rows, dtype=np.complex128)
    got = layered._roots(coef)
    want = [np.roots(row[::-1]) for row in coef]
    assert _matched(got, want) <= 1e-6  # the nearly double roots: sqrt(eps)-conditioned
    assert _matched(got[1::5], want[1::5]) <= 1e-10
