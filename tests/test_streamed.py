"""The metrics a sweep takes as the kernel steps against the same run's stored series.

A sweep keeps no full-rate series: the kernel sums the section (:data:`kernel.STATS_FIELDS`)
and filters the car body acceleration down to its working rate as it steps. Here every run
is also recorded whole (``run_kernel``'s series) and summarised from that series by the
series path, whose resampling is scipy's ``resample_poly``: the two must agree, bit for bit
where the sums are taken in the same order, to rounding where they are not.
"""

import math

import numpy as np
import pytest
import scipy.signal

from frictionride import comfort, kernel, metrics, resolve, simulation

# the metrics of the filtered acceleration: the kernel's filter sums each output's taps in
# their order, scipy's upfirdn in its own, so these agree to rounding, not bit for bit; and
# the high-frequency share's mean square about the mean comes from two running sums instead
# of a second pass over the series
SPECTRAL = ("hf_energy_fraction", "peak_frequency_hz", "a_wb_rms_ms2", "sperling_wz")

CASES = {
    # stick-slip at the paper's point, with a lead-in
    "stick-slip": {"run.distance_m": 120.0, "static_friction_kn": 2.6},
    # locked: linear
    "locked": {"run.distance_m": 80.0, "run.speed_kmh": 120.0, "static_friction_kn": 50.0},
    # free: no friction
    "free": {"run.distance_m": 80.0, "vehicle.friction": False},
    # Hertzian contact that loses contact, Lenoir friction
    "hertz-loss": {
        "run.distance_m": 60.0,
        "run.speed_kmh": 120.0,
        "contact.law": "hertz",
        "vehicle.friction_law": "lenoir",
        "irregularity.rms_mm": 20.0,
        "irregularity.wavelength_min_m": 0.5,
    },
    # linear contact going into tension: the linear loss of contact
    "linear-loss": {
        "run.distance_m": 60.0,
        "run.speed_kmh": 120.0,
        "irregularity.rms_mm": 20.0,
        "irregularity.wavelength_min_m": 0.5,
    },
    # no lead-in: the section starts with the run
    "no-lead-in": {"run.distance_m": 60.0, "run.lead_in_m": 0.0, "static_friction_kn": 1.5},
    # a rate that decimates by 13, and one that needs none (1700 Hz)
    "13000-hz": {"run.distance_m": 60.0, "run.dt_s": 1.0 / 13000.0},
    "1700-hz": {"run.distance_m": 60.0, "run.dt_s": 1.0 / 1700.0, "run.speed_kmh": 60.0},
}


def _both(overrides):
    """(streamed summary, series summary, params, grid, series)."""
    params = resolve("paper", overrides)
    result = simulation.simulate(params.to_dict(), series=False)
    grid = simulation.time_grid(params)
    green = simulation.green_for(params)
    profile = simulation.profile_for(params)
    r, v0 = simulation.profile_samples(params, grid, profile)
    a2 = np.zeros(1)
    loss = np.zeros((1, 3))
    out = simulation.run_kernel(params, green, r, v0, n_lead=grid.n_lead, a2_out=a2, loss_out=loss)
    reference = metrics.summarize(
        ac=out[kernel.AC],
        stick=out[kernel.STICK],
        dq=out[kernel.DQ],
        dt_s=grid.dt_s,
        distance_m=params["run.distance_m"],
        static_load_n=params.static_load_n,
        n_lead=grid.n_lead,
        hf_cutoff_hz=params.speed_ms / params["irregularity.wavelength_min_m"],
        wb_weighting=params["comfort.wb_weighting"],
        a2_correction=float(a2[0]),
        contact_loss=(float(loss[0, 0]), int(loss[0, 1]))
        if params["contact.law"] == "hertz"
        else None,
    )
    return result.summary, reference, params, grid, out


@pytest.fixture(scope="module", params=sorted(CASES))
def both(request):
    return request.param, _both(CASES[request.param])


def test_streamed_metrics_are_the_series_metrics(both):
    name, (streamed, reference, *_rest) = both
    for key, want in reference.items():
        got = streamed[key]
        if key in SPECTRAL and not math.isnan(want):
            assert got == pytest.approx(want, rel=1e-9, abs=1e-15), key
        elif isinstance(want, float) and math.isnan(want):
            assert math.isnan(got), key
        else:
            assert got == want, (name, key, got, want)


def test_the_cases_reach_what_they_are_for():
    """The cases above exercise what they name (else a path would go untested)."""
    summaries = {
        name: _both(o)[0]
        for name, o in CASES.items()
        if name in ("stick-slip", "locked", "hertz-loss", "linear-loss")
    }
    assert 0.1 < summaries["stick-slip"]["stick_fraction"] < 0.9
    assert summaries["stick-slip"]["slip_events"] > 5
    assert summaries["locked"]["stick_fraction"] == 1.0
    assert summaries["hertz-loss"]["contact_loss_events"] > 0
    assert summaries["linear-loss"]["contact_loss_events"] > 0


def test_the_kernels_filter_is_scipys_resample_poly(both):
    """The filtered acceleration the kernel streams, finished at the ends, against
    scipy.signal.resample_poly (padtype "line") of the same run's full-rate acceleration."""
    name, (_, _, params, grid, out) = both
    fs = 1.0 / grid.dt_s
    fir, down = simulation.streamed_filter(params, grid)
    lane = np.array([simulation.lane_vehicle(params)])
    r, v0 = simulation.profile_samples(params, grid, simulation.profile_for(params))
    conv = simulation.convolution_for(params, simulation.green_for(params), grid.n_steps)
    n = grid.n_steps + 1
    dec = np.empty((1, -(-n // down)))
    stats = np.empty((1, kernel.N_STATS))
    kernel.run_lanes(
        conv.head,
        conv.c0,
        conv.poles,
        conv.residues,
        r,
        v0,
        0.0,
        lane,
        grid.dt_s,
        grid.n_lead,
        np.empty((1, 0)),
        np.empty((1, 0), np.uint8),
        np.empty((1, 0)),
        np.zeros(1),
        np.zeros((1, 3)),
        np.empty((kernel.N_SERIES, 0)),
        fir,
        down,
        dec,
        stats,
        np.zeros((1, kernel.N_COUNTS)),
    )
    ac = out[kernel.AC]
    if down == 1:
        np.testing.assert_array_equal(dec[0], ac)  # the full-rate acceleration itself
        return
    got, fs_work = comfort.finish_streamed(dec[0], fs, n, 0.0, float(stats[0, kernel.S_LAST]))
    up, down_, want_rate = comfort.working_rate(fs)
    want = scipy.signal.resample_poly(
        ac, up, down_, window=comfort.resampling_filter(fs), padtype="line"
    )
    assert fs_work == want_rate and got.size == want.size
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))


def test_the_section_sums_are_the_series_sums(both):
    """Section.of_kernel against Section.of_series: the sums in the same order (the same
    bits), the counts and extremes exact, the mean square about the mean to rounding."""
    name, (_, _, params, grid, out) = both
    lead = grid.n_lead
    want = metrics.Section.of_series(
        out[kernel.AC][lead:], out[kernel.STICK][lead:], out[kernel.DQ][lead:], params.static_load_n
    )
    fir, down = simulation.streamed_filter(params, grid)
    lane = np.array([simulation.lane_vehicle(params)])
    r, v0 = simulation.profile_samples(params, grid, simulation.profile_for(params))
    conv = simulation.convolution_for(params, simulation.green_for(params), grid.n_steps)
    stats = np.empty((1, kernel.N_STATS))
    kernel.run_lanes(
        conv.head,
        conv.c0,
        conv.poles,
        conv.residues,
        r,
        v0,
        0.0,
        lane,
        grid.dt_s,
        lead,
        np.empty((1, 0)),
        np.empty((1, 0), np.uint8),
        np.empty((1, 0)),
        np.zeros(1),
        np.zeros((1, 3)),
        np.empty((kernel.N_SERIES, 0)),
        fir,
        down,
        np.empty((1, 0)),
        stats,
        np.zeros((1, kernel.N_COUNTS)),
    )
    got = metrics.Section.of_kernel(stats[0], grid.n_steps + 1 - lead)
    for field in (
        "n",
        "sum_sq",
        "ac_first",
        "ac_last",
        "a_max",
        "stick_steps",
        "slip_events",
        "dq_min_n",
        "dq_max_n",
        "loss_steps",
        "loss_time_steps",
        "loss_events",
    ):
        assert getattr(got, field) == getattr(want, field), (name, field)
    assert got.variance == pytest.approx(want.variance, rel=1e-12)


@pytest.mark.parametrize("n_section", [1, 2, 3, 4, 5, 6, 7, 9])
def test_short_sections_sum_their_last_samples_in_order(n_section):
    """Sections of every length modulo 4 (the partial sums' remainder) and shorter than
    the filter: the kernel's sums against the series' (same order, same bits). (Their mean
    square about the mean is not compared: from two running sums it cancels for a few
    samples far from zero, and the metrics take sections under 8 samples at full rate, where
    it is not used.)"""
    params = resolve(
        "paper", {"run.distance_m": 2.0, "run.lead_in_m": 0.0, "static_friction_kn": 1.0}
    )
    grid = simulation.time_grid(params)
    r, v0 = simulation.profile_samples(params, grid, simulation.profile_for(params))
    conv = simulation.convolution_for(params, simulation.green_for(params), grid.n_steps)
    lead = grid.n_steps + 1 - n_section
    out = simulation.run_kernel(params, simulation.green_for(params), r, v0, n_lead=lead)
    stats = np.empty((1, kernel.N_STATS))
    kernel.run_lanes(
        conv.head,
        conv.c0,
        conv.poles,
        conv.residues,
        r,
        v0,
        0.0,
        np.array([simulation.lane_vehicle(params)]),
        grid.dt_s,
        lead,
        np.empty((1, 0)),
        np.empty((1, 0), np.uint8),
        np.empty((1, 0)),
        np.zeros(1),
        np.zeros((1, 3)),
        np.empty((kernel.N_SERIES, 0)),
        np.ones(1),
        1,
        np.empty((1, 0)),
        stats,
        np.zeros((1, kernel.N_COUNTS)),
    )
    got = metrics.Section.of_kernel(stats[0], n_section)
    want = metrics.Section.of_series(
        out[kernel.AC][lead:], out[kernel.STICK][lead:], out[kernel.DQ][lead:], params.static_load_n
    )
    assert got.sum_sq == want.sum_sq and got.ac_first == want.ac_first
    assert got.ac_last == want.ac_last and got.a_max == want.a_max
    assert got.stick_steps == want.stick_steps and got.slip_events == want.slip_events


def test_a_run_that_blows_up_has_nan_metrics():
    """An unstable run (a time step beyond its limit, forced past the rules) is NaN or
    infinite: the streamed metrics say so rather than give numbers."""
    params = resolve("paper", {"run.distance_m": 20.0})
    grid = simulation.time_grid(params)
    r, v0 = simulation.profile_samples(params, grid, simulation.profile_for(params))
    conv = simulation.convolution_for(params, simulation.green_for(params), grid.n_steps)
    lane = np.array([simulation.lane_vehicle(params)])
    lane[0, kernel.LANE_FIELDS.index("kh")] *= 1e6  # far beyond the step's stability limit
    stats = np.empty((1, kernel.N_STATS))
    kernel.run_lanes(
        conv.head,
        conv.c0,
        conv.poles,
        conv.residues,
        r,
        v0,
        0.0,
        lane,
        grid.dt_s,
        grid.n_lead,
        np.empty((1, 0)),
        np.empty((1, 0), np.uint8),
        np.empty((1, 0)),
        np.zeros(1),
        np.zeros((1, 3)),
        np.empty((kernel.N_SERIES, 0)),
        np.ones(1),
        1,
        np.empty((1, 0)),
        stats,
        np.zeros((1, kernel.N_COUNTS)),
    )
    section = metrics.Section.of_kernel(stats[0], grid.n_steps + 1 - grid.n_lead)
    assert not section.finite
    assert math.isnan(section.a_max) and math.isnan(section.dq_min_n)
