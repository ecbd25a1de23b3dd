"""A vehicle's metrics, streamed as the kernel steps, against the same run's stored series.

A sweep keeps no full-rate series of a vehicle: the kernel holds a block of its steps'
outputs at a time and streams them into its sums, its contact losses and the anti-alias
filter of every car body output (``kernel._vehicle_sink``). Here the same run is also kept
whole (a run with its series) and summarised from that series by the series path, which
shares nothing with the streamed one but the four-partial order of the sums of squares:
``metrics.summarize`` (scipy's ``resample_poly``, a second pass for the variance), numpy's
extremes, means and transitions, and ``metrics.contact_losses`` over the whole arrays.
The two agree bit for bit where the sums run in the same order, to rounding elsewhere.

The results do not depend on the block's width (a block of two steps, of seven, the default,
the whole run), and a run without its series holds no array as long as the run but its
inputs and the decimated filter output.
"""

import math

import numpy as np
import pytest

from frictionride import kernel, metrics, simulation, vehicle
from frictionride.parameters import resolve

# from the filtered acceleration (the kernel's taps in their order, scipy's in its own) and
# the variance (two running sums against a second pass): to rounding
SPECTRAL = ("hf_energy_fraction", "peak_frequency_hz", "a_wb_rms_ms2", "sperling_wz")
LOSS = {"irregularity.rms_mm": 20.0, "irregularity.wavelength_min_m": 0.5, "run.speed_kmh": 120.0}

CASES = {
    "bogie-stick-slip": ("bogie", {"run.distance_m": 60.0, "static_friction_kn": 1.5}),
    "bogie-hertz-loss-lenoir": (
        "bogie",
        {"run.distance_m": 40.0, "contact.law": "hertz", "vehicle.friction_law": "lenoir", **LOSS},
    ),
    "bogie-linear-loss": ("bogie", {"run.distance_m": 40.0, **LOSS}),
    "bogie-no-lead-in": (
        "bogie",
        {"run.distance_m": 40.0, "run.lead_in_m": 0.0, "static_friction_kn": 2.0},
    ),
    "bogie-13000-hz": ("bogie", {"run.distance_m": 40.0, "run.dt_s": 1.0 / 13000.0}),
    "bogie-1700-hz": (
        "bogie",
        {"run.distance_m": 40.0, "run.dt_s": 1.0 / 1700.0, "run.speed_kmh": 60.0},
    ),
    "wagon-stribeck": (
        "wagon",
        {
            "run.distance_m": 30.0,
            "vehicle.friction_law": "stribeck",
            "static_friction_kn": 1.0,
            "run.speed_kmh": 120.0,
        },
    ),
}


def _inputs(preset, overrides):
    params = resolve(preset, overrides)
    grid = simulation.time_grid(params)
    green = simulation.green_for(params)
    conv = simulation.convolution_for(params, green, grid.n_steps)
    positions = vehicle.wheel_positions_m(params)
    coupling = simulation.coupling_for(params, grid.n_steps, positions, green, conv)
    profile = simulation.profile_for(params)
    r, slope = simulation.wheel_profiles(params, grid, profile, positions)
    return params, grid, coupling, r, slope, profile


def _run(inputs, series=None, block_steps=None):
    params, grid, coupling, r, slope, profile = inputs
    (summary,) = simulation.run_vehicle_group(
        [params], grid, coupling, r, slope, profile, {}, {}, series=series, block_steps=block_steps
    )
    return summary


def _from_series(params, grid, series):
    """The summary's metrics from the whole run's series, by the series path."""
    model = series["model"]
    n_lead = grid.n_lead
    section = slice(n_lead, None)
    acc, dq, stick = series["acc"], series["dq"], series["stick"]
    out = {}
    for o, (name, _) in enumerate(model.outputs):
        m = metrics.summarize(
            ac=acc[o],
            stick=stick[0],
            dq=dq[0],
            dt_s=grid.dt_s,
            distance_m=params["run.distance_m"],
            static_load_n=model.contacts[0].static_load_n,
            n_lead=n_lead,
            hf_cutoff_hz=params.speed_ms / params["irregularity.wavelength_min_m"],
            wb_weighting=params["comfort.wb_weighting"],
            a2_correction=float(series["a2"][o]),
        )
        keys = ("a_eff_ms2", "a_max_ms2", *SPECTRAL) if o == 0 else simulation._OUTPUT_METRICS
        for key in keys:
            out[key if o == 0 else simulation._output_key(key, name)] = m[key]
    stuck = stick[:, section].astype(bool)
    out["stick_fraction"] = float(stuck.mean(axis=1).mean())
    out["slip_events"] = int(np.sum(stuck[:, :-1] & ~stuck[:, 1:]))
    for e in range(stuck.shape[0]):
        out[f"stick_fraction_{e + 1}"] = float(stuck[e].mean())
    gaps = np.array(
        [
            series["gap"][i, section] if c.law == "hertz" else c.static_load_n + dq[i, section]
            for i, c in enumerate(model.contacts)
        ]
    )
    wheels, (steps, time, events) = metrics.contact_losses(gaps)
    out["contact_loss_steps"] = steps
    out["contact_loss_time_s"] = time * grid.dt_s
    out["contact_loss_events"] = events
    out["dq_min_n"] = float(dq[:, section].min())
    out["dq_max_n"] = float(dq[:, section].max())
    for i in range(len(model.contacts)):
        out[f"dq_min_n_{i + 1}"] = float(dq[i, section].min())
        out[f"dq_max_n_{i + 1}"] = float(dq[i, section].max())
        out[f"dq_rms_n_{i + 1}"] = float(np.sqrt(np.mean(dq[i, section] ** 2)))
        out[f"contact_loss_time_s_{i + 1}"] = wheels[i][0] * grid.dt_s
    return out


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    inputs = _inputs(*CASES[request.param])
    series = {}
    summary = _run(inputs, series=series)
    return request.param, inputs, series, summary


def test_a_vehicles_streamed_metrics_are_its_series_metrics(case):
    name, (params, grid, *_), series, summary = case
    reference = _from_series(params, grid, series)
    for key, want in reference.items():
        got = summary[key]
        if isinstance(want, float) and math.isnan(want):
            assert math.isnan(got), (name, key, got)
        elif any(key.startswith(k) for k in SPECTRAL):
            assert got == pytest.approx(want, rel=1e-9, abs=1e-15), (name, key)
        elif key.startswith("dq_rms_n"):  # four partial sums against numpy's pairwise sum
            assert got == pytest.approx(want, rel=1e-13), (name, key)
        else:
            assert got == want, (name, key, got, want)


def test_the_vehicle_cases_reach_what_they_are_for(case):
    name, _, _, summary = case
    if "stick-slip" in name or "stribeck" in name:
        assert 0.05 < summary["stick_fraction"] < 0.95 and summary["slip_events"] > 5
    if "loss" in name:
        assert summary["contact_loss_events"] > 0
        # the wheels lose contact at different times: the vehicle's is not one wheel's
        times = [v for k, v in summary.items() if k.startswith("contact_loss_time_s_")]
        assert len(times) >= 2 and min(times) > 0.0
        assert summary["contact_loss_time_s"] > max(times)


@pytest.mark.parametrize("name", ["bogie-hertz-loss-lenoir", "wagon-stribeck", "bogie-1700-hz"])
def test_a_vehicles_metrics_do_not_depend_on_the_block(name):
    inputs = _inputs(*CASES[name])
    whole = _run(inputs, series={})
    n_all = inputs[1].n_steps + 1
    for block in (2, 7, n_all - 1, None):
        got = _run(inputs, block_steps=block)
        assert got.keys() == whole.keys()
        for key, want in whole.items():
            same = got[key] == want or (
                isinstance(want, float) and math.isnan(want) and math.isnan(got[key])
            )
            assert same, (name, block, key, got[key], want)


def test_a_vehicle_run_holds_no_array_as_long_as_the_run(monkeypatch):
    """Without its series, nothing the kernel is given is as long as the run but the profile
    under the wheels (its input); the filter's output is one sample in ``down``."""
    inputs = _inputs("wagon", {"run.distance_m": 200.0})
    n_all = inputs[1].n_steps + 1
    assert n_all > 4 * simulation.VEHICLE_BLOCK_STEPS
    seen = []
    real = kernel.run_vehicle_lanes

    def spy(*args):
        seen.append([a.shape for a in args if isinstance(a, np.ndarray)])
        return real(*args)

    monkeypatch.setattr(kernel, "run_vehicle_lanes", spy)
    _run(inputs)
    (shapes,) = seen
    long = [s for s in shapes if max(s, default=0) >= n_all // 4]
    fir, down = simulation.streamed_filter(inputs[0], inputs[1])
    assert down >= 8
    # the profile under the wheels, and the decimated filter output of every output
    assert long == [(len(inputs[3]), n_all)]
    assert max(max(s, default=0) for s in shapes if s != long[0]) <= max(
        simulation.VEHICLE_BLOCK_STEPS, -(-n_all // down)
    )
