"""One run: parameters -> Green's function -> profile -> kernel -> metrics.

This module joins the rooms; it holds no equations of its own.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from . import convolution, irregularity, kernel, metrics, track
from .parameters import Parameters, resolve


@dataclass(frozen=True)
class RunResult:
    """What one run gives: ``summary`` (dict, keys with units) and ``series`` (DataFrame or
    None), with the resolved ``parameters``."""

    parameters: Parameters
    summary: dict
    series: Any = None


#: below this the envelope exp(-sigma t) of g is no longer a normal double
_FULL_HISTORY_TOLERANCE = 1e-300


def green_for(params: Parameters, speed_ms: float | None = None) -> track.GreenFunction:
    """The track's moving-frame Green's function for ``params`` (disk-cached).

    For ``run.convolution = full`` it is sampled over the whole run (up to where its
    envelope leaves the range of doubles), not cut at ``track.green_tolerance``.
    """
    tolerance = params["track.green_tolerance"]
    if params["run.convolution"] == "full":
        sigma = track.decay_rate_per_s(params["track.mass_per_length_kg_per_m"],
                                       params["track.foundation_damping_ns_per_m2"])
        duration = (time_grid(params).n_steps + 2) * params["run.dt_s"]
        tolerance = min(tolerance, max(math.exp(-sigma * duration), _FULL_HISTORY_TOLERANCE))
    return track.compute_green_function(
        params["track.bending_stiffness_nm2"],
        params["track.mass_per_length_kg_per_m"],
        params["track.foundation_stiffness_n_per_m2"],
        params["track.foundation_damping_ns_per_m2"],
        params.speed_ms if speed_ms is None else speed_ms,
        params["run.dt_s"],
        tolerance,
    )


def profile_for(params: Parameters) -> irregularity.Profile:
    """The irregularity profile of ``params``: synthesised or read, then optionally rescaled
    to ``irregularity.rms_mm`` over the evaluated section."""
    # one step beyond the end, so the last sample never extrapolates
    length = params.total_length_m + 2 * params.speed_ms * params["run.dt_s"]
    path = params["irregularity.profile_path"]
    if path is not None:
        prof = irregularity.read_profile(path, length)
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
        prof = irregularity.rescaled_to_rms(prof, rms_mm * 1e-3, params["run.lead_in_m"],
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
    step_m = params.speed_ms * params["run.dt_s"]
    n_lead = int(round(params["run.lead_in_m"] / step_m))
    n_steps = n_lead + max(int(round(params["run.distance_m"] / step_m)), 2)
    return TimeGrid(params["run.dt_s"], n_steps, n_lead)


def profile_samples(params: Parameters, grid: TimeGrid, profile: irregularity.Profile):
    """``(r_m, v0_ms)``: the profile under the contact point at every step, and the start
    velocity V r'(0) of both bodies."""
    r = profile(grid.t_s * params.speed_ms)
    return np.ascontiguousarray(r, dtype=np.float64), params.speed_ms * float(profile.slope(0.0))


def convolution_for(params: Parameters, green: track.GreenFunction, n_steps: int,
                    history_steps: int | None = None,
                    method: str | None = None) -> convolution.Convolution:
    """The run's convolution (``run.convolution`` unless ``method``), the history cut at
    the Green's function's length."""
    available = green.g_m_per_ns.size - 2
    length = available if history_steps is None else min(history_steps, available)
    length = max(1, min(length, n_steps))
    return convolution.build(green.g_m_per_ns, params["run.dt_s"], length,
                             params["run.convolution_quadrature"],
                             method or params["run.convolution"],
                             params["run.convolution_tolerance"])


def lane_vehicle(params: Parameters) -> list[float]:
    """The kernel's vehicle row (:data:`kernel.LANE_FIELDS`) of ``params``, SI."""
    return [params["vehicle.carbody_mass_kg"], params["vehicle.wheel_mass_kg"],
            params["vehicle.suspension_stiffness_n_per_m"],
            params["vehicle.suspension_damping_ns_per_m"],
            params.static_friction_n, params.kinetic_friction_n,
            params["vehicle.contact_stiffness_n_per_m"], 1.0 if params["vehicle.friction"] else 0.0]


def run_kernel(params: Parameters, green: track.GreenFunction, r_m: np.ndarray, v0_ms: float,
               history_steps: int | None = None, method: str | None = None) -> np.ndarray:
    """Run the compiled kernel on one vehicle (one lane, the same code a sweep runs); returns
    the ``(len(kernel.SERIES), n + 1)`` series array.

    ``history_steps`` caps the convolution (default: the Green's function's truncation).
    """
    n_steps = r_m.size - 1
    conv = convolution_for(params, green, n_steps, history_steps, method)
    out = np.empty((kernel.N_SERIES, n_steps + 1))
    section = [np.empty((1, n_steps + 1)), np.empty((1, n_steps + 1), dtype=np.uint8),
               np.empty((1, n_steps + 1))]
    kernel.run_lanes(conv.head, conv.c0, conv.poles, conv.residues,
                     np.ascontiguousarray(r_m, dtype=np.float64), float(v0_ms),
                     np.array([lane_vehicle(params)]), params["run.dt_s"], 0, *section, out)
    return out


def _kn(force_n: float) -> float:
    # 12 significant digits: mu_s * (F / mu_s) gives back the F the user asked for
    return float(f"{force_n / 1e3:.12g}")


def profile_summary(params: Parameters, profile: irregularity.Profile) -> dict:
    """RMS and peak of the irregularity over the evaluated section (mm): the same for every
    run of a sweep group, so a group computes it once."""
    x0, x1 = params["run.lead_in_m"], params.total_length_m
    return {"irregularity_rms_mm": profile.rms_m(x0, x1) * 1e3,
            "irregularity_peak_mm": profile.peak_m(x0, x1) * 1e3}


def summary_of(params: Parameters, grid: TimeGrid, ac: np.ndarray, stick: np.ndarray,
               dq: np.ndarray, profile: irregularity.Profile,
               profile_stats: dict | None = None) -> dict:
    """The run's summary dict from its evaluated section's series; ``profile_stats`` is
    :func:`profile_summary` of the run's profile, if already known."""
    summary = {
        "speed_kmh": params["run.speed_kmh"],
        "static_friction_kn": _kn(params.static_friction_n),
        "kinetic_friction_kn": _kn(params.kinetic_friction_n),
        "seed": params["irregularity.seed"],
        "distance_m": params["run.distance_m"],
        "steps": grid.n_steps,
    }
    summary.update(metrics.summarize(
        ac=ac, stick=stick, dq=dq, dt_s=grid.dt_s, distance_m=params["run.distance_m"],
        static_load_n=params["vehicle.static_load_n"],
        hf_cutoff_hz=params.speed_ms / params["irregularity.wavelength_min_m"],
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
    out = run_kernel(params, green, r, v0)
    sec = grid.section
    summary = summary_of(params, grid, out[kernel.AC, sec], out[kernel.STICK, sec],
                         out[kernel.DQ, sec], profile)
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
