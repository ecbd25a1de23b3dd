"""Numerics away from the paper's settings: the recursive tail at any time step and speed,
convergence in the time step, refusals of a fit that misses its tolerance."""

import numpy as np
import pytest

import frictionride
from frictionride import convergence, convolution, simulation
from frictionride.errors import ParameterError

PAPER_DT = 5e-5


def _direct_weights(params, green):
    """c_1..c_L of the direct sum, straight from the quadrature."""
    length = green.g_m_per_ns.size - 2
    _, krev = convolution.weights(
        green.g_m_per_ns, params["run.dt_s"], length, params["run.convolution_quadrature"]
    )
    return krev[::-1]


# (dt as a multiple of the paper's, speed km/h, tolerance): the paper's dt / 16 to the stability
# limit (12.4 x: dt sqrt((kH + ko)/Mw) = 1), 1 km/h to 0.9 of the critical speed (1430.8 km/h),
# and both ends of run.convolution_tolerance's range
CASES = [
    (1 / 16, 60.0, 1e-10),
    (1 / 8, 1000.0, 1e-10),  # the first attempt misses here: a coarser grid is needed
    (1 / 4, 200.0, 1e-10),
    (1 / 2, 1287.0, 1e-10),
    (1.0, 600.0, 1e-10),
    (1.0, 1287.0, 1e-4),
    (2.0, 600.0, 1e-10),
    (4.0, 1.0, 1e-10),
    (12.4, 1287.0, 1e-10),
]


@pytest.mark.parametrize("factor,speed_kmh,tolerance", CASES)
def test_recursive_tail_meets_its_tolerance_at_any_step_and_speed(factor, speed_kmh, tolerance):
    """The tail the kernel is given, evaluated term by term, against every weight of the direct
    sum: within the tolerance, and the error the run records is the one measured here."""
    params = frictionride.resolve(
        "paper",
        {
            "run.dt_s": PAPER_DT * factor,
            "run.speed_kmh": speed_kmh,
            "run.convolution_tolerance": tolerance,
        },
    )
    green = simulation.green_for(params)
    conv = simulation.convolution_for(params, green, 10**9)
    assert conv.method == "recursive"
    c = _direct_weights(params, green)
    head = conv.head.size
    np.testing.assert_array_equal(conv.head, c[:head][::-1])
    j = np.arange(c.size - head)
    tail = (conv.residues[None, :] * conv.poles[None, :] ** j[:, None]).sum(axis=1).real
    err = np.max(np.abs(tail - c[head:])) / np.max(np.abs(c))
    assert err <= tolerance
    assert np.all(np.abs(conv.poles) < 1.0)
    # past the cut the true weights end and the recursion goes on: what the terms add there,
    # summed to infinity (|z|^j falls monotonically), relative to the whole history
    r = np.abs(conv.poles)
    beyond = np.sum(np.abs(conv.residues) * r**j.size / (1 - r)) / np.sum(np.abs(c))
    assert beyond <= tolerance
    assert max(err, beyond) == pytest.approx(conv.fit_error, rel=1e-6)


def test_a_fit_that_misses_its_tolerance_is_refused_before_any_run(monkeypatch, tmp_path):
    """A tail worse than run.convolution_tolerance is an error naming the keys, from simulate
    and from a sweep, which then writes nothing."""
    real = convolution._fit_cached

    def poor(c, rel_tol, beyond_tol):
        head, z, a, err, k = real(c, rel_tol, beyond_tol)
        return head, z[:-1], a[:-1], 1e-6, k  # a dropped term, and its honest error

    monkeypatch.setattr(convolution, "_fit_cached", poor)
    over = {"run.speed_kmh": 120.0, "run.distance_m": 5.0, "run.lead_in_m": 0.0}
    with pytest.raises(ParameterError) as info:
        frictionride.simulate("paper", over)
    assert info.value.key == "run.convolution_tolerance"
    assert "run.dt_s = 5e-05" in str(info.value) and "run.speed_kmh = 120" in str(info.value)
    from frictionride import spec, sweep

    s = spec.parse({"name": "miss", "set": over, "axes": {"static_friction_kn": [1.0, 2.0]}})
    out = tmp_path / "out"
    with pytest.raises(ParameterError) as info:
        sweep.run_sweep(s, out, jobs=1, progress=False)
    assert info.value.key == "run.convolution_tolerance"
    assert not out.exists()


def test_the_fit_error_is_recorded_in_every_summary():
    run = frictionride.simulate(
        "paper",
        {"run.speed_kmh": 120.0, "run.distance_m": 5.0, "run.dt_s": PAPER_DT / 2},
        series=False,
    )
    s = run.summary
    assert s["convolution_method"] == "recursive"
    assert 0 < s["fit_error"] <= 1e-10
    assert s["exact_steps"] == 16 and s["fit_decimation"] == 2  # the paper's head in time
    assert s["exponential_terms"] > 0
    assert s["green_cut_time_s"] == pytest.approx(np.log(1e10) / (54.821e3 / (2 * 268.0)))


# ------------------------------------------------------------------------------------------
# convergence in dt

#: a deterministic 20 m stretch at 80 km/h: locked (Fs far above anything the track
#: asks), free (no friction), and stick-slip at the paper's 2.6 kN (a quarter of it stuck,
#: several breakaways and joins)
CONVERGENCE_CASES = {
    "locked": {"static_friction_kn": 1e9},
    "no friction": {"vehicle.friction": False},
    "stick-slip": {"static_friction_kn": 2.6},
}
_BASE = {"run.speed_kmh": 80.0, "run.distance_m": 20.0, "irregularity.seed": 3}


@pytest.fixture(scope="module", params=list(CONVERGENCE_CASES))
def study(request):
    return request.param, convergence.study("paper", {**_BASE, **CONVERGENCE_CASES[request.param]})


def test_default_method_is_second_order_in_dt(study):
    """Observed order of z_c, dQ (largest difference over the shared times) and a_eff from
    successive halvings of dt, paper x 2 ... paper / 8: between 1.8 and 2.2 for each."""
    name, table = study
    assert set(table["convolution_method"]) == {"recursive"}
    for column in ("order_zc", "order_dq", "order_a_eff"):
        orders = table[column].dropna().to_numpy()
        assert orders.size == 3
        assert np.all((orders > 1.8) & (orders < 2.2)), (name, column, orders)
    if name == "stick-slip":
        assert 0.1 < table["stick_fraction"].iloc[-1] < 0.9


@pytest.mark.parametrize("factor", convergence.DEFAULT_FACTORS)
def test_recursive_and_direct_agree_at_every_dt_on_the_linear_case(factor):
    over = {
        **_BASE,
        **CONVERGENCE_CASES["locked"],
        "run.lead_in_m": 0.0,
        "run.dt_s": PAPER_DT * factor,
    }
    runs = [
        frictionride.simulate("paper", {**over, "run.convolution": m}).series
        for m in ("recursive", "direct")
    ]
    for column in ("zc_m", "dq_n", "ac_ms2"):
        a, b = (r[column].to_numpy() for r in runs)
        assert np.max(np.abs(a - b)) / np.max(np.abs(b)) < 1e-9, column
