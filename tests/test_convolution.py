"""Convolution weights and methods: quadratures against the Green's function's integral, the
recursive tail against the sampled weights, every method against the full history."""

import numpy as np
import pytest

import frictionride
from frictionride import convolution, kernel, simulation


@pytest.fixture(scope="module")
def green120():
    params = frictionride.resolve("paper", {"run.speed_kmh": 120.0})
    return params, simulation.green_for(params)


def _all_weights(conv):
    """c_0, c_1, ... of a direct convolution."""
    return np.concatenate([[conv.c0], conv.head[::-1]])


def _weight_sum_error(speed_kmh, dt_s, quadrature):
    params = frictionride.resolve("paper", {"run.speed_kmh": speed_kmh, "run.dt_s": dt_s})
    green = simulation.green_for(params)
    length = green.g_m_per_ns.size - 2
    c0, krev = convolution.weights(green.g_m_per_ns, dt_s, length, quadrature)
    return (c0 + krev.sum()) / green.integral_m_per_n - 1, green


def test_sqrt_weights_integrate_the_green_function_to_second_order():
    """A constant dQ of 1 N gives w = Sum c_m = Int g ds (the track module's integral carries
    the exact sqrt-start correction). With h = g/sqrt(s) linear per step the error is
    O((w0 dt)^2) with w0 = sqrt(k/m - sigma^2) ~ 500 rad/s: ~5e-5 at the paper's dt, and a
    quarter of it at dt/2."""
    e1, _ = _weight_sum_error(120.0, 5e-5, "sqrt")
    e2, _ = _weight_sum_error(120.0, 2.5e-5, "sqrt")
    assert abs(e1) < 1e-4
    assert 0.15 < e2 / e1 < 0.35


def test_trapezoid_weights_miss_the_sqrt_start():
    """The paper's eq. (13) is short by about -zeta(-1/2) g(dt) dt = 0.208 g(dt) dt, which
    shrinks only as dt^1.5."""
    e1, green = _weight_sum_error(120.0, 5e-5, "trapezoid")
    g1 = green.g_m_per_ns[1]
    assert e1 * green.integral_m_per_n == pytest.approx(-0.2079 * g1 * 5e-5, rel=0.05)
    e2, _ = _weight_sum_error(120.0, 2.5e-5, "trapezoid")
    assert e2 / e1 == pytest.approx(2**-1.5, rel=0.05)


def test_recursive_tail_reproduces_the_sampled_weights(green120):
    params, green = green120
    length = green.g_m_per_ns.size - 2
    rec = convolution.build(
        green.g_m_per_ns, params["run.dt_s"], length, "sqrt", "recursive", 1e-10
    )
    direct = convolution.build(green.g_m_per_ns, params["run.dt_s"], length, "sqrt", "direct")
    c = _all_weights(direct)
    head = rec.head.size
    assert head == convolution.EXACT_STEPS
    np.testing.assert_array_equal(rec.head, direct.head[-head:])
    j = np.arange(length - head)
    tail = (rec.residues[None, :] * rec.poles[None, :] ** j[:, None]).sum(axis=1).real
    err = np.max(np.abs(tail - c[head + 1 :])) / np.max(np.abs(c))
    assert err <= 1e-10
    assert err == pytest.approx(rec.fit_error, rel=1e-6)
    assert np.all(np.abs(rec.poles) < 1.0)
    # every term decays at least as fast as the Green's function's envelope exp(-sigma t)
    sigma = green.decay_rate_per_s
    assert np.all(np.abs(rec.poles) <= np.exp(-sigma * params["run.dt_s"]) * (1 + 1e-6))


@pytest.mark.parametrize("distance_m", [50.0, 500.0, 2000.0])
def test_work_per_step_is_constant_for_recursive_and_grows_for_full(distance_m):
    """The history terms each step touches: EXACT_STEPS + fitted terms whatever the run's
    length (O(n) a run), the decay length for direct, every past step for full (O(n^2))."""
    params = frictionride.resolve(
        "paper", {"run.speed_kmh": 120.0, "run.distance_m": distance_m, "run.lead_in_m": 0.0}
    )
    grid = simulation.time_grid(params)
    green = simulation.green_for(params)
    rec = simulation.convolution_for(params, green, grid.n_steps, method="recursive")
    assert rec.head.size + rec.n_terms <= convolution.EXACT_STEPS + convolution.MAX_TERMS
    direct = simulation.convolution_for(params, green, grid.n_steps, method="direct")
    assert direct.head.size == min(green.g_m_per_ns.size - 2, grid.n_steps)
    if distance_m <= 50.0:
        full_params = params.replace({"run.convolution": "full"})
        full = simulation.convolution_for(
            full_params, simulation.green_for(full_params), grid.n_steps
        )
        assert full.head.size == grid.n_steps


def _run(overrides, method):
    # no lead-in: the full history is O(n^2), and these runs compare methods from the start
    params = frictionride.resolve(
        "paper", {"run.lead_in_m": 0.0, **overrides, "run.convolution": method}
    )
    grid = simulation.time_grid(params)
    green = simulation.green_for(params)
    r, v0 = simulation.profile_samples(params, grid, simulation.profile_for(params))
    return simulation.run_kernel(params, green, r, v0)


@pytest.mark.parametrize("case", [{"static_friction_kn": 1e9}, {"vehicle.friction": False}])
@pytest.mark.parametrize("method,bound", [("recursive", 1e-8), ("direct", 1e-9)])
def test_linear_cases_match_the_full_history(case, method, bound):
    over = {"run.speed_kmh": 120.0, "run.distance_m": 20.0, **case}
    full = _run(over, "full")
    out = _run(over, method)
    for row in (kernel.DQ, kernel.AC):
        assert np.max(np.abs(out[row] - full[row])) / np.max(np.abs(full[row])) < bound


def test_stick_slip_effective_acceleration_matches_the_full_history():
    """Per run within 1e-3, on average within 2e-4: stick-slip runs are compared with loose,
    statistical bounds (docs/theory/measures.md, "Stick-slip sensitivity")."""
    rel = []
    for i, fs in enumerate((1.0, 2.0, 3.0, 4.5, 6.0, 8.0)):
        over = {
            "run.speed_kmh": 120.0,
            "run.distance_m": 15.0,
            "static_friction_kn": fs,
            "irregularity.seed": i,
        }
        a = [np.sqrt(np.mean(_run(over, m)[kernel.AC] ** 2)) for m in ("recursive", "full")]
        rel.append(a[0] / a[1] - 1)
    rel = np.abs(rel)
    assert rel.max() < 1e-3 and rel.mean() < 2e-4, rel


def test_sqrt_weights_moments_are_kept_per_length(monkeypatch):
    """A sweep's groups at one speed and step share their history length: the moments of
    the sqrt quadrature are made once for it, the weights bit for bit those made afresh,
    and a test's perturbation of the routed calls still reaches them."""
    from frictionride import arithmetic, convolution as conv

    calls = []
    real = conv._sqrt_moments

    def counted(j):
        calls.append(j.size)
        return real(j)

    monkeypatch.setattr(conv, "_sqrt_moments", counted)
    monkeypatch.setattr(conv, "_MOMENTS", {})
    g = np.sin(np.linspace(0.0, 3.0, 700)) * np.exp(-np.linspace(0.0, 5.0, 700))
    g[0] = 0.0
    first = conv.weights(g, 1e-4, 600, "sqrt")
    again = conv.weights(g * 2.0, 1e-4, 600, "sqrt")
    assert calls == [601]
    monkeypatch.setattr(conv, "_MOMENTS", {})
    fresh = conv.weights(g, 1e-4, 600, "sqrt")
    assert calls == [601, 601]
    assert first[0] == fresh[0] and np.array_equal(first[1], fresh[1])
    assert np.array_equal(again[1], 2.0 * first[1])
    monkeypatch.setattr(arithmetic, "perturbation", lambda name, value: value)
    conv.weights(g, 1e-4, 600, "sqrt")
    assert calls == [601, 601, 601]
