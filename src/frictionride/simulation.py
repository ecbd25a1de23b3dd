"""One run: parameters -> Green's function -> profile -> kernel -> metrics.

This module joins the rooms; it holds no equations of its own.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from . import (
    arithmetic,
    comfort,
    convolution,
    irregularity,
    kernel,
    layered,
    metrics,
    profile_file,
    track,
    vehicle as vehicles,
)
from .errors import ParameterError
from .parameters import (
    Parameters,
    chirp_end_s,
    resolve,
    track_decay_rate_per_s,
    track_values,
    uses_receptance,
)


@dataclass(frozen=True)
class RunResult:
    """What one run gives: ``summary`` (dict, keys with units) and ``series`` (DataFrame or
    None), with the resolved ``parameters``."""

    parameters: Parameters
    summary: dict
    series: Any = None


_NO_SERIES = np.empty((kernel.N_SERIES, 0))

#: below this the envelope exp(-sigma t) of g is no longer a normal double
_FULL_HISTORY_TOLERANCE = 1e-300


def green_for(
    params: Parameters, speed_ms: float | None = None, offset_m: float = 0.0
) -> track.GreenFunction | None:
    """The track's moving-frame Green's function for ``params`` (disk-cached); None for a
    rigid track. ``offset_m``: the deflection that far ahead of the impulse (the coupling
    between two wheels, :func:`coupling_for`).

    For ``run.convolution = full`` it is sampled over the whole run (up to where its
    envelope leaves the range of doubles), not cut at ``track.green_tolerance``.
    """
    if params["track.model"] == "rigid" and speed_ms is None:
        return None
    tolerance = params["track.green_tolerance"]
    if params["run.convolution"] == "full":
        sigma = track_decay_rate_per_s(params)
        duration = (time_grid(params).n_steps + 2) * params.dt_s
        tolerance = min(tolerance, max(math.exp(-sigma * duration), _FULL_HISTORY_TOLERANCE))
    if uses_receptance(params):
        return layered.compute_green_function(
            track_values(params),
            params.speed_ms if speed_ms is None else speed_ms,
            params.dt_s,
            tolerance,
            offset_m=offset_m,
        )
    return track.compute_green_function(
        params["track.bending_stiffness_nm2"],
        params["track.mass_per_length_kg_per_m"],
        params["track.foundation_stiffness_n_per_m2"],
        params["track.foundation_damping_ns_per_m2"],
        params.speed_ms if speed_ms is None else speed_ms,
        params.dt_s,
        tolerance,
        **({"offset_m": offset_m} if offset_m else {}),
    )


def profile_for(params: Parameters) -> irregularity.Profile:
    """The irregularity profile of ``params``: synthesised or read, then optionally rescaled
    to ``irregularity.rms_mm`` over the evaluated section."""
    # the time grid's last step can fall up to a step and a half past the run's length
    # (the lead-in and the section are each rounded to whole steps); the front wheel runs
    # the vehicle's length ahead of the rear one
    length = (
        params.total_length_m
        + 2 * params.speed_ms * params.dt_s
        + float(np.ptp(vehicles.wheel_positions_m(params)))
    )
    path = params["irregularity.profile_path"]
    if path is not None:
        prof = profile_file.read_profile(
            path, params.total_length_m, lead_in_m=params.lead_in_m, reach_m=length
        )
    else:
        prof = irregularity.synthesize(
            params.irregularity_amplitude_m_rad,
            params["irregularity.wavelength_min_m"],
            params["irregularity.wavelength_max_m"],
            params["irregularity.seed"],
            length,
        )
    rms_mm = params["irregularity.rms_mm"]
    if rms_mm is not None:
        prof = irregularity.rescaled_to_rms(
            prof, rms_mm * 1e-3, params.lead_in_m, params.total_length_m
        )
    return prof


@dataclass(frozen=True)
class TimeGrid:
    dt_s: float
    n_steps: int
    n_lead: int

    @property
    def t_s(self) -> np.ndarray:
        return np.arange(self.n_steps + 1) * self.dt_s

    @property
    def section(self) -> slice:
        return slice(self.n_lead, self.n_steps + 1)


def time_grid(params: Parameters) -> TimeGrid:
    step_m = params.speed_ms * params.dt_s
    # never half a step short: the auto lead-in is exactly the Wb filter's settling time
    n_lead = math.ceil(params.lead_in_m / step_m - 1e-9)
    n_steps = n_lead + max(int(round(params["run.distance_m"] / step_m)), 2)
    return TimeGrid(params.dt_s, n_steps, n_lead)


def profile_samples(params: Parameters, grid: TimeGrid, profile: irregularity.Profile):
    """``(r_m, v0_ms)``: the profile under the contact point at every step, and the start
    velocity V r'(0) of both bodies."""
    r = profile(grid.t_s * params.speed_ms)
    return np.ascontiguousarray(r, dtype=np.float64), params.speed_ms * float(profile.slope(0.0))


#: On the Timoshenko rail the recursive tail is asked for at least this many times the
#: rotation's ringing at the cut (:attr:`frictionride.layered.LayeredGreenFunction.ringing`).
RINGING_FIT_FACTOR = 10.0


def convolution_for(
    params: Parameters,
    green: track.GreenFunction,
    n_steps: int,
    history_steps: int | None = None,
    method: str | None = None,
    fit_scale: float = 1.0,
    min_head_steps: int = 0,
) -> convolution.Convolution:
    """The run's convolution (``run.convolution`` unless ``method``), the history cut at
    the Green's function's length; none at all on a rigid track. The recursive tail's fit
    meets ``run.convolution_tolerance`` times ``fit_scale`` of the largest weight (a cross
    function's is measured against the wheel's own: :func:`coupling_for`)."""
    if green is None:
        return convolution.rigid()
    available = green.g_m_per_ns.size - 2
    length = available if history_steps is None else min(history_steps, available)
    length = max(1, min(length, n_steps))
    tolerance = params["run.convolution_tolerance"] * fit_scale
    ringing = getattr(green, "ringing", math.nan)
    if getattr(green, "offset_m", 0.0) == 0.0:
        layered.check_ringing(green)  # a cross function's, against the wheel's own
    if ringing == ringing:
        # the Timoshenko rail's undamped rotation rings through the whole tail at about this
        # level of the largest weight, which no sum of decaying exponentials follows: the
        # fit is asked for no less (docs/theory/layered.md, "The Timoshenko rail")
        tolerance = max(tolerance, RINGING_FIT_FACTOR * ringing)
    try:
        # the Green's function itself: a cross function (offset_m != 0) brings its exact
        # hat weights, a wheel's own is taken by its samples
        return convolution.build(
            green,
            params.dt_s,
            length,
            params["run.convolution_quadrature"],
            method or params["run.convolution"],
            tolerance,
            n_steps,
            green.tolerance,
            min_head_steps=min_head_steps,
        )
    except convolution.ConvolutionFitError as exc:
        raise ParameterError(
            "run.convolution_tolerance",
            tolerance,
            f"cannot be met by the recursive convolution at run.dt_s = {params.dt_s:g} s "
            f"and run.speed_kmh = {params['run.speed_kmh']:g} on this track (best fit error "
            f"{exc.error:.3g}); use a larger tolerance or run.convolution = direct",
        ) from None


def lane_vehicle(params: Parameters) -> list[float]:
    """The kernel's vehicle row of ``params`` (:data:`kernel.LANE_FIELDS`, by name), SI."""
    from .parameters import FRICTION_LAWS

    lenoir_fs, lenoir_fk = params.lenoir_slopes_n_per_m
    row = {
        "mc": params["vehicle.carbody_mass_kg"],
        "mw": params["vehicle.wheel_mass_kg"],
        "ko": params["vehicle.suspension_stiffness_n_per_m"],
        "co": params["vehicle.suspension_damping_ns_per_m"],
        "fs": params.static_friction_n,
        "fk": params.kinetic_friction_n,
        "kh": params["vehicle.contact_stiffness_n_per_m"],
        "friction": 1.0 if params["vehicle.friction"] else 0.0,
        "law": float(FRICTION_LAWS.index(params["vehicle.friction_law"])),
        "lenoir_fs": lenoir_fs,
        "lenoir_fk": lenoir_fk,
        "stribeck_v": params["vehicle.stribeck_velocity_ms"],
        "stribeck_exp": params["vehicle.stribeck_exponent"],
        "hertz": 1.0 if params["contact.law"] == "hertz" else 0.0,
        "q0": params.static_load_n,
    }
    return [row[name] for name in kernel.LANE_FIELDS]


@dataclass(frozen=True)
class LaneOutputs:
    """What the lanes kernel gives of each lane (row): the last ``keep_steps`` steps of the
    car body acceleration ``ac`` (m/s^2), ``stick`` flags and ``dq`` (N); the switch
    correction ``a2`` (m^2/s^4 in units of dt); the loss of contact ``loss`` (3 values);
    the filtered acceleration ``dec``; the section's sums ``stats``
    (:data:`frictionride.kernel.STATS_FIELDS`); the steps whose Newton solves did not settle
    ``counts`` (:data:`frictionride.kernel.COUNT_FIELDS`). See
    :func:`frictionride.kernel.run_lanes`."""

    ac: np.ndarray
    stick: np.ndarray
    dq: np.ndarray
    a2: np.ndarray
    loss: np.ndarray
    dec: np.ndarray
    stats: np.ndarray
    counts: np.ndarray


def run_lanes(
    conv: convolution.Convolution,
    vehicle: np.ndarray,
    r_m: np.ndarray,
    v0_ms: float,
    dt_s: float,
    n_lead: int = 0,
    *,
    zr0_m: float = 0.0,
    keep_steps: int = 0,
    series: np.ndarray | None = None,
    fir: np.ndarray | None = None,
    down: int = 1,
    n_dec: int = 0,
) -> LaneOutputs:
    """The compiled lanes kernel (:func:`frictionride.kernel.run_lanes`) on the vehicle
    table ``vehicle`` (a row of :data:`~frictionride.kernel.LANE_FIELDS` per lane, as
    :func:`lane_vehicle` makes) over the profile ``r_m`` with the convolution ``conv``: the
    one place that unpacks a :class:`~frictionride.convolution.Convolution` and makes the
    kernel's output arrays, checking what the kernel takes on trust. ``series`` (N_SERIES x
    n+1, or 0 wide) receives every series of lane 0; ``fir``, ``down`` and ``n_dec`` the streamed
    filter and its outputs (:func:`streamed_filter`; none by default)."""
    vehicle = np.ascontiguousarray(vehicle, dtype=np.float64)
    r = np.ascontiguousarray(r_m, dtype=np.float64)
    if vehicle.ndim != 2 or vehicle.shape[1] != len(kernel.LANE_FIELDS):
        raise ValueError(
            f"vehicle must be a table of {len(kernel.LANE_FIELDS)} columns "
            f"(kernel.LANE_FIELDS), not of shape {vehicle.shape}"
        )
    if conv.poles.size > kernel.TERMS_CAP:
        raise ValueError(
            f"the kernel takes at most {kernel.TERMS_CAP} exponential terms, not {conv.poles.size}"
        )
    if r.ndim != 1 or r.size < 2 or not 0 <= n_lead < r.size or keep_steps > r.size:
        raise ValueError(
            f"a profile of at least 2 steps with 0 <= n_lead < its {r.size} "
            "steps and at most that many kept"
        )
    if series is not None and series.shape not in ((kernel.N_SERIES, r.size), (kernel.N_SERIES, 0)):
        raise ValueError(f"series must be of shape {(kernel.N_SERIES, r.size)} (or 0 wide: none)")
    n = vehicle.shape[0]
    out = LaneOutputs(
        np.empty((n, keep_steps)),
        np.empty((n, keep_steps), dtype=np.uint8),
        np.empty((n, keep_steps)),
        np.empty(n),
        np.empty((n, 3)),
        np.empty((n, n_dec)),
        np.empty((n, kernel.N_STATS)),
        np.empty((n, kernel.N_COUNTS)),
    )
    kernel.run_lanes(
        conv.head,
        float(conv.c0),
        conv.poles,
        conv.residues,
        r,
        float(v0_ms),
        float(zr0_m),
        vehicle,
        float(dt_s),
        int(n_lead),
        out.ac,
        out.stick,
        out.dq,
        out.a2,
        out.loss,
        _NO_SERIES if series is None else series,
        np.ones(1) if fir is None else fir,
        int(down),
        out.dec,
        out.stats,
        out.counts,
    )
    return out


def run_kernel(
    params: Parameters,
    green: track.GreenFunction,
    r_m: np.ndarray,
    v0_ms: float,
    history_steps: int | None = None,
    method: str | None = None,
    zr0_m: float = 0.0,
    conv: convolution.Convolution | None = None,
    n_lead: int = 0,
    a2_out: np.ndarray | None = None,
    loss_out: np.ndarray | None = None,
) -> np.ndarray:
    """Run the compiled kernel on one vehicle (one lane, the same code a sweep runs); returns
    the ``(len(kernel.SERIES), n + 1)`` series array.

    ``history_steps`` caps the convolution (default: the Green's function's truncation).
    ``zr0_m`` releases the car body from zc - zw = zr0_m instead of starting in equilibrium
    (for free-decay checks). ``conv`` is the run's convolution if already built.
    ``a2_out`` (an array of one) receives the switch correction of the car body's mean square
    over the steps after ``n_lead``, ``loss_out`` (an array of 1 x 3) the loss of contact
    under Hertzian contact (:func:`frictionride.kernel.run_lanes`).
    """
    n_steps = r_m.size - 1
    if conv is None:
        conv = convolution_for(params, green, n_steps, history_steps, method)
    out = np.empty((kernel.N_SERIES, n_steps + 1))
    lanes = run_lanes(
        conv, [lane_vehicle(params)], r_m, v0_ms, params.dt_s, n_lead, zr0_m=zr0_m, series=out
    )
    refuse_unsettled([params], lanes.counts)
    if a2_out is not None:
        a2_out[:] = lanes.a2
    if loss_out is not None:
        loss_out[:] = lanes.loss
    return out


def streamed_filter(params: Parameters, grid: "TimeGrid") -> tuple[np.ndarray, int]:
    """``(fir, down)``: the filter the kernel applies to the car body acceleration of a
    run with ``params`` as it steps (:func:`frictionride.comfort.streamed_filter`), or
    ``([1.0], 1)``, the full-rate acceleration, where the metrics need that: a section of
    fewer than 8 samples, a rate below the Wb weighting's, or a high-frequency cut-off
    V / wavelength_min beyond the band the working rate keeps."""
    fs = 1.0 / grid.dt_s
    hf_cutoff = params.speed_ms / params["irregularity.wavelength_min_m"]
    if (
        grid.n_steps + 1 - grid.n_lead < 8
        or fs < comfort.MIN_RATE_HZ
        or hf_cutoff >= comfort.KEPT_BAND_HZ
    ):
        return np.ones(1), 1
    return comfort.streamed_filter(fs)


def run_group(
    lane_params: list[Parameters],
    grid: "TimeGrid",
    conv: convolution.Convolution,
    r_m: np.ndarray,
    v0_ms: float,
    profile: irregularity.Profile,
    numerics: dict,
    profile_stats: dict | None = None,
    series: np.ndarray | None = None,
) -> list[dict]:
    """Run vehicles on one track and profile (one kernel call) and return each one's
    summary: the one pipeline of :func:`simulate` (a group of one) and of a sweep's groups.

    The runs share ``grid``, ``conv`` and the profile ``r_m`` (with ``v0_ms``); every lane's
    metrics come from what the kernel summed and filtered as it stepped, with no full-rate
    series kept (:func:`streamed_filter`). ``series`` (N_SERIES x n+1) receives every series
    of the first lane."""
    n_all = grid.n_steps + 1
    fir, down = streamed_filter(lane_params[0], grid)
    lanes = run_lanes(
        conv,
        [lane_vehicle(p) for p in lane_params],
        r_m,
        v0_ms,
        grid.dt_s,
        grid.n_lead,
        series=series,
        fir=fir,
        down=down,
        n_dec=-(-n_all // down),
    )
    refuse_unsettled(lane_params, lanes.counts)
    dec, stats, a2, loss = lanes.dec, lanes.stats, lanes.a2, lanes.loss
    if profile_stats is None:
        profile_stats = profile_summary(lane_params[0], profile)
    out = []
    for j, params in enumerate(lane_params):
        section = metrics.Section.of_kernel(stats[j], n_all - grid.n_lead)
        out.append(
            summary_of(
                params,
                grid,
                section,
                profile,
                numerics,
                profile_stats,
                float(a2[j]),
                loss[j],
                **streamed_signal(dec[j], grid, down, section),
            )
        )
    return out


def streamed_signal(dec: np.ndarray, grid: "TimeGrid", down: int, section: "metrics.Section"):
    """The keyword of :func:`metrics.summarize_section` that gives it a run's car body
    acceleration, from the kernel's streamed filter output ``dec`` (:func:`streamed_filter`,
    one sample in ``down``; the run at rest at its start): at the working rate
    (``resampled``), or the full-rate series itself where nothing was decimated (``ac``)."""
    if down > 1:
        fs = 1.0 / grid.dt_s
        n_all = grid.n_steps + 1
        return {"resampled": comfort.finish_streamed(dec, fs, n_all, 0.0, section.ac_last)}
    return {"ac": dec}


def _kn(force_n: float) -> float:
    # 12 significant digits: mu_s * (F / mu_s) gives back the F the user asked for
    return float(f"{force_n / 1e3:.12g}")


def profile_summary(params: Parameters, profile: irregularity.Profile) -> dict:
    """RMS and peak of the irregularity over the evaluated section (mm): the same for every
    run of a sweep group, so a group computes it once."""
    x0, x1 = params.lead_in_m, params.total_length_m
    return {
        "irregularity_rms_mm": profile.rms_m(x0, x1) * 1e3,
        "irregularity_peak_mm": profile.peak_m(x0, x1) * 1e3,
    }


def arithmetic_record() -> dict:
    """What this process computes a result's bits with, for every group file of a sweep
    (``arithmetic`` in its metadata): :func:`frictionride.arithmetic.fingerprint` and
    frictionride's algorithm versions (Green's function, cross Green's functions, the tail's
    fit; the layered track's Green's function, and the order of the vehicle kernel's sums,
    which the eighth on the Kelvin track never computes through). Two results with the same
    inputs and the same record have the same bits."""
    return {
        **arithmetic.fingerprint(),
        "algorithms": (
            f"green {track.ALGORITHM_VERSION}, cross {track.CROSS_ALGORITHM_VERSION}, "
            f"fit {convolution.FIT_VERSION}"
        ),
        "layered_algorithm": layered.ALGORITHM_VERSION,
        "vehicle_sums": kernel.VEHICLE_SUMS_VERSION,
    }


def numerics_summary(
    params: Parameters,
    grid: TimeGrid,
    green: track.GreenFunction | None,
    conv: convolution.Convolution,
) -> dict:
    """The numerics that produced a run, for its summary and its row: time step and steps,
    the evaluated section's place, the convolution (method, exact head, exponential terms,
    achieved fit error) and the Green's function's cut time."""
    return {
        "dt_s": grid.dt_s,
        # how the step was chosen: the accuracy run.dt_s = auto aimed at, NaN for a given step
        "dt_accuracy": params["run.accuracy"] if params["run.dt_s"] == "auto" else math.nan,
        "steps": grid.n_steps,
        "lead_in_steps": grid.n_lead,
        "section_start_m": grid.n_lead * grid.dt_s * params.speed_ms,
        "convolution_method": conv.method,
        "convolution_quadrature": params["run.convolution_quadrature"],
        "exact_steps": int(conv.head.size),
        "exponential_terms": conv.n_terms,
        "fit_error": conv.fit_error,
        "fit_decimation": conv.fit_decimation,
        "green_cut_time_s": green.truncation_time_s if green is not None else 0.0,
    }


def summary_of(
    params: Parameters,
    grid: TimeGrid,
    section: "metrics.Section",
    profile: irregularity.Profile,
    numerics: dict,
    profile_stats: dict | None = None,
    a2_correction: float = 0.0,
    loss: np.ndarray | None = None,
    *,
    resampled=None,
    ac: np.ndarray | None = None,
) -> dict:
    """The run's summary dict from its evaluated ``section`` (:class:`metrics.Section`)
    and its car body acceleration over the whole run, at the working rate (``resampled``,
    ``(y, fs_work_hz)``) or at full rate (``ac``); every metric is taken over the section,
    the Wb filter settling on the lead-in. ``numerics`` is :func:`numerics_summary`,
    ``profile_stats`` :func:`profile_summary` of the run's profile, if already known;
    ``a2_correction`` the kernel's switch correction of the section's mean square and
    ``loss`` its loss of contact (:func:`frictionride.kernel.run_lanes`; used under Hertzian
    contact)."""
    summary = {
        "speed_kmh": params["run.speed_kmh"],
        "static_friction_kn": _kn(params.static_friction_n),
        "kinetic_friction_kn": _kn(params.kinetic_friction_n),
        "seed": params["irregularity.seed"],
        "distance_m": params["run.distance_m"],
        "static_load_kn": _kn(params.static_load_n),
        "friction_law": params["vehicle.friction_law"],
        "contact_law": params["contact.law"],
        **numerics,
    }
    summary.update(
        metrics.summarize_section(
            section,
            n_all=grid.n_steps + 1,
            n_lead=grid.n_lead,
            dt_s=grid.dt_s,
            distance_m=params["run.distance_m"],
            a2_correction=a2_correction,
            hf_cutoff_hz=params.speed_ms / params["irregularity.wavelength_min_m"],
            wb_weighting=params["comfort.wb_weighting"],
            resampled=resampled,
            ac=ac,
            contact_loss=(float(loss[0]), int(loss[1]))
            if (loss is not None and params["contact.law"] == "hertz")
            else None,
        )
    )
    summary.update(profile_summary(params, profile) if profile_stats is None else profile_stats)
    return summary


def series_frame(grid: TimeGrid, params: Parameters, r_m: np.ndarray, out: np.ndarray):
    """The run's series as a DataFrame, columns with units."""
    import pandas as pd

    t = grid.t_s
    data = {"t_s": t, "x_m": t * params.speed_ms, "r_m": r_m}
    for i, name in enumerate(kernel.SERIES):
        data[name] = out[i]
    data["v_rel_ms"] = out[kernel.VC] - out[kernel.VW]
    data["stick"] = out[kernel.STICK] > 0.5
    return pd.DataFrame(data)


def simulate(
    preset: str | Mapping[str, Any] = "paper",
    overrides: Mapping[str, Any] | None = None,
    series: bool = True,
) -> RunResult:
    """Run the oscillator over the track once.

    ``preset`` names a parameter preset (``"paper"``) or is a full parameter mapping;
    ``overrides`` maps parameter keys to values (see :mod:`frictionride.parameters`).
    Returns a :class:`RunResult`; ``series=False`` skips building the DataFrame.
    """
    started = time.perf_counter()
    params = resolve(preset, overrides)
    if params["vehicle.layout"] != "eighth":
        summary, frame = simulate_vehicle(params, series)
        summary["elapsed_s"] = time.perf_counter() - started
        return RunResult(params, summary, frame)
    grid = time_grid(params)
    green = green_for(params)
    profile = profile_for(params)
    r, v0 = profile_samples(params, grid, profile)
    conv = convolution_for(params, green, grid.n_steps)
    out = np.empty((kernel.N_SERIES, grid.n_steps + 1 if series else 0))
    (summary,) = run_group(
        [params],
        grid,
        conv,
        r,
        v0,
        profile,
        numerics_summary(params, grid, green, conv),
        series=out,
    )
    frame = series_frame(grid, params, r, out) if series else None
    summary["elapsed_s"] = time.perf_counter() - started
    return RunResult(params, summary, frame)


def green_function(
    preset: str | Mapping[str, Any] = "paper", overrides: Mapping[str, Any] | None = None
):
    """The moving-frame Green's function at the contact point as a DataFrame
    (``t_s``, ``g_m_per_ns``); its summary is in ``frame.attrs["summary"]``.

    Speed 0 is allowed here (``run.speed_kmh = 0``): the fixed-point Green's function.
    """
    import pandas as pd

    overrides = dict(overrides or {})
    speed = overrides.get("run.speed_kmh")
    zero_speed = speed is not None and not isinstance(speed, bool) and _is_zero(speed)
    if zero_speed:
        overrides.pop("run.speed_kmh")
    params = resolve(preset, overrides)
    gf = green_for(params, speed_ms=0.0 if zero_speed else None)
    frame = pd.DataFrame({"t_s": gf.t_s, "g_m_per_ns": gf.g_m_per_ns})
    frame.attrs["summary"] = gf.summary()
    return frame


def _is_zero(value) -> bool:
    try:
        return float(value) == 0.0
    except (TypeError, ValueError):
        return False


# --------------------------------------------------------------------------------------------
# Vehicles with several wheels (vehicle.layout bogie, wagon): the same pipeline, in matrices


@dataclass(frozen=True)
class Coupling:
    """The beam under a vehicle's wheels: the convolution of every pair of wheels (i, j)
    whose coupling is kept (the deflection under wheel i from wheel j's force; i = j the
    wheel's own), and the pairs dropped with their coupling ratio
    (:func:`frictionride.convolution.coupling_ratio`), for the summary."""

    pairs: tuple[tuple[int, int], ...]
    convolutions: tuple[convolution.Convolution, ...]
    ratios: tuple[float, ...]
    dropped: tuple[tuple[int, int, float], ...]

    def kernel_arguments(self) -> tuple[np.ndarray, ...]:
        """``(heads, head_len, term_len, c0s, poles, residues, pair_i, pair_j)`` of
        :func:`frictionride.kernel.run_vehicle_lanes`: every pair's head and terms, padded
        with zeros to the longest."""
        n_head = max(max(c.head.size for c in self.convolutions), 1)
        n_terms = max(c.poles.size for c in self.convolutions)
        heads = np.zeros((len(self.pairs), n_head))
        poles = np.zeros((len(self.pairs), n_terms), dtype=np.complex128)
        residues = np.zeros((len(self.pairs), n_terms), dtype=np.complex128)
        for p, c in enumerate(self.convolutions):
            heads[p, : c.head.size] = c.head  # c_H..c_1
            poles[p, : c.poles.size] = c.poles
            residues[p, : c.poles.size] = c.residues
        head_len = np.array([c.head.size for c in self.convolutions], dtype=np.int64)
        term_len = np.array([c.poles.size for c in self.convolutions], dtype=np.int64)
        c0s = np.array([c.c0 for c in self.convolutions])
        pair_i = np.array([i for i, _ in self.pairs], dtype=np.int64)
        pair_j = np.array([j for _, j in self.pairs], dtype=np.int64)
        return heads, head_len, term_len, c0s, poles, residues, pair_i, pair_j

    def summary(self) -> dict:
        def names(pairs):
            return " ".join(f"{i + 1}-{j + 1}" for i, j, *_ in pairs)

        cross = [(i, j) for i, j in self.pairs if i != j]
        exact = [
            (i, j)
            for (i, j), c in zip(self.pairs, self.convolutions)
            if i != j and c.method != "recursive"
        ]
        return {
            "coupled_pairs": names(cross),
            # pairs summed over their whole history: a tail no fit could meet
            "direct_pairs": names(exact),
            "dropped_pairs": names(self.dropped),
            "dropped_coupling_max": max((rt for *_, rt in self.dropped), default=0.0),
        }


def coupling_for(
    params: Parameters,
    n_steps: int,
    positions_m: np.ndarray,
    green: track.GreenFunction | None = None,
    conv: convolution.Convolution | None = None,
) -> Coupling:
    """The beam's coupling of wheels at ``positions_m`` (ahead positive): every wheel's own
    convolution (``conv``, of ``green``, if already made) and, for every ordered pair, the
    convolution of the Green's function at their offset, kept where its
    :func:`~frictionride.convolution.coupling_ratio` reaches ``run.coupling_tolerance``."""
    if green is None:
        green = green_for(params)
    if conv is None:
        conv = convolution_for(params, green, n_steps)
    n_c = len(positions_m)
    tolerance = params["run.coupling_tolerance"]
    own = convolution_for(params, green, n_steps, method="direct") if green is not None else None
    pairs, convs, ratios, dropped = [], [], [], []
    at_offset: dict[float, convolution.Convolution] = {}
    for i in range(n_c):
        for j in range(n_c):
            if i == j:
                pairs.append((i, j))
                convs.append(conv)
                ratios.append(1.0)
                continue
            if green is None:  # a rigid track couples nothing
                continue
            offset = float(positions_m[i] - positions_m[j])
            if offset not in at_offset:
                at_offset[offset] = cross_convolution(
                    params, green_for(params, offset_m=offset), n_steps, own, tolerance
                )
            cross, ratio = at_offset[offset]
            if ratio < tolerance:
                dropped.append((i, j, ratio))
                continue
            pairs.append((i, j))
            convs.append(cross)
            ratios.append(ratio)
    return Coupling(tuple(pairs), tuple(convs), tuple(ratios), tuple(dropped))


def _largest_weight(conv: convolution.Convolution) -> float:
    return max(abs(conv.c0), float(np.max(np.abs(conv.head), initial=0.0)))


def cross_convolution(
    params: Parameters,
    green: track.GreenFunction,
    n_steps: int,
    own: convolution.Convolution,
    tolerance: float,
):
    """``(convolution, coupling ratio)`` of a cross Green's function: its weights summed
    against the wheel's own ``own`` (both as direct sums over the history, exact); where it
    is kept, the run's method, its tail fitted to ``run.convolution_tolerance`` of the
    wheel's own largest weight (a cross function's own largest is far smaller, and the fit
    need be no finer than the wheel's own). The one builder of a cross pair's convolution:
    production and the tests call it."""
    direct = convolution_for(params, green, n_steps, method="direct")
    ratio = convolution.coupling_ratio(direct, own)
    if ratio < tolerance:
        return direct, ratio
    scale = _largest_weight(own) / max(_largest_weight(direct), 1e-300)
    layered.check_ringing(green, scale)
    if params["run.convolution"] != "recursive":
        return direct, ratio
    # the exact head lasts until the slowest waves have arrived (the fit is then checked)
    chirp_s = chirp_end_s(*green.slowest_waves_beam, green.offset_m)
    head = math.ceil(chirp_s / params.dt_s)
    if head >= direct.head.size:  # the chirp outlasts the history: nothing left to fit
        return direct, ratio
    try:
        return (
            convolution_for(params, green, n_steps, fit_scale=scale, min_head_steps=head),
            ratio,
        )
    except ParameterError:  # no fit meets the tolerance: the exact sum, slower
        return direct, ratio


def wheel_profiles(
    params: Parameters, grid: TimeGrid, profile: irregularity.Profile, positions_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(r, slope)``: the profile under every wheel at every step, r(V t + x_i - x_rear)
    (m; the rear wheel starts at the profile's 0), and each wheel's start velocity
    V r'(x_i - x_rear) (m/s)."""
    x = grid.t_s * params.speed_ms
    shift = positions_m - positions_m.min()
    r = np.ascontiguousarray([profile(x + dx) for dx in shift], dtype=np.float64)
    slope = np.array([params.speed_ms * float(profile.slope(dx)) for dx in shift])
    return r, slope


#: The suffix each car body output gives its metrics' keys (the centre's keep theirs).
def _output_key(key: str, output: str) -> str:
    for unit in ("_ms2",):
        if key.endswith(unit):
            return f"{key[: -len(unit)]}_{output}{unit}"
    return f"{key}_{output}"


#: Steps of a vehicle run's outputs the kernel holds at once (:func:`run_vehicle_group`):
#: it streams its metrics from a block of them at a time, so that a run's memory does not
#: grow with its length (a run's inputs, the profile under every wheel, do).
VEHICLE_BLOCK_STEPS = 4096
#: The metrics reported for each car body output besides the centre.
_OUTPUT_METRICS = ("a_eff_ms2", "a_max_ms2", "a_wb_rms_ms2", "sperling_wz")


def run_vehicle_group(
    lane_params: list[Parameters],
    grid: TimeGrid,
    coupling: Coupling,
    r_m: np.ndarray,
    slope_ms: np.ndarray,
    profile: irregularity.Profile,
    numerics: dict,
    profile_stats: dict | None = None,
    series: dict | None = None,
    models: list[vehicles.Vehicle] | None = None,
    block_steps: int | None = None,
) -> list[dict]:
    """:func:`run_group` for vehicles with several wheels: run every lane's vehicle on the
    group's track and profile (``r_m``, one row per wheel, and ``slope_ms``) and return each
    one's summary, from what the kernel summed and filtered as it stepped, holding
    ``block_steps`` steps of its outputs at a time (default :data:`VEHICLE_BLOCK_STEPS`;
    the results do not depend on it). ``series``, a dict, receives the first lane's full
    series (the kernel then holds the whole run). ``models``: the lanes' vehicles, if not
    those of their parameters' layout (:func:`vehicle.build`; any
    :class:`~frictionride.vehicle.Vehicle` with the same coordinates, rows and wheels in
    every lane)."""
    if models is None:
        models = [vehicles.build(p) for p in lane_params]
    for m in models:
        m.check()
    m0 = models[0]
    n_lanes, n_all = len(models), grid.n_steps + 1
    n_c, n_el, n_o = len(m0.contacts), len(m0.elements), len(m0.outputs)
    q_start, v_start = m0.start(r_m[:, 0], slope_ms)
    mats = [m.step_matrices(grid.dt_s) for m in models]
    a_inv, ymat, wmat, mbt, bmb, mass, damp = (
        np.ascontiguousarray([mt[k] for mt in mats]) for k in range(7)
    )
    n_blk = n_all if series is not None else min(n_all, block_steps or VEHICLE_BLOCK_STEPS)
    if n_all < 2 or not 2 <= n_blk <= n_all:
        raise ValueError(
            f"a vehicle run of at least one step and blocks of 2 steps or more, not {n_all} "
            f"samples in blocks of {block_steps}"
        )
    acc = np.empty((n_lanes, n_o, n_blk))
    dq = np.empty((n_lanes, n_c, n_blk))
    # the wheels' compressions, where some contact is Hertzian (the linear ones' gap is Q0 + dQ)
    hertz = any(c.law == "hertz" for m in models for c in m.contacts)
    gap = np.empty((n_lanes, n_c, n_blk if hertz else 0))
    a2 = np.empty((n_lanes, n_o))
    stick = np.empty((n_lanes, n_el, n_blk), dtype=np.uint8)
    fir, down = streamed_filter(lane_params[0], grid)
    dec = np.empty((n_lanes * n_o, -(-n_all // down)))
    sums = np.empty((n_lanes, n_o + n_c, len(kernel.SUM_FIELDS)))
    losses = np.empty((n_lanes, n_c + 1, len(kernel.LOSS_FIELDS)))
    sticks = np.empty((n_lanes, n_el, 2))
    width = n_all if series is not None else 0
    coords = np.empty((m0.n_coordinates, width))
    w = np.empty((n_c, width))
    ff = np.empty((n_el, width))
    counts = np.zeros((n_lanes, kernel.N_COUNTS))
    rows = (m0.element_rows(), m0.contact_rows(), m0.output_rows())
    kernel.run_vehicle_lanes(
        kernel.vehicle_shape(*rows),
        *coupling.kernel_arguments(),
        r_m,
        q_start,
        v_start,
        *rows,
        np.ascontiguousarray([m.element_table() for m in models]),
        np.ascontiguousarray([m.contact_table() for m in models]),
        a_inv,
        ymat,
        wmat,
        mbt,
        bmb,
        mass,
        damp,
        grid.dt_s,
        grid.n_lead,
        acc,
        dq,
        gap,
        stick,
        a2,
        coords,
        w,
        ff,
        fir,
        down,
        dec,
        sums,
        losses,
        sticks,
        counts,
    )
    refuse_unsettled(lane_params, counts)
    if series is not None:
        series.update(
            coordinates=coords,
            w=w,
            friction=ff,
            acc=acc[0],
            dq=dq[0],
            gap=gap[0],
            stick=stick[0],
            a2=a2[0],
            model=m0,
        )
    if profile_stats is None:
        profile_stats = profile_summary(lane_params[0], profile)
    out = []
    for lane, (params, model) in enumerate(zip(lane_params, models)):
        streams = dict(
            sums=sums[lane],
            losses=losses[lane],
            sticks=sticks[lane],
            a2=a2[lane],
            dec=dec[lane * n_o : (lane + 1) * n_o],
            down=down,
        )
        out.append(
            _vehicle_summary(
                params, model, grid, streams, counts[lane], profile, numerics, profile_stats
            )
        )
    return out


def refuse_unsettled(lane_params: list[Parameters], counts: np.ndarray) -> None:
    """Refuse the runs whose iterative solves did not converge at some step, in every layout
    (the friction's: the eighth's Stribeck slip velocity, a vehicle's stick and slip states
    and friction forces; the contact's: a Hertzian contact's Newton solve, a vehicle's
    coupled contact equations; each within :data:`kernel.NEWTON_PASSES` passes): their
    numbers would be an unconverged answer, which is not given. The error names the run and
    the first step of each failure, with its time and place; a sweep stops on it, keeping
    the groups already written."""
    n_fields = len(kernel.COUNT_FIELDS)
    for params, row in zip(lane_params, counts):
        failed = {
            name: (int(row[k]), int(row[n_fields + k]))
            for k, name in enumerate(kernel.COUNT_FIELDS)
            if row[k]
        }
        if failed:
            fs_kn = params.static_friction_n / 1e3

            def first(step: int) -> str:
                if step <= 0:
                    return ""
                t = step * params.dt_s
                return (
                    f", the first at step {step} (t = {t:.6g} s, x = {t * params.speed_ms:.6g} m)"
                )

            said = ", ".join(
                f"{n} {name.replace('_', ' ')}{first(step)}" for name, (n, step) in failed.items()
            )
            raise ParameterError(
                "run.dt_s",
                params.dt_s,
                f"leaves {said} (not settled within {kernel.NEWTON_PASSES} passes) in the "
                f"{params['vehicle.layout']} run at run.speed_kmh = {params['run.speed_kmh']:g}, "
                f"static_friction_kn = {fs_kn:.6g}, irregularity.seed = "
                f"{params['irregularity.seed']}; a smaller run.dt_s settles them",
            )


def _vehicle_summary(
    params: Parameters,
    model: vehicles.Vehicle,
    grid: TimeGrid,
    streams: dict,
    counts: np.ndarray,
    profile: irregularity.Profile,
    numerics: dict,
    profile_stats: dict,
) -> dict:
    """One vehicle's summary from what the kernel streamed of it (``streams``, the lane's
    rows of :func:`run_vehicle_group`'s arrays): the metrics of the car body's centre (the
    summary's own keys), of every other car body output (keys with its name; each a_eff
    with the kernel's split trapezoid at the switches), every wheel's contact force and
    every friction element's sticking, and the kernel's counts. Contact losses, from each
    wheel's total compression under Hertzian contact and Q0 + dQ under linear, linear
    between samples: ``contact_loss_*`` the vehicle's, the time during which any wheel is
    out of contact, the number of such intervals and the samples with some wheel out (one
    wheel's on a one-wheel vehicle), ``contact_loss_time_s_i`` each wheel's."""
    n_o, n_c = len(model.outputs), len(model.contacts)
    n_all = grid.n_steps + 1
    n = n_all - grid.n_lead
    sums, losses, sticks = streams["sums"], streams["losses"], streams["sticks"]
    loss_time, loss_events, loss_steps = losses[n_c]
    wheel0 = sums[n_o]

    def output_metrics(o: int) -> dict:
        total, sum_sq, first, last, a_max, a_min = sums[o]
        stats = dict(
            sum_ac=total,
            sum_sq=sum_sq,
            stick_steps=sticks[0, 0],
            slip_events=sticks[0, 1],
            loss_steps=loss_steps,
            loss_time_steps=loss_time,
            loss_events=loss_events,
            ac_first=first,
            ac_last=last,
            ac_max=a_max,
            ac_min=a_min,
            dq_min=wheel0[5],
            dq_max=wheel0[4],
        )
        section = metrics.Section.of_kernel([stats[k] for k in kernel.STATS_FIELDS], n)
        return metrics.summarize_section(
            section,
            n_all=n_all,
            n_lead=grid.n_lead,
            dt_s=grid.dt_s,
            distance_m=params["run.distance_m"],
            hf_cutoff_hz=params.speed_ms / params["irregularity.wavelength_min_m"],
            wb_weighting=params["comfort.wb_weighting"],
            a2_correction=float(streams["a2"][o]),
            **streamed_signal(streams["dec"][o], grid, streams["down"], section),
        )

    main = output_metrics(0)
    summary = {
        "speed_kmh": params["run.speed_kmh"],
        "static_friction_kn": _kn(params.static_friction_n),
        "kinetic_friction_kn": _kn(params.kinetic_friction_n),
        "seed": params["irregularity.seed"],
        "distance_m": params["run.distance_m"],
        "static_load_kn": _kn(params.static_load_n),
        "friction_law": params["vehicle.friction_law"],
        "contact_law": params["contact.law"],
        "layout": model.layout,
        **numerics,
        **main,
    }
    # the vehicle's sticking: every friction element's, and their mean and sum
    fractions = sticks[:, 0] / n
    summary["stick_fraction"] = float(fractions.mean())
    summary["stick_distance_m"] = summary["stick_fraction"] * params["run.distance_m"]
    summary["slip_events"] = int(sticks[:, 1].sum())
    for e, fraction in enumerate(fractions):
        summary[f"stick_fraction_{e + 1}"] = float(fraction)
    # the wheels: each one's (NaN where its dQ is not finite), and the extremes over all
    wheels = []
    for i in range(n_c):
        _, sum_sq, _, _, dq_max, dq_min = sums[n_o + i]
        finite = bool(np.isfinite(sum_sq))
        wheels.append(
            {
                "dq_min_n": float(dq_min) if finite else math.nan,
                "dq_max_n": float(dq_max) if finite else math.nan,
                "dq_rms_n": float(np.sqrt(sum_sq / n)),
                "contact_loss_time_s": float(losses[i, 0]) * grid.dt_s,
            }
        )
    summary["dq_min_n"] = float(min(w["dq_min_n"] for w in wheels))
    summary["dq_max_n"] = float(max(w["dq_max_n"] for w in wheels))
    # the vehicle's contact losses: any wheel out (each wheel's time is contact_loss_time_s_i)
    summary["contact_loss_steps"] = int(loss_steps)
    summary["contact_loss_time_s"] = float(loss_time) * grid.dt_s
    summary["contact_loss_events"] = int(loss_events)
    summary["contact_loss"] = bool(loss_steps > 0 or loss_events > 0)
    for i, w in enumerate(wheels):
        for key, value in w.items():
            summary[f"{key}_{i + 1}"] = value
    for o, (name, _) in enumerate(model.outputs[1:], start=1):
        other = output_metrics(o)
        for key in _OUTPUT_METRICS:
            summary[_output_key(key, name)] = other[key]
    for name, value in zip(kernel.COUNT_FIELDS, counts):
        summary[name] = int(value)
    summary.update(profile_stats)
    return summary


def vehicle_numerics(params: Parameters, grid: TimeGrid, green, conv, coupling: Coupling) -> dict:
    """:func:`numerics_summary` of a vehicle with several wheels, with its coupling and the
    order of its switches (2: each is located inside its step)."""
    return {**numerics_summary(params, grid, green, conv), **coupling.summary(), "switch_order": 2}


def vehicle_series_frame(grid: TimeGrid, params: Parameters, r_m: np.ndarray, series: dict):
    """A vehicle's series as a DataFrame: time and place, the profile under every wheel,
    the coordinates (their names carry units), every car body output's acceleration, every
    wheel's contact force and rail deflection, every friction element's force and stick
    flag."""
    import pandas as pd

    model = series["model"]
    t = grid.t_s
    data = {"t_s": t, "x_m": t * params.speed_ms}
    for i in range(r_m.shape[0]):
        data[f"r_m_{i + 1}"] = r_m[i]
    for x, name in enumerate(model.coordinates):
        data[name] = series["coordinates"][x]
    for o, (name, _) in enumerate(model.outputs):
        data["ac_ms2" if o == 0 else f"ac_{name}_ms2"] = series["acc"][o]
    for i in range(r_m.shape[0]):
        data[f"dq_n_{i + 1}"] = series["dq"][i]
        data[f"w_m_{i + 1}"] = series["w"][i]
    for e in range(series["friction"].shape[0]):
        data[f"friction_n_{e + 1}"] = series["friction"][e]
        data[f"stick_{e + 1}"] = series["stick"][e].astype(bool)
    return pd.DataFrame(data)


def simulate_vehicle(params: Parameters, series: bool = True) -> tuple[dict, Any]:
    """One run of a vehicle with several wheels: ``(summary, series frame or None)``."""
    grid = time_grid(params)
    green = green_for(params)
    conv = convolution_for(params, green, grid.n_steps)
    positions = vehicles.wheel_positions_m(params)
    coupling = coupling_for(params, grid.n_steps, positions, green, conv)
    profile = profile_for(params)
    r, slope = wheel_profiles(params, grid, profile, positions)
    out = {} if series else None
    (summary,) = run_vehicle_group(
        [params],
        grid,
        coupling,
        r,
        slope,
        profile,
        vehicle_numerics(params, grid, green, conv, coupling),
        series=out,
    )
    return summary, (vehicle_series_frame(grid, params, r, out) if series else None)
