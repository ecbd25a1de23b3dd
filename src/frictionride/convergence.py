"""Convergence in the time step: one case run at a sequence of halved steps.

Each run is the ordinary :func:`frictionride.simulation.simulate` of the case with
``run.dt_s`` scaled; the differences between successive runs, taken at the times the runs
share, give the observed order p = log2(d_i / d_{i+1}) of each quantity: 2 for a
second-order method in its asymptotic range.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from .errors import ParameterError
from .parameters import resolve
from .simulation import simulate

#: Observed-order columns and the difference columns they come from.
_ORDERS = {"order_zc": "d_zc_m", "order_dq": "d_dq_n", "order_a_eff": "d_a_eff_ms2"}

#: The study's default steps, as multiples of the preset's: paper x 2 ... paper / 8.
DEFAULT_FACTORS = (2.0, 1.0, 0.5, 0.25, 0.125)


def study(
    preset: str | Mapping[str, Any] = "paper",
    overrides: Mapping[str, Any] | None = None,
    factors=DEFAULT_FACTORS,
):
    """Run the case of ``preset`` + ``overrides`` at ``run.dt_s`` times each of ``factors``
    (each half the one before) and return a DataFrame, one row per step:

    ``dt_s``, the convolution's numerics (``convolution_method``, ``exact_steps``,
    ``exponential_terms``, ``fit_error``), ``a_eff_ms2`` and ``stick_fraction``; then, from
    the second row on, the differences to the run before, ``d_zc_m`` and ``d_dq_n`` (largest
    over the times both runs share) and ``d_a_eff_ms2``; and from the third row on the
    observed orders ``order_zc``, ``order_dq`` and ``order_a_eff``.

    The case needs ``run.lead_in_m = 0`` (given or set here) so that every run starts and
    ends at the same times.
    """
    import pandas as pd

    overrides = dict(overrides or {})
    overrides.setdefault("run.lead_in_m", 0.0)
    base = resolve(preset, overrides)
    if base.lead_in_m != 0.0:
        raise ParameterError(
            "run.lead_in_m",
            base["run.lead_in_m"],
            "must be 0 for a convergence study (every run on the same times)",
        )
    factors = [float(f) for f in factors]
    for f0, f1 in zip(factors, factors[1:]):
        if not math.isclose(f1, f0 / 2.0, rel_tol=1e-12):
            raise ParameterError("factors", factors, "each must be half the one before")
    rows, series = [], []
    for f in factors:
        run = simulate(preset, {**overrides, "run.dt_s": base.dt_s * f})
        s = run.summary
        rows.append(
            {
                "dt_s": s["dt_s"],
                "steps": s["steps"],
                "convolution_method": s["convolution_method"],
                "exact_steps": s["exact_steps"],
                "exponential_terms": s["exponential_terms"],
                "fit_error": s["fit_error"],
                "a_eff_ms2": s["a_eff_ms2"],
                "stick_fraction": s["stick_fraction"],
            }
        )
        series.append(run.series)
    coarse = series[0]
    for i in range(1, len(rows)):
        prev, cur = series[i - 1], series[i]
        # every run's steps nest in the next one's: compare on the first run's times
        a = prev["zc_m"].to_numpy()[:: 2 ** (i - 1)]
        b = cur["zc_m"].to_numpy()[:: 2**i]
        qa = prev["dq_n"].to_numpy()[:: 2 ** (i - 1)]
        qb = cur["dq_n"].to_numpy()[:: 2**i]
        if a.size != coarse.shape[0] or b.size != a.size:
            raise ParameterError(
                "run.distance_m",
                base["run.distance_m"],
                "must be a whole number of the coarsest run's steps",
            )
        rows[i]["d_zc_m"] = float(np.max(np.abs(a - b)))
        rows[i]["d_dq_n"] = float(np.max(np.abs(qa - qb)))
        rows[i]["d_a_eff_ms2"] = abs(rows[i]["a_eff_ms2"] - rows[i - 1]["a_eff_ms2"])
    for i in range(2, len(rows)):
        for order, diff in _ORDERS.items():
            d0, d1 = rows[i - 1][diff], rows[i][diff]
            rows[i][order] = math.log2(d0 / d1) if d0 > 0 and d1 > 0 else math.nan
    return pd.DataFrame(rows)


def vehicle_ladder(
    preset: str,
    speed_kmh: float,
    friction_kn,
    steps_s,
    distance_m: float = 40.0,
    seed: int = 2,
) -> dict[float, list[dict]]:
    """A vehicle of several wheels (or any preset) at every step of ``steps_s``: for each
    step, the summaries of its runs at the friction levels ``friction_kn`` (kN), run side by
    side as one sweep group. No lead-in, so that the evaluated section starts at t = 0 at
    every step (a lead-in rounded up to whole steps would move its start by up to a step,
    a first-order difference)."""
    from .execution import prepare_group
    from .planning import plan
    from .spec import SweepSpec

    axes = {"static_friction_kn": [float(f) for f in friction_kn]}
    out = {}
    for dt in steps_s:
        fixed = {
            "run.speed_kmh": speed_kmh,
            "run.distance_m": distance_m,
            "run.lead_in_m": 0.0,
            "run.dt_s": dt,
            "irregularity.seed": seed,
        }
        (task,) = plan(SweepSpec("ladder", preset, fixed, axes))
        out[dt] = prepare_group(task).run(slice(0, len(axes["static_friction_kn"])))
    return out
