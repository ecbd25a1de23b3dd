"""Cross Green's functions of a vehicle with several contacts: ``track.compute_green_function``
with ``offset_m`` (d = x_i - x_j, ahead positive), their exact hat weights, and
``simulation.cross_convolution`` (the builder production calls) / ``coupling_ratio``.

The references are independent of the package: the steady deflection of the damped beam on
its foundation at a distance from a moving unit load, by residues and by quadrature
(tests/naive.py), which the weights must sum to; a fine product integration of the samples
for the first, aliased, weights; and the committed zero-offset code, which must be unchanged.
Everything is on the paper's track (the "paper" preset): EI 6.4e6 N m^2, m 268 kg/m,
k 70e6 N/m^2, c 54821 N s/m^2, at 80 and 120 km/h and dt = 5e-5 and 2.7e-4 s. The Green's
functions are disk-cached (tests/conftest.py's folder), so a second run takes seconds.
"""

from __future__ import annotations

import functools
import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import naive
from frictionride import convolution, resolve, simulation, track
from frictionride.parameters import green_samples

PAPER = resolve("paper")
EI = PAPER["track.bending_stiffness_nm2"]
M = PAPER["track.mass_per_length_kg_per_m"]
K = PAPER["track.foundation_stiffness_n_per_m2"]
C = PAPER["track.foundation_damping_ns_per_m2"]
TOL = PAPER["track.green_tolerance"]
SPEEDS_KMH = (80.0, 120.0)
DTS_S = (5e-5, 2.7e-4)
OFFSETS_M = (1.8, -1.8, 9.0, -9.0, 10.8, -10.8)
A = math.sqrt(EI / M)

#: the commit before cross functions existed: its zero-offset function is the baseline
BASELINE_COMMIT = "75e4621"


@functools.lru_cache(maxsize=None)
def cross(speed_kmh: float, dt_s: float, offset_m: float, c: float = C):
    return track.compute_green_function(EI, M, K, c, speed_kmh / 3.6, dt_s, TOL, offset_m=offset_m)


@functools.lru_cache(maxsize=None)
def own(speed_kmh: float, dt_s: float):
    return track.compute_green_function(EI, M, K, C, speed_kmh / 3.6, dt_s, TOL)


@functools.lru_cache(maxsize=None)
def steady(offset_m: float, speed_kmh: float, c: float = C) -> float:
    return naive.steady_deflection_at_m_per_n(offset_m, EI, M, K, c, speed_kmh / 3.6)


def largest_own_weight(speed_kmh: float, dt_s: float) -> float:
    g = own(speed_kmh, dt_s)
    c0, krev = convolution.weights(g.g_m_per_ns, dt_s, g.n_samples - 2, "sqrt")
    return max(abs(c0), float(np.max(np.abs(krev))))


# ------------------------------------------------------------------------------------------
# the closed form


@pytest.mark.parametrize("speed_kmh", SPEEDS_KMH)
def test_closed_form_residues_match_quadrature(speed_kmh):
    """The two evaluations in tests/naive.py share only the denominator P(b): residues of
    its quartic's roots against adaptive and Fourier quadrature on the real axis. At 0 both
    match tests/references.py's steady deflection under the load."""
    import references as ref

    scale = steady(0.0, speed_kmh)
    assert scale == pytest.approx(
        ref.steady_deflection_m_per_n(EI, M, K, C, speed_kmh / 3.6), rel=1e-12
    )
    for d in (0.0, 0.5, -0.5) + OFFSETS_M:
        by_quad = naive.steady_deflection_at_quad_m_per_n(d, EI, M, K, C, speed_kmh / 3.6)
        assert abs(steady(d, speed_kmh) - by_quad) <= 1e-13 * scale


# ------------------------------------------------------------------------------------------
# (a) the weights sum to the steady deflection at the offset


@pytest.mark.parametrize("offset_m", (0.0,) + OFFSETS_M)
@pytest.mark.parametrize("dt_s", DTS_S)
@pytest.mark.parametrize("speed_kmh", SPEEDS_KMH)
def test_weight_sum_is_the_steady_deflection_at_the_offset(speed_kmh, dt_s, offset_m):
    """A constant unit force gives w = Sum_m c_m = Int_0^inf g_ij ds: the steady deflection
    at distance d from a unit load moving at V, which the closed form gives.

    Tolerance 1e-9 of the deflection under the load: the weights end where the envelope has
    fallen to track.green_tolerance = 1e-10, and each is good to ~3e-10 of the largest self
    weight (the quadrature's tail at U = 24, a smooth error); the largest error seen over
    these 28 cases is 1.8e-10. The closed forms at +d and -d differ by 2.6e-7 (10.8 m) to
    1e-2 (1.8 m) of it, so a wrong sign of d fails by orders of magnitude; the deflections
    at 9 and 10.8 m are themselves only ~1e-6 of the scale, so this checks them to ~1e-3.
    d = 0 runs the same hat weights on the contact's own function (no sqrt-start quadrature
    error, unlike its sampled weights, 5e-5 off)."""
    scale = steady(0.0, speed_kmh)
    if offset_m == 0.0:
        n = green_samples(C, M, dt_s, TOL) - 1
        w = track.cross_hat_weights(EI, M, K, C, speed_kmh / 3.6, dt_s, n, 0.0)
    else:
        g = cross(speed_kmh, dt_s, offset_m)
        w = g.hat_weights_m_per_n
        assert g.integral_m_per_n == float(np.sum(w))
        assert g.offset_m == offset_m and w.size == g.n_samples - 1
    assert abs(float(np.sum(w)) - steady(offset_m, speed_kmh)) <= 1e-9 * scale


# ------------------------------------------------------------------------------------------
# (b) ahead and behind


@pytest.mark.parametrize("dt_s", DTS_S)
@pytest.mark.parametrize("speed_kmh", SPEEDS_KMH)
def test_the_bowl_lags_behind_the_load(speed_kmh, dt_s):
    """On a damped foundation the deflection bowl of a moving load lags: at 1.8 m behind it
    is 1e-2 of the deflection under the load, ahead ~1e-4 (80 km/h) or negative (120 km/h);
    farther out, in the bowl's decaying ripple, the magnitude behind is still the larger.
    From the package's weights alone (the closed form's sign is pinned by the test above)."""
    for d in (1.8, 9.0, 10.8):
        ahead = cross(speed_kmh, dt_s, d).integral_m_per_n
        behind = cross(speed_kmh, dt_s, -d).integral_m_per_n
        assert abs(behind) > 1.2 * abs(ahead)
        if d == 1.8:
            assert behind > 0.0 and behind - ahead > 5e-3 * steady(0.0, speed_kmh)
        # the functions themselves differ, sample by sample
        ga, gb = cross(speed_kmh, dt_s, d).g_m_per_ns, cross(speed_kmh, dt_s, -d).g_m_per_ns
        assert np.max(np.abs(ga - gb)) > 1e-3 * np.max(np.abs(gb))


def test_the_lag_comes_from_the_damping():
    """With a quarter of the foundation's damping the bowl is more nearly symmetric: the
    difference behind - ahead at 1.8 m shrinks, in the package as in the closed form."""
    dt = 2.7e-4
    diffs = []
    for c in (C, C / 4):
        behind = cross(80.0, dt, -1.8, c).integral_m_per_n
        ahead = cross(80.0, dt, 1.8, c).integral_m_per_n
        assert behind - ahead == pytest.approx(
            steady(-1.8, 80.0, c) - steady(1.8, 80.0, c), rel=1e-5
        )
        diffs.append(behind - ahead)
    assert 0.0 < diffs[1] < 0.5 * diffs[0]


# ------------------------------------------------------------------------------------------
# (c) the zero-offset path is unchanged


def test_zero_offset_is_the_contact_own_function_bit_for_bit():
    base = track.compute_green_function(EI, M, K, C, 120 / 3.6, 2.7e-4, TOL, cache=False)
    for zero in (0.0, -0.0, 0):
        same = track.compute_green_function(
            EI, M, K, C, 120 / 3.6, 2.7e-4, TOL, cache=False, offset_m=zero
        )
        assert same.g_m_per_ns.tobytes() == base.g_m_per_ns.tobytes()
        assert same.integral_m_per_n == base.integral_m_per_n
        assert same.offset_m == 0.0 and same.hat_weights_m_per_n is None
        assert same.algorithm_version == track.ALGORITHM_VERSION
        a, b = same.summary(), base.summary()
        assert a.keys() == b.keys() and "offset_m" not in a
        assert {k: v for k, v in a.items() if k != "elapsed_s"} == {
            k: v for k, v in b.items() if k != "elapsed_s"
        }
    t = np.array([1e-4, 1e-3, 1e-2])
    np.testing.assert_array_equal(
        track.green_function_at(t, EI, M, K, C, 30.0, offset_m=0.0),
        track.green_function_at(t, EI, M, K, C, 30.0),
    )


def test_zero_offset_shares_the_cache_entry_and_an_offset_has_its_own(tmp_path, monkeypatch):
    monkeypatch.setenv("FRICTIONRIDE_CACHE_DIR", str(tmp_path / "cache"))
    args = (EI, M, K, C, 100 / 3.6, 2.7e-4, TOL)
    first = track.compute_green_function(*args)
    assert not first.cache_hit
    before = track._computations
    again = track.compute_green_function(*args, offset_m=0.0)
    assert again.cache_hit and track._computations == before
    assert again.g_m_per_ns.tobytes() == first.g_m_per_ns.tobytes()
    moved = track.compute_green_function(*args, offset_m=1.8)
    assert not moved.cache_hit and track._computations == before + 1
    other = track.compute_green_function(*args, offset_m=-1.8)
    assert not other.cache_hit
    back = track.compute_green_function(*args, offset_m=1.8)
    assert back.cache_hit
    assert back.hat_weights_m_per_n.tobytes() == moved.hat_weights_m_per_n.tobytes()
    uncached = track.compute_green_function(*args, cache=False, offset_m=1.8)
    assert uncached.g_m_per_ns.tobytes() == moved.g_m_per_ns.tobytes()


def _baseline_track():
    """frictionride.track as committed before cross functions, loaded beside the package."""
    root = Path(__file__).resolve().parent.parent
    try:
        source = subprocess.run(
            ["git", "show", f"{BASELINE_COMMIT}:src/frictionride/track.py"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
            timeout=30,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        pytest.skip(f"git or commit {BASELINE_COMMIT} not available")
    # a stable path, written only when it changes, so that numba's cache of it is reused
    folder = root / ".pytest_cache" / "frictionride-baseline"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "track_baseline.py"
    if not path.exists() or path.read_text() != source:
        path.write_text(source)
    name = "frictionride._track_baseline"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    module.__package__ = "frictionride"
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("speed_kmh, dt_s", [(80.0, 5e-5), (120.0, 2.7e-4)])
def test_zero_offset_matches_the_committed_code_bit_for_bit(speed_kmh, dt_s):
    old = _baseline_track()
    a = old.compute_green_function(EI, M, K, C, speed_kmh / 3.6, dt_s, TOL, cache=False)
    b = track.compute_green_function(
        EI, M, K, C, speed_kmh / 3.6, dt_s, TOL, cache=False, offset_m=0.0
    )
    assert a.g_m_per_ns.tobytes() == b.g_m_per_ns.tobytes()
    assert a.integral_m_per_n == b.integral_m_per_n
    # the disk-cache key: same function source, same arguments, same version string
    import inspect

    assert inspect.getsource(old._sampled_green) == inspect.getsource(track._sampled_green)
    assert old._cache_version() == track._cache_version()


# ------------------------------------------------------------------------------------------
# (d) the early weights: aliased samples, exact weights


def _fine_reference(d, dt, n_weights, speed_ms, start_s, phase_rad, version):
    """c_0 .. c_{n-1} by product integration of the samples of g_ij themselves, 8
    Gauss-Legendre nodes an interval, on a mesh graded so that the chirp d^2/(4 a s) turns by
    at most ``phase_rad`` across an interval (at most dt/16 wide, with a node at every
    multiple of dt, where the hats kink), from ``start_s`` on: what lies before it is left
    out. ``version`` (the package's) only keys the cache."""
    edges = [start_s]
    while edges[-1] < n_weights * dt:
        s = edges[-1]
        h = min(dt / 16.0, phase_rad * 4.0 * A * s * s / (d * d))
        kink = (math.floor(s / dt * (1.0 + 1e-12)) + 1.0) * dt
        edges.append(min(s + h, kink))
    e = np.array(edges)
    x, w = np.polynomial.legendre.leggauss(8)
    mid, half = 0.5 * (e[1:] + e[:-1]), 0.5 * (e[1:] - e[:-1])
    s = (mid[:, None] + half[:, None] * x[None, :]).ravel()
    ws = (half[:, None] * w[None, :]).ravel()
    g = track.green_function_at(s, EI, M, K, C, speed_ms, offset_m=d)
    out = np.empty(n_weights)
    for m in range(n_weights):
        hat = (
            np.clip(1.0 - s / dt, 0.0, None)
            if m == 0
            else np.clip(1.0 - np.abs(s - m * dt) / dt, 0.0, None)
        )
        out[m] = np.sum(ws * g * hat)
    return out


def _cached_reference(*args):
    """:func:`_fine_reference` kept on disk beside the Green's functions (the package's cross
    version in the key): it evaluates ~10^4 samples at cs up to 60, seconds each time."""
    import joblib

    memory = joblib.Memory(str(track.cache_dir() / "test-references"), verbose=0)
    return memory.cache(_fine_reference)(*args, track._cross_cache_version())


def test_early_weights_match_a_phase_resolved_product_integration():
    """At dt = 2.7e-4 s the chirp of g_ij at 1.8 m turns by d^2/(4 a dt) = 19 rad on the
    first step and by more than a radian a step for the first 4: the weights of the samples
    (the trapezoid weights of eq. 13) are off by up to 1.4e-2 of the largest self weight
    there, as large as the cross weights themselves (0.25 of it).

    The reference integrates the samples on a mesh fine enough for the chirp, from s0 on.
    Its resolved part is converged (4x more intervals, a quarter of the phase each, change
    nothing at 1e-12), and it meets the exact hat weights to 1e-10 of the largest self
    weight from the third weight on. The first two hold what the reference leaves out before
    s0 (the chirp there turns by d^2/(4 a s0) = 5e2 rad): halving s0 from 2e-5 to 1e-5 s
    brings c_0 from 8e-8 to 4e-9 and c_1 from 7e-9 to 2e-10 of the largest self weight."""
    dt, v, d, n = 2.7e-4, 80.0 / 3.6, 1.8, 6
    scale = largest_own_weight(80.0, dt)
    exact = cross(80.0, dt, d).hat_weights_m_per_n[:n]
    coarse = _cached_reference(d, dt, n, v, 2e-5, 1.0)
    finer = _cached_reference(d, dt, n, v, 2e-5, 0.25)
    earlier = _cached_reference(d, dt, n, v, 1e-5, 1.0)
    assert np.max(np.abs(finer - coarse)) <= 1e-12 * scale
    err_coarse, err = np.abs(exact - coarse), np.abs(exact - earlier)
    assert np.all(err[2:] <= 1e-10 * scale) and np.all(err_coarse[2:] <= 1e-10 * scale)
    assert np.all(err[:2] <= err_coarse[:2] / 8.0)
    assert err[0] <= 1e-8 * scale and err[1] <= 1e-9 * scale
    g = cross(80.0, dt, d).g_m_per_ns
    c0, krev = convolution.weights(g, dt, n - 1, "trapezoid")
    sampled = np.concatenate([[c0], krev[::-1]])
    assert np.max(np.abs(sampled - earlier)) > 1e-3 * scale


def test_hat_weights_are_consistent_across_a_four_times_finer_step():
    """A hat of width dt is the sum of the hats of width dt/4 on its nodes weighted by its
    values there (the half hat of c_0 likewise), so c_m(dt) = Sum_j hat(j/4 - m) c_j(dt/4):
    exact for the true weights. At 10.8 m behind and dt = 2.7e-4 s the chirp turns 700 rad on
    the first step (and by more than a radian a step up to the 26th): the two sets, computed
    at different scaled arguments and filters, agree to 5e-11 of the largest self weight over
    the first 30 weights, and to the quadrature's ~3e-10 a weight (its tail at U = 24) after."""
    dt, v, d, n = 2.7e-4, 80.0 / 3.6, -10.8, 40
    scale = largest_own_weight(80.0, dt)
    coarse = track.cross_hat_weights(EI, M, K, C, v, dt, n, d)
    fine = track.cross_hat_weights(EI, M, K, C, v, dt / 4, 4 * n + 4, d)
    j = np.arange(fine.size)
    built = np.array(
        [np.sum(np.clip(1.0 - np.abs(j / 4.0 - m), 0.0, None) * fine) for m in range(n)]
    )
    err = np.abs(built - coarse)
    assert np.max(err[:30]) <= 5e-11 * scale and np.max(err) <= 1e-9 * scale
    assert np.max(np.abs(coarse)) > 1e-2 * scale


def test_samples_at_large_cs_are_converged():
    """cs = (V s + d)/sqrt(a s) reaches |d|/sqrt(a dt) = 509 at d = 20 m, dt = 1e-5 s: the
    first 30 samples (5e-4 of the self function's peak, 3.57e-6 m/(N s), at most) agree with a
    quadrature of twice the range, 12 nodes and half the phase a panel to 1e-9 of that peak
    (4e-11 seen)."""
    dt, v = 1e-5, 80.0 / 3.6
    s = np.arange(1, 31) * dt
    for d in (20.0,):
        g = track.green_function_at(s, EI, M, K, C, v, offset_m=d)
        fine = track._evaluate_cross(
            s, EI, M, K, C, v, d, u_min=48.0, n_nodes=12, phase_per_panel=math.pi
        )
        assert np.max(np.abs(g - fine)) <= 1e-9 * 3.57e-6
        assert np.max(np.abs(g)) > 1e-4 * 3.57e-6


def test_samples_layout():
    g = cross(120.0, 5e-5, -9.0)
    assert g.g_m_per_ns[0] == 0.0 and g.n_samples == own(120.0, 5e-5).n_samples
    assert not g.g_m_per_ns.flags.writeable and not g.hat_weights_m_per_n.flags.writeable
    j = np.array([1, 2, 50, 400, g.n_samples - 1])
    np.testing.assert_allclose(
        g.g_m_per_ns[j],
        track.green_function_at(j * 5e-5, EI, M, K, C, 120 / 3.6, offset_m=-9.0),
        rtol=0,
        atol=1e-20,
    )
    assert g.summary()["offset_m"] == -9.0
    with pytest.raises(track.ParameterError):
        track.compute_green_function(EI, M, K, C, 30.0, 5e-5, TOL, offset_m=math.nan)


# ------------------------------------------------------------------------------------------
# (e) convolutions and their coupling


@functools.lru_cache(maxsize=None)
def _convs(dt_s: float = 2.7e-4, speed_kmh: float = 80.0):
    g = own(speed_kmh, dt_s)
    big_l = g.n_samples - 2
    mine = convolution.build(g.g_m_per_ns, dt_s, big_l, "sqrt", "recursive", 1e-10)
    direct = convolution.build(g.g_m_per_ns, dt_s, big_l, "sqrt", "direct")
    return big_l, mine, direct


def _production_cross(offset_m: float, dt_s: float = 2.7e-4, speed_kmh: float = 80.0):
    """The cross pair's convolution as a run builds it (simulation.cross_convolution, the
    fit to run.convolution_tolerance = 1e-10 of the wheel's own largest weight), over the
    whole history of the Green's function (a run longer than it), with every pair kept."""
    params = resolve(
        "paper",
        {"run.speed_kmh": speed_kmh, "run.dt_s": dt_s, "run.convolution_tolerance": 1e-10},
    )
    big_l, _, direct = _convs(dt_s, speed_kmh)
    green = simulation.green_for(params, offset_m=offset_m)
    return simulation.cross_convolution(params, green, 10 * big_l, direct, 0.0)


def _slowest_wave_arrival_s(offset_m: float) -> float:
    """|d| / (2 sqrt(a w0)): the bending wave at the foundation's cut-on frequency
    w0 = sqrt(k/m - (c/2m)^2), the slowest that propagates, arrives at d (group velocity
    2 sqrt(a w), a = sqrt(EI/m))."""
    w0 = math.sqrt(K / M - (C / (2 * M)) ** 2)
    return abs(offset_m) / (2 * math.sqrt(A * w0))


@pytest.mark.parametrize("offset_m", [1.8, -1.8, 9.0, -9.0])
def test_recursive_cross_convolution_meets_the_tolerance(offset_m):
    """The run's cross convolution keeps the chirp in the head and fits the tail to 1e-10
    of the largest self weight, on every weight of the history."""
    big_l, mine, direct = _convs()
    g = cross(80.0, 2.7e-4, offset_m)
    rec, ratio = _production_cross(offset_m)
    assert rec.method == "recursive" and rec.n_terms > 0 and ratio > 1e-3
    assert rec.history_steps == big_l
    assert rec.head.size >= _slowest_wave_arrival_s(offset_m) / 2.7e-4
    exact = np.asarray(g.hat_weights_m_per_n[: big_l + 1])
    largest_own = float(np.max(np.abs(convolution.all_weights(direct))))
    assert np.max(np.abs(convolution.all_weights(rec) - exact)) <= 1e-10 * largest_own * (1 + 1e-9)
    # build() on the GreenFunction takes the same exact weights
    plain = convolution.build(g, 2.7e-4, big_l, "trapezoid", "direct")
    np.testing.assert_array_equal(convolution.all_weights(plain), exact)
    # the tail summed to infinity from its geometric series: the steady deflection at d
    assert abs(convolution.weight_sum(rec) - steady(offset_m, 80.0)) <= 1e-8 * steady(0.0, 80.0)


def test_coupling_ratios():
    """The L1 ratio (default) bounds the dynamic coupling and stays large far out: the beam's
    bending waves outrun the load, the shorter the faster, so at 80 km/h it is ~0.3 at 1.8 m
    and ~0.09 at 9 m, falling with |d|. The "sum" ratio is the static one, the closed form's
    w(d)/w(0) (the tail summed to infinity from its geometric series): ~1e-2 at 1.8 m
    behind, ~1e-4 ahead, < 1e-5 at 9 m."""
    big_l, mine, direct = _convs()
    assert convolution.coupling_ratio(direct, direct) == 1.0
    assert 1.0 <= convolution.coupling_ratio(mine, direct) < 1.0 + 1e-8
    l1 = {}
    for d in (1.8, -1.8, 9.0, -9.0, 10.8, -10.8):
        g = cross(80.0, 2.7e-4, d)
        rec, ratio = _production_cross(d)
        l1[d] = convolution.coupling_ratio(rec, direct)
        assert ratio == pytest.approx(l1[d], rel=1e-6)
        # the fitted tail, evaluated over the history and bounded beyond, against the exact
        # weights: the same to the fit's error (1e-10 of the largest self weight a weight)
        by_weights = convolution.coupling_ratio(g, direct)
        assert l1[d] == pytest.approx(by_weights, rel=1e-6)
        # the static ratio, to the self weights' quadrature error O((w0 dt)^2), 1.5e-3 here
        static = convolution.coupling_ratio(rec, mine, "sum")
        exact = abs(steady(d, 80.0)) / steady(0.0, 80.0)
        assert static == pytest.approx(exact, rel=3e-3, abs=1e-9)
        assert static < l1[d]
    assert 0.2 < l1[1.8] < 0.5 and 0.2 < l1[-1.8] < 0.5
    assert 0.05 < l1[9.0] < 0.15 and 0.05 < l1[-9.0] < 0.15
    for sign in (1.0, -1.0):
        assert l1[1.8 * sign] > l1[9.0 * sign] > l1[10.8 * sign]
    behind = convolution.coupling_ratio(cross(80.0, 2.7e-4, -1.8), direct, "sum")
    assert 5e-3 < behind < 2e-2
    assert convolution.coupling_ratio(cross(80.0, 2.7e-4, 1.8), direct, "sum") < 1e-3
    assert convolution.coupling_ratio(cross(80.0, 2.7e-4, 9.0), direct, "sum") < 1e-5
    with pytest.raises(ValueError):
        convolution.coupling_ratio(direct, direct, "max")
