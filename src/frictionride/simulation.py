"""One run: parameters -> Green's function -> profile -> kernel -> metrics.

This module joins the rooms; it holds no equations of its own.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from . import comfort, convolution, irregularity, kernel, metrics, track
from .errors import ParameterError
from .parameters import Parameters, resolve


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


def green_for(params: Parameters, speed_ms: float | None = None) -> track.GreenFunction | None:
    """The track's moving-frame Green's function for ``params`` (disk-cached); None for a
    rigid track.

    For ``run.convolution = full`` it is sampled over the whole run (up to where its
    envelope leaves the range of doubles), not cut at ``track.green_tolerance``.
    """
    if params["track.model"] == "rigid" and speed_ms is None:
        return None
    tolerance = params["track.green_tolerance"]
    if params["run.convolution"] == "full":
        sigma = track.decay_rate_per_s(params["track.mass_per_length_kg_per_m"],
                                       params["track.foundation_damping_ns_per_m2"])
        duration = (time_grid(params).n_steps + 2) * params.dt_s
        tolerance = min(tolerance, max(math.exp(-sigma * duration), _FULL_HISTORY_TOLERANCE))
    return track.compute_green_function(
        params["track.bending_stiffness_nm2"],
        params["track.mass_per_length_kg_per_m"],
        params["track.foundation_stiffness_n_per_m2"],
        params["track.foundation_damping_ns_per_m2"],
        params.speed_ms if speed_ms is None else speed_ms,
        params.dt_s,
        tolerance,
    )


def profile_for(params: Parameters) -> irregularity.Profile:
    """The irregularity profile of ``params``: synthesised or read, then optionally rescaled
    to ``irregularity.rms_mm`` over the evaluated section."""
    # the time grid's last step can fall up to a step and a half past the run's length
    # (the lead-in and the section are each rounded to whole steps)
    length = params.total_length_m + 2 * params.speed_ms * params.dt_s
    path = params["irregularity.profile_path"]
    if path is not None:
        prof = irregularity.read_profile(path, params.total_length_m,
                                         lead_in_m=params.lead_in_m, reach_m=length)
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
        prof = irregularity.rescaled_to_rms(prof, rms_mm * 1e-3, params.lead_in_m,
                                            params.total_length_m)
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


def convolution_for(params: Parameters, green: track.GreenFunction, n_steps: int,
                    history_steps: int | None = None,
                    method: str | None = None) -> convolution.Convolution:
    """The run's convolution (``run.convolution`` unless ``method``), the history cut at
    the Green's function's length; none at all on a rigid track."""
    if green is None:
        return convolution.rigid()
    available = green.g_m_per_ns.size - 2
    length = available if history_steps is None else min(history_steps, available)
    length = max(1, min(length, n_steps))
    tolerance = params["run.convolution_tolerance"]
    try:
        return convolution.build(green.g_m_per_ns, params.dt_s, length,
                                 params["run.convolution_quadrature"],
                                 method or params["run.convolution"], tolerance, n_steps,
                                 green.tolerance)
    except convolution.ConvolutionFitError as exc:
        raise ParameterError(
            "run.convolution_tolerance", tolerance,
            f"cannot be met by the recursive convolution at run.dt_s = {params.dt_s:g} s "
            f"and run.speed_kmh = {params['run.speed_kmh']:g} on this track (best fit error "
            f"{exc.error:.3g}); use a larger tolerance or run.convolution = direct") from None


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


def run_kernel(params: Parameters, green: track.GreenFunction, r_m: np.ndarray, v0_ms: float,
               history_steps: int | None = None, method: str | None = None,
               zr0_m: float = 0.0, conv: convolution.Convolution | None = None,
               n_lead: int = 0, a2_out: np.ndarray | None = None,
               loss_out: np.ndarray | None = None) -> np.ndarray:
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
    section = [np.empty((1, 0)), np.empty((1, 0), dtype=np.uint8), np.empty((1, 0)),
               np.zeros(1) if a2_out is None else a2_out,
               np.zeros((1, 3)) if loss_out is None else loss_out]
    kernel.run_lanes(conv.head, conv.c0, conv.poles, conv.residues,
                     np.ascontiguousarray(r_m, dtype=np.float64), float(v0_ms), float(zr0_m),
                     np.array([lane_vehicle(params)]), params.dt_s, n_lead, *section, out,
                     *_NO_FILTER)
    return out


#: the kernel's filter arguments when no filtered output is wanted
_NO_FILTER = (np.ones(1), 1, np.empty((1, 0)), np.empty((1, kernel.N_STATS)))


def streamed_filter(params: Parameters, grid: "TimeGrid") -> tuple[np.ndarray, int]:
    """``(fir, down)``: the filter the kernel applies to the car body acceleration of a
    run with ``params`` as it steps (:func:`frictionride.comfort.streamed_filter`), or
    ``([1.0], 1)``, the full-rate acceleration, where the metrics need that: a section of
    fewer than 8 samples, a rate below the Wb weighting's, or a high-frequency cut-off
    V / wavelength_min beyond the band the working rate keeps."""
    fs = 1.0 / grid.dt_s
    hf_cutoff = params.speed_ms / params["irregularity.wavelength_min_m"]
    if (grid.n_steps + 1 - grid.n_lead < 8 or fs < comfort.MIN_RATE_HZ
            or hf_cutoff >= comfort.KEPT_BAND_HZ):
        return np.ones(1), 1
    return comfort.streamed_filter(fs)


def run_group(lane_params: list[Parameters], grid: "TimeGrid", conv: convolution.Convolution,
              r_m: np.ndarray, v0_ms: float, profile: irregularity.Profile, numerics: dict,
              profile_stats: dict | None = None, series: np.ndarray | None = None) -> list[dict]:
    """Run vehicles on one track and profile (one kernel call) and return each one's
    summary: the one pipeline of :func:`simulate` (a group of one) and of a sweep's groups.

    The runs share ``grid``, ``conv`` and the profile ``r_m`` (with ``v0_ms``); every lane's
    metrics come from what the kernel summed and filtered as it stepped, with no full-rate
    series kept (:func:`streamed_filter`). ``series`` (N_SERIES x n+1) receives every series
    of the first lane."""
    n_lanes = len(lane_params)
    n_all = grid.n_steps + 1
    fir, down = streamed_filter(lane_params[0], grid)
    dec = np.empty((n_lanes, -(-n_all // down)))
    stats = np.empty((n_lanes, kernel.N_STATS))
    a2 = np.empty(n_lanes)
    loss = np.empty((n_lanes, 3))
    vehicle = np.array([lane_vehicle(p) for p in lane_params], dtype=np.float64)
    kernel.run_lanes(conv.head, conv.c0, conv.poles, conv.residues, r_m, float(v0_ms), 0.0,
                     vehicle, grid.dt_s, grid.n_lead, np.empty((n_lanes, 0)),
                     np.empty((n_lanes, 0), dtype=np.uint8), np.empty((n_lanes, 0)), a2, loss,
                     _NO_SERIES if series is None else series, fir, down, dec, stats)
    if profile_stats is None:
        profile_stats = profile_summary(lane_params[0], profile)
    fs = 1.0 / grid.dt_s
    out = []
    for j, params in enumerate(lane_params):
        section = metrics.Section.of_kernel(stats[j], n_all - grid.n_lead)
        if down > 1:
            signal = {"resampled": comfort.finish_streamed(dec[j], fs, n_all, 0.0,
                                                           section.ac_last)}
        else:
            signal = {"ac": dec[j]}
        out.append(summary_of(params, grid, section, profile, numerics, profile_stats,
                              float(a2[j]), loss[j], **signal))
    return out


def _kn(force_n: float) -> float:
    # 12 significant digits: mu_s * (F / mu_s) gives back the F the user asked for
    return float(f"{force_n / 1e3:.12g}")


def profile_summary(params: Parameters, profile: irregularity.Profile) -> dict:
    """RMS and peak of the irregularity over the evaluated section (mm): the same for every
    run of a sweep group, so a group computes it once."""
    x0, x1 = params.lead_in_m, params.total_length_m
    return {"irregularity_rms_mm": profile.rms_m(x0, x1) * 1e3,
            "irregularity_peak_mm": profile.peak_m(x0, x1) * 1e3}


def numerics_summary(params: Parameters, grid: TimeGrid, green: track.GreenFunction | None,
                     conv: convolution.Convolution) -> dict:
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


def summary_of(params: Parameters, grid: TimeGrid, section: "metrics.Section",
               profile: irregularity.Profile, numerics: dict, profile_stats: dict | None = None,
               a2_correction: float = 0.0, loss: np.ndarray | None = None, *,
               resampled=None, ac: np.ndarray | None = None) -> dict:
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
    summary.update(metrics.summarize_section(
        section, n_all=grid.n_steps + 1, n_lead=grid.n_lead, dt_s=grid.dt_s,
        distance_m=params["run.distance_m"], a2_correction=a2_correction,
        hf_cutoff_hz=params.speed_ms / params["irregularity.wavelength_min_m"],
        wb_weighting=params["comfort.wb_weighting"], resampled=resampled, ac=ac,
        contact_loss=(float(loss[0]), int(loss[1])) if (loss is not None and
                                                         params["contact.law"] == "hertz") else None,
    ))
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


def simulate(preset: str | Mapping[str, Any] = "paper", overrides: Mapping[str, Any] | None = None,
             series: bool = True) -> RunResult:
    """Run the oscillator over the track once.

    ``preset`` names a parameter preset (``"paper"``) or is a full parameter mapping;
    ``overrides`` maps parameter keys to values (see :mod:`frictionride.parameters`).
    Returns a :class:`RunResult`; ``series=False`` skips building the DataFrame.
    """
    started = time.perf_counter()
    params = resolve(preset, overrides)
    grid = time_grid(params)
    green = green_for(params)
    profile = profile_for(params)
    r, v0 = profile_samples(params, grid, profile)
    conv = convolution_for(params, green, grid.n_steps)
    out = np.empty((kernel.N_SERIES, grid.n_steps + 1 if series else 0))
    summary, = run_group([params], grid, conv, r, v0, profile,
                         numerics_summary(params, grid, green, conv), series=out)
    frame = series_frame(grid, params, r, out) if series else None
    summary["elapsed_s"] = time.perf_counter() - started
    return RunResult(params, summary, frame)


def green_function(preset: str | Mapping[str, Any] = "paper",
                   overrides: Mapping[str, Any] | None = None):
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
