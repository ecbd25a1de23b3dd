"""The ride report of a sweep folder: which static friction force rides best at each speed,
how sure that is, and which friction range rides well at every speed.

This module is also callable: ``frictionride.report(DIR)`` is :func:`report` (the report's
tables as DataFrames).

For every combination of the sweep's axes besides friction and seed (every speed, say), and
for each ride measure of :data:`frictionride.aggregate.OPTIMUM_METRICS` the runs define
(a_eff, Wb, Sperling):

- the optimum static friction force (:func:`frictionride.aggregate.optimum`: the minimum of
  the measure's ensemble value over seeds) with its bootstrap confidence interval over seeds,
  and the number of seeds a half-width of :data:`TARGET_HALF_WIDTH_KN` would take (the
  half-width taken to scale as 1/sqrt(seeds));
- the near-optimal band: the lowest and highest grid friction whose ensemble value lies
  within ``within_pct`` of the lowest one;
- two flags kept apart: *flat* (every grid friction from X to the top of the grid lies in
  the band, the lowest one among them: any friction above X rides the same, and the optimum
  is noise on a plateau) and *at the grid's edge* (the lowest value is the first or last grid
  friction, the curve not flat there: the optimum may lie beyond the grid).

Then the robust window: the friction range inside which the measure stays within
``within_pct`` of its own minimum at every speed (of ``speeds_kmh``, if given), per measure
and for all measures at once; where no friction does, the grid friction with the least
worst-case excess over speeds (minimax regret) and that excess. Without a speed axis the
window is that of the single curve.

:func:`build_report` returns the report as a dict with units in every key (strict JSON through
:func:`frictionride.storage.to_json`); :func:`write_report` writes ``DIR/report.md`` and a
self-contained ``DIR/report.html`` (its figures embedded as base64 PNG) atomically.
"""

from __future__ import annotations

import base64
import html
import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from . import adaptive, aggregate, folder, storage
from ._callable import make_callable
from .aggregate import FRICTION_AXIS, SEED_AXIS, SPEED_AXIS, matching, optimum_columns, split_unit
from .errors import ParameterError

#: "near-optimal": the ensemble value within this many percent of its lowest value on the grid
DEFAULT_WITHIN_PCT = 5.0
#: the confidence interval's half-width the seeds-needed estimate aims at, kN
TARGET_HALF_WIDTH_KN = 0.1
REPORT_MD = "report.md"
REPORT_HTML = "report.html"
#: the fewest seeds that have a confidence interval at all
_MIN_SEEDS = 2
#: percentage points by which an excess may exceed the tolerance and still count as within:
#: 1.1 / 1.0 is 10.000000000000009 % after rounding, and within 10 %
_ROUNDING_PCT = 1e-9

_MEASURE_TEXT = {
    "a_eff_ms2": "effective acceleration a_eff",
    "a_wb_rms_ms2": "Wb-weighted RMS acceleration (EN 12299)",
    "sperling_wz": "Sperling ride index Wz",
}
_ENSEMBLE_TEXT = {
    "a_eff_ms2": "sqrt(mean a_eff²) over seeds",
    "a_wb_rms_ms2": "sqrt(mean a_wb_rms²) over seeds",
    "sperling_wz": "(mean Wz^(1/0.15))^0.15 over seeds",
}


# --------------------------------------------------------------------------------------
# input


def check_within_pct(value, key: str = "within_pct") -> float:
    """``value`` as the tolerance in percent: a number in (0, 100]."""
    allowed = "a number of percent above 0 and at most 100"
    if isinstance(value, bool):
        raise ParameterError(key, value, allowed)
    try:
        pct = float(value)
    except (TypeError, ValueError):
        raise ParameterError(key, value, allowed) from None
    if not (math.isfinite(pct) and 0.0 < pct <= 100.0):
        raise ParameterError(key, value, allowed)
    return pct


def parse_speeds(text: str, key: str = "--speeds") -> tuple[float, float]:
    """``"LO:HI"`` (km/h, LO <= HI; either may be left empty for no bound) as ``(lo, hi)``."""
    allowed = "LO:HI in km/h with LO <= HI (either side may be empty: no bound), e.g. 60:120"
    if not isinstance(text, str) or text.count(":") != 1:
        raise ParameterError(key, text, allowed)
    bounds = []
    for part, default in zip(text.split(":"), (-math.inf, math.inf)):
        try:
            bound = float(part) if part.strip() else default
        except ValueError:
            raise ParameterError(key, text, allowed) from None
        if math.isnan(bound) or (part.strip() and not math.isfinite(bound)):
            raise ParameterError(key, text, allowed)
        bounds.append(bound)
    lo, hi = bounds
    if lo > hi:
        raise ParameterError(key, text, allowed)
    return lo, hi


def _sweep_axes(directory: Path, axes: Sequence[str] | None) -> list[str]:
    from .folder import SPEC_FILE

    if not (directory / SPEC_FILE).is_file():
        raise ParameterError("DIR", str(directory), f"is not a sweep folder (no {SPEC_FILE})")
    if axes is not None:
        folder.verify_plain(directory, SPEC_FILE)
        return list(axes)
    from .sweep import load_axes

    return load_axes(directory)


# --------------------------------------------------------------------------------------
# one curve: band, flags, seeds needed


def excess_pct(values) -> np.ndarray:
    """How far each value of a curve lies above the curve's lowest value, percent (NaN
    values stay NaN)."""
    v = np.asarray(values, dtype=float)
    if not np.isfinite(v).any():
        return np.full(v.shape, np.nan)
    return 100.0 * (v / np.nanmin(v) - 1.0)


def classify(friction_kn, values, within_pct: float) -> dict:
    """The near-optimal band and the flags of one ensemble curve over the friction grid
    (``friction_kn`` ascending; NaN values left out), as report keys:
    ``static_friction_band_lo_kn`` / ``_hi_kn`` (the lowest and highest grid friction whose
    :func:`excess_pct` is at most ``within_pct``), ``flat``, ``flat_above_kn``,
    ``minimum_at_grid_edge`` and ``grid_edge`` (``"low"``, ``"high"`` or None)."""
    fs = np.asarray(friction_kn, dtype=float)
    v = np.asarray(values, dtype=float)
    finite = np.isfinite(v)
    fs, v = fs[finite], v[finite]
    if not fs.size:
        return {
            "static_friction_band_lo_kn": None,
            "static_friction_band_hi_kn": None,
            "flat": False,
            "flat_above_kn": None,
            "minimum_at_grid_edge": False,
            "grid_edge": None,
        }
    lowest = int(np.argmin(v))
    within = excess_pct(v) <= within_pct + _ROUNDING_PCT
    # the run of near-optimal points that ends at the top of the grid
    start = fs.size
    while start > 0 and within[start - 1]:
        start -= 1
    flat = bool(start <= lowest and fs.size - start >= 2)
    edge = None
    if not flat and lowest in (0, fs.size - 1):
        edge = "low" if lowest == 0 else "high"
    return {
        "static_friction_band_lo_kn": float(fs[within].min()),
        "static_friction_band_hi_kn": float(fs[within].max()),
        "flat": flat,
        "flat_above_kn": float(fs[start]) if flat else None,
        "minimum_at_grid_edge": edge is not None,
        "grid_edge": edge,
    }


def seeds_needed(
    n_seeds: int, half_width_kn: float, target_kn: float = TARGET_HALF_WIDTH_KN
) -> int | None:
    """Seeds for a confidence half-width of ``target_kn``, the half-width taken to scale as
    1/sqrt(seeds) from ``half_width_kn`` at ``n_seeds``: ceil(n (h / target)^2), at least 2;
    None where the half-width is unknown."""
    if n_seeds < _MIN_SEEDS or not np.isfinite(half_width_kn) or half_width_kn < 0.0:
        return None
    # a hair under an integer is that integer (0.1 / 0.1 is not exactly 1 after rounding)
    return max(_MIN_SEEDS, math.ceil(n_seeds * (half_width_kn / target_kn) ** 2 - 1e-9))


def _number(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _key_values(row: pd.Series, keys: Sequence[str]) -> dict:
    out = {}
    for k in keys:
        v = row[k]
        out[k] = v.item() if hasattr(v, "item") else v
    return out


def _measure_rows(
    runs, surf, axes, keys, metric, within_pct, bootstrap_samples, bootstrap_seed
) -> list[dict]:
    names = optimum_columns(metric)
    curve_column = aggregate.average_column(metric)
    table = aggregate.optimum(
        runs, axes, metric, bootstrap_samples=bootstrap_samples, bootstrap_seed=bootstrap_seed
    )
    rows = []
    for _, opt in table.iterrows():
        point = _key_values(opt, keys)
        curve = matching(surf, keys, list(point.values())).sort_values(FRICTION_AXIS)
        fs = curve[FRICTION_AXIS].to_numpy(dtype=float)
        values = curve[curve_column].to_numpy(dtype=float)
        excess = excess_pct(values)
        n_seeds = int(opt["n_seeds"])
        lo, hi = _number(opt[names["ci_lo"]]), _number(opt[names["ci_hi"]])
        half = 0.5 * (hi - lo) if lo is not None and hi is not None else None
        flags = classify(fs, values, within_pct)
        row = {
            **point,
            "n_seeds": n_seeds,
            "static_friction_opt_kn": _number(opt[names["opt"]]),
            "static_friction_opt_ci_lo_kn": lo,
            "static_friction_opt_ci_hi_kn": hi,
            "static_friction_opt_ci_half_width_kn": half,
            names["min"]: _number(opt[names["min"]]),
            **flags,
        }
        interior = not (flags["flat"] or flags["minimum_at_grid_edge"])
        row["n_seeds_needed"] = (
            seeds_needed(n_seeds, half) if interior and half is not None else None
        )
        row["note"] = _note(row, within_pct)
        row["curve"] = {
            FRICTION_AXIS: [float(f) for f in fs],
            curve_column: [_number(v) for v in values],
            "excess_pct": [_number(e) for e in excess],
        }
        rows.append(row)
    return rows


def _note(row: dict, within_pct: float) -> str:
    parts = []
    if row["flat"]:
        parts.append(
            f"flat: any friction above {row['flat_above_kn']:.2f} kN rides within "
            f"{within_pct:g} % of the best; the optimum is noise on the plateau"
        )
    elif row["minimum_at_grid_edge"]:
        side = row["grid_edge"]
        parts.append(
            f"at the {side} edge of the grid ({row['static_friction_opt_kn']:.2f} kN): "
            f"the optimum may lie {'below' if side == 'low' else 'above'} it"
        )
    if row["n_seeds"] < _MIN_SEEDS:
        parts.append("one seed: no confidence interval (the bootstrap needs two seeds or more)")
    return "; ".join(parts)


# --------------------------------------------------------------------------------------
# the robust window


def _runs_of(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(first, last)`` index of every run of True in ``mask``."""
    out, start = [], None
    for i, m in enumerate(mask):
        if m and start is None:
            start = i
        if not m and start is not None:
            out.append((start, i - 1))
            start = None
    if start is not None:
        out.append((start, len(mask) - 1))
    return out


def robust_window(friction_kn, excess, within_pct: float, labels=None) -> dict:
    """The robust window of curves given as their excess over their own minimum, percent:
    ``excess`` (:func:`excess_pct`) is (curve, friction) over the ascending grid
    ``friction_kn`` (NaN: no value). A friction is in the window when every curve lies
    within ``within_pct`` there; the window is the widest run of such grid points
    (``window_ranges_kn``: every run). The minimax setting is the grid friction whose largest
    excess is least (the lowest such), with that excess and the ``labels`` entry of the
    curve that has it (minimax regret, the regret being the excess)."""
    fs = np.asarray(friction_kn, dtype=float)
    excess = np.asarray(excess, dtype=float).reshape(-1, fs.size)
    labels = list(labels) if labels is not None else list(range(excess.shape[0]))
    # a friction without a value on some curve cannot be vouched for
    defined = ~np.isnan(excess).any(axis=0) if excess.shape[0] else np.zeros(fs.size, bool)
    worst = np.full(fs.size, np.nan)
    if excess.shape[0]:
        worst[defined] = excess[:, defined].max(axis=0)
    inside = defined & (worst <= within_pct + _ROUNDING_PCT)
    ranges = [(float(fs[a]), float(fs[b])) for a, b in _runs_of(inside)]
    widest = max(ranges, key=lambda r: r[1] - r[0]) if ranges else None
    out = {
        "static_friction_window_lo_kn": widest[0] if widest else None,
        "static_friction_window_hi_kn": widest[1] if widest else None,
        "window_ranges_kn": [list(r) for r in ranges],
        "minimax_static_friction_kn": None,
        "minimax_excess_pct": None,
        "minimax_worst": None,
    }
    if defined.any():
        j = int(np.nanargmin(worst))
        out.update(
            {
                "minimax_static_friction_kn": float(fs[j]),
                "minimax_excess_pct": float(worst[j]),
                "minimax_worst": labels[int(np.argmax(excess[:, j]))],
            }
        )
    return out


def _window_rows(
    measure_rows: dict[str, list[dict]],
    keys: list[str],
    window_keys: list[str],
    speeds_kmh,
    within_pct: float,
    metrics: Sequence[str],
) -> list[dict]:
    """Robust windows of ``metrics`` together, one per combination of ``window_keys``."""
    combos = {}
    for metric in metrics:
        for row in measure_rows[metric]:
            combo = tuple(row[k] for k in window_keys)
            combos.setdefault(combo, []).append((metric, row))
    out = []
    for combo, members in combos.items():
        if SPEED_AXIS in keys and speeds_kmh is not None:
            lo, hi = speeds_kmh
            members = [(m, r) for m, r in members if lo <= r[SPEED_AXIS] <= hi]
        grid = sorted({f for _, r in members for f in r["curve"][FRICTION_AXIS]})
        excess, labels = [], []
        for metric, row in members:
            pos = {f: i for i, f in enumerate(row["curve"][FRICTION_AXIS])}
            excess.append(
                [
                    np.nan
                    if f not in pos or row["curve"]["excess_pct"][pos[f]] is None
                    else row["curve"]["excess_pct"][pos[f]]
                    for f in grid
                ]
            )
            labels.append({"measure": metric, **{k: row[k] for k in keys if k not in window_keys}})
        speeds = sorted({r[SPEED_AXIS] for _, r in members}) if SPEED_AXIS in keys else None
        result = robust_window(grid, excess, within_pct, labels)
        worst = result.pop("minimax_worst")
        row = {
            **dict(zip(window_keys, combo)),
            "speeds_kmh": speeds,
            **result,
            "minimax_worst_measure": worst["measure"] if worst else None,
            "minimax_worst_speed_kmh": worst.get(SPEED_AXIS) if worst else None,
        }
        row["note"] = _window_note({**row, "minimax_all_measures": len(metrics) > 1}, within_pct)
        out.append(row)
    return out


def _window_note(row: dict, within_pct: float) -> str:
    if row["minimax_static_friction_kn"] is None:
        return "no friction with a value at every speed"
    lo, hi = row["static_friction_window_lo_kn"], row["static_friction_window_hi_kn"]
    if lo is not None:
        text = f"every speed within {within_pct:g} % of its minimum " + (
            f"from {lo:.2f} to {hi:.2f} kN" if hi > lo else f"at {lo:.2f} kN only"
        )
        if len(row["window_ranges_kn"]) > 1:
            text += (
                " (the widest of "
                + ", ".join(f"{a:.2f}–{b:.2f}" for a, b in row["window_ranges_kn"])
                + " kN)"
            )
        return text
    worst = " ".join(
        ([row["minimax_worst_measure"]] if row["minimax_all_measures"] else [])
        + (
            [f"at {row['minimax_worst_speed_kmh']:g} km/h"]
            if row["minimax_worst_speed_kmh"] is not None
            else []
        )
    )
    return (
        f"no common window within {within_pct:g} %: the least worst-case excess is "
        f"{row['minimax_excess_pct']:.1f} % at {row['minimax_static_friction_kn']:.2f} kN"
        + (f" (worst: {worst})" if worst else "")
    )


# --------------------------------------------------------------------------------------
# the report


def build_report(
    directory: str | os.PathLike,
    within_pct: float | str = DEFAULT_WITHIN_PCT,
    speeds_kmh: tuple[float, float] | str | None = None,
    axes: Sequence[str] | None = None,
    bootstrap_samples: int = aggregate.BOOTSTRAP_SAMPLES,
    bootstrap_seed: int = aggregate.BOOTSTRAP_SEED,
) -> dict:
    """The ride report of the sweep in ``directory`` as a dict (see the module's docstring).

    ``within_pct``: the tolerance of the band and the window, percent of the minimum;
    ``speeds_kmh``: ``(lo, hi)`` or ``"LO:HI"`` (:func:`parse_speeds`) limiting the speeds of
    the robust window (km/h, inclusive);
    ``axes``: the sweep's axis columns (default: from its ``spec.toml``). The runs are read
    and verified by :func:`frictionride.aggregate.read_runs`.

    Raises :class:`~frictionride.errors.ParameterError` for a folder that is not a sweep, a
    sweep without a friction axis or without any ride measure, or a bad tolerance or speed
    range (named by the command line's flags, ``--within-pct`` and ``--speeds``).
    """
    directory = Path(directory)
    within_pct = check_within_pct(within_pct, "--within-pct")
    axes = _sweep_axes(directory, axes)
    runs = aggregate.read_runs(directory)
    if FRICTION_AXIS not in axes:
        raise ParameterError(
            "DIR",
            str(directory),
            f"has no {FRICTION_AXIS} axis (axes: {', '.join(axes)}): the "
            "report compares static friction forces",
        )
    keys = [a for a in axes if a not in (FRICTION_AXIS, SEED_AXIS)]
    if speeds_kmh is not None:
        speeds_kmh = _checked_speeds(runs, keys, speeds_kmh)
    metrics, omitted = [], {}
    for metric in aggregate.OPTIMUM_METRICS:
        if metric not in runs.columns:
            omitted[metric] = "not in the runs table"
        elif not runs[metric].astype(float).notna().any():
            omitted[metric] = (
                "undefined (NaN) in every run: the evaluated section or the "
                "lead-in is too short for it"
            )
        else:
            metrics.append(metric)
    if not metrics:
        raise ParameterError(
            "DIR",
            str(directory),
            "holds no ride measure to report ("
            + ", ".join(f"{m}: {why}" for m, why in omitted.items())
            + ")",
        )
    surf = aggregate.surface(runs, axes)
    window_keys = [k for k in keys if k != SPEED_AXIS]
    measures = {}
    rows_of = {}
    for metric in metrics:
        rows_of[metric] = _measure_rows(
            runs, surf, axes, keys, metric, within_pct, bootstrap_samples, bootstrap_seed
        )
        _, unit = split_unit(metric)
        measures[metric] = {
            "label": _MEASURE_TEXT[metric],
            "unit": unit,
            "ensemble_column": aggregate.average_column(metric),
            "ensemble": _ENSEMBLE_TEXT[metric],
            "rows": rows_of[metric],
            "window": _window_rows(rows_of, keys, window_keys, speeds_kmh, within_pct, [metric]),
        }
    n_seeds = int(runs[SEED_AXIS].nunique()) if SEED_AXIS in axes else 1
    tail = 50.0 * (1.0 - aggregate.CONFIDENCE)
    spec = folder.load_spec(directory)
    return {
        "adaptive": adaptive.summary(spec, runs) if spec.adaptive is not None else None,
        "kind": "ride_report",
        "directory": str(directory),
        "sweep_name": _sweep_name(directory),
        "axes": list(axes),
        "group_axes": keys,
        "n_runs": int(len(runs)),
        "n_seeds": n_seeds,
        "within_pct": within_pct,
        "speeds_kmh": list(speeds_kmh) if speeds_kmh is not None else None,
        "average": aggregate.DEFAULT_AVERAGE,
        "bootstrap": {
            "samples": int(bootstrap_samples),
            "generator_seed": int(bootstrap_seed),
            "confidence_pct": 100.0 * aggregate.CONFIDENCE,
            "percentiles": [tail, 100.0 - tail],
            "method": "percentile interval of the optimum re-estimated on seeds "
            "drawn with replacement (numpy default_rng(generator_seed)), "
            "the same draw at every speed",
        },
        "target_half_width_kn": TARGET_HALF_WIDTH_KN,
        "measures": measures,
        "window_all_measures": _window_rows(
            rows_of, keys, window_keys, speeds_kmh, within_pct, metrics
        )
        if len(metrics) > 1
        else None,
        "omitted_measures": omitted,
    }


def _sweep_name(directory: Path) -> str:
    return folder.load_spec(directory).name


def _checked_speeds(runs: pd.DataFrame, keys: list[str], speeds_kmh) -> tuple[float, float]:
    shown = speeds_kmh
    if isinstance(speeds_kmh, str):
        speeds_kmh = parse_speeds(speeds_kmh)
    try:
        lo, hi = (float(s) for s in speeds_kmh)
    except (TypeError, ValueError):
        raise ParameterError("--speeds", shown, "(LO, HI) in km/h") from None
    if math.isnan(lo) or math.isnan(hi) or lo > hi:
        raise ParameterError("--speeds", shown, "LO:HI in km/h with LO <= HI")
    if SPEED_AXIS not in keys:
        raise ParameterError("--speeds", shown, f"needs a {SPEED_AXIS} axis in the sweep")
    speeds = sorted(float(v) for v in runs[SPEED_AXIS].unique())
    if not any(lo <= v <= hi for v in speeds):
        raise ParameterError(
            "--speeds",
            shown,
            "must cover a speed of the sweep (" + ", ".join(f"{v:g}" for v in speeds) + " km/h)",
        )
    return lo, hi


# --------------------------------------------------------------------------------------
# text


def _fmt(x, digits: int = 2) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(x)
    if isinstance(x, float):
        return f"{x:.{digits}f}"
    return str(x)


def _sig(x) -> str:
    return "–" if x is None else f"{x:.4g}"


def _range(lo, hi) -> str:
    return "–" if lo is None or hi is None else f"{lo:.2f}–{hi:.2f}"


def _key_text(k: str, v) -> str:
    return _fmt(v, 6).rstrip("0").rstrip(".") if isinstance(v, float) else _fmt(v)


def measure_table(report: dict, metric: str) -> tuple[list[str], list[list[str]]]:
    """Header and rows (text) of the per-speed table of ``metric``."""
    keys = report["group_axes"]
    min_key = optimum_columns(metric)["min"]
    header = [
        *keys,
        "static_friction_opt_kn",
        "static_friction_opt_ci_kn",
        "n_seeds",
        "n_seeds_needed",
        min_key,
        "static_friction_band_kn",
        "flag",
    ]
    body = []
    for row in report["measures"][metric]["rows"]:
        flag = (
            f"flat above {row['flat_above_kn']:.2f} kN"
            if row["flat"]
            else f"{row['grid_edge']} edge"
            if row["minimum_at_grid_edge"]
            else ""
        )
        body.append(
            [
                *(_key_text(k, row[k]) for k in keys),
                _fmt(row["static_friction_opt_kn"]),
                _range(row["static_friction_opt_ci_lo_kn"], row["static_friction_opt_ci_hi_kn"]),
                _fmt(row["n_seeds"]),
                _fmt(row["n_seeds_needed"]),
                _sig(row[min_key]),
                _range(row["static_friction_band_lo_kn"], row["static_friction_band_hi_kn"]),
                flag,
            ]
        )
    return header, body


def window_table(report: dict, rows: list[dict]) -> tuple[list[str], list[list[str]]]:
    """Header and rows (text) of a robust-window table."""
    window_keys = [k for k in report["group_axes"] if k != SPEED_AXIS]
    header = [
        *window_keys,
        "speeds_kmh",
        "static_friction_window_kn",
        "minimax_static_friction_kn",
        "minimax_excess_pct",
        "minimax_worst_speed_kmh",
    ]
    body = []
    for row in rows:
        speeds = row["speeds_kmh"]
        body.append(
            [
                *(_key_text(k, row[k]) for k in window_keys),
                ", ".join(f"{v:g}" for v in speeds) if speeds else "–",
                _range(row["static_friction_window_lo_kn"], row["static_friction_window_hi_kn"]),
                _fmt(row["minimax_static_friction_kn"]),
                _fmt(row["minimax_excess_pct"], 1),
                _key_text(SPEED_AXIS, row["minimax_worst_speed_kmh"])
                if row["minimax_worst_speed_kmh"] is not None
                else "–",
            ]
        )
    return header, body


def _pipe_table(header: list[str], body: list[list[str]]) -> str:
    widths = [
        max(len(h), *(len(r[i]) for r in body)) if body else len(h) for i, h in enumerate(header)
    ]

    def line(cells):
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths)) + " |"

    return "\n".join(
        [
            line(header),
            "|" + "|".join("-" * (w + 2) for w in widths) + "|",
            *(line(r) for r in body),
        ]
    )


def _preamble(report: dict) -> list[str]:
    b = report["bootstrap"]
    speeds = report["speeds_kmh"]
    window_speeds = (
        "every speed of the sweep"
        if speeds is None
        else f"the speeds from {speeds[0]:g} to {speeds[1]:g} km/h"
    )
    return [
        f"Sweep `{report['sweep_name']}` in `{report['directory']}`: {report['n_runs']} runs, "
        f"axes {' × '.join(report['axes'])}, {report['n_seeds']} seed"
        f"{'s' if report['n_seeds'] != 1 else ''}.",
        "",
        "- Each measure's value at a grid point is its ensemble value over the seeds, the "
        "measure of all their sections pooled into one stretch of track: "
        + "; ".join(f"{m['label']}: {m['ensemble']}" for m in report["measures"].values())
        + ".",
        "- Optimum: the vertex of the parabola through the lowest grid point of the ensemble "
        "curve and its neighbours (as in optimum.parquet).",
        f"- {b['confidence_pct']:g} % confidence interval: the optimum re-estimated on "
        f"{b['samples']} bootstrap resamples of the seeds (drawn with replacement, numpy "
        f"default_rng({b['generator_seed']}), the same draw at every speed), its "
        f"{b['percentiles'][0]:g}th to {b['percentiles'][1]:g}th percentile. n_seeds_needed: "
        f"the seeds for a half-width of {report['target_half_width_kn']:g} kN, the half-width "
        "taken to scale as 1/sqrt(seeds) (not given where the curve is flat or its minimum at "
        "the grid's edge).",
        f"- Band: the grid frictions whose ensemble value lies within "
        f"{report['within_pct']:g} % of the lowest one. Flag *flat above X*: every friction "
        "from X to the top of the grid is in the band, the lowest one among them (any friction "
        "above X rides the same: the optimum is noise). Flag *low/high edge*: the lowest value "
        "is the first or last grid friction and the curve is not flat there (the optimum may "
        "lie beyond the grid).",
        f"- Robust window: the frictions where the measure lies within {report['within_pct']:g} "
        f"% of its own minimum at {window_speeds}; minimax: the grid friction whose worst "
        "excess over those speeds is least.",
    ]


def markdown_text(report: dict) -> str:
    """The report as Markdown (what ``frictionride report`` prints and writes to report.md)."""
    lines = [f"# Ride report: {report['sweep_name']}", "", *_preamble(report)]
    for metric, part in report["measures"].items():
        lines += [
            "",
            f"## {part['label']} (`{metric}`)",
            "",
            _pipe_table(*measure_table(report, metric)),
            "",
        ]
        lines += [
            f"- {_key_line(report, row)}: {row['note']}" for row in part["rows"] if row["note"]
        ]
        lines += _needed_lines(report, part["rows"])
        lines += ["", "Robust window:", "", _pipe_table(*window_table(report, part["window"])), ""]
        lines += [f"- {row['note']}" for row in part["window"]]
    if report["window_all_measures"]:
        lines += [
            "",
            "## Robust window of all measures together",
            "",
            _pipe_table(*window_table(report, report["window_all_measures"])),
            "",
        ]
        lines += [f"- {row['note']}" for row in report["window_all_measures"]]
    lines += _adaptive_lines(report.get("adaptive"))
    if report["omitted_measures"]:
        lines += [
            "",
            "Not reported: "
            + "; ".join(f"`{m}` ({why})" for m, why in report["omitted_measures"].items())
            + ".",
        ]
    return "\n".join(lines) + "\n"


def _adaptive_lines(part: dict | None) -> list[str]:
    """The adaptive sweep's section: its rounds, each point's half-width and its cost."""
    if not part:
        return []
    s = part["settings"]
    header = [
        "point",
        "runs",
        "seeds",
        "levels",
        "optimum kN",
        "half-width kN",
        "bootstrap half-width kN",
        "state",
        "uniform grid runs",
    ]
    body = []
    for p in part["points"]:
        where = ", ".join(f"{k} {_key_text(k, v)}" for k, v in p["point"].items())
        body.append(
            [
                where or "all runs",
                str(p["runs"]),
                str(p["n_seeds"]),
                str(p["n_friction_levels"]),
                _fmt(p["static_friction_opt_kn"], 3),
                _fmt(p["half_width_kn"], 3),
                _fmt(0.5 * (p["bootstrap_ci_hi_kn"] - p["bootstrap_ci_lo_kn"]), 3),
                p["state"],
                str(p["uniform_grid_runs"]),
            ]
        )
    rounds = "; ".join(f"{r['round']}: {r['runs']} runs ({r['actions']})" for r in part["rounds"])
    return [
        "",
        "## Adaptive sweep",
        "",
        f"Target: a {100 * s['confidence']:g} % half-width of {s['target_ci_kn']:g} kN on the "
        f"optimum of `{s['measure']}` at every point"
        + (f", within {s['budget_runs']} runs" if "budget_runs" in s else "")
        + f". {part['runs_total']} runs; stopped: {part['stopped']}.",
        "",
        _pipe_table(header, body),
        "",
        f"- Rounds: {rounds}.",
        f"- Half-width: of the sequential interval, the bootstrap interval of optimum.parquet "
        f"widened by {part['sequential_widening']:g} about the optimum, since a bootstrap "
        "interval stopped on when narrow enough covers less than it says. A point is met at "
        f"{part['min_seeds']} seeds or more, with its half-width within "
        f"{part['stop_share']:g} of the target and its first half of seeds agreeing. "
        "Uniform grid runs: the same seeds at every level of the spec's friction range, at "
        "the spacing the sweep reached about the optimum.",
    ]


def _key_line(report: dict, row: dict) -> str:
    keys = report["group_axes"]
    return (
        ", ".join(
            f"{_key_text(k, row[k])} km/h" if k == SPEED_AXIS else f"{k} {_key_text(k, row[k])}"
            for k in keys
        )
        or "all runs"
    )


def _needed_lines(report: dict, rows: list[dict]) -> list[str]:
    needed = [r["n_seeds_needed"] for r in rows if r["n_seeds_needed"] is not None]
    if not needed:
        return []
    target = report["target_half_width_kn"]
    return [
        f"- Seeds for a {report['bootstrap']['confidence_pct']:g} % half-width of "
        f"{target:g} kN: {max(needed)} (largest over the rows; the sweep has "
        f"{report['n_seeds']})."
    ]


# --------------------------------------------------------------------------------------
# figures and HTML


def _row_label(report: dict, row: dict) -> str:
    return _key_line(report, row)


def measure_figure(report: dict, metric: str):
    """Ensemble value of ``metric`` against static friction, one line per row, the band as a
    thick segment, the optimum with its confidence interval."""
    from .figures import new_figure
    from .plotting import label

    part = report["measures"][metric]
    fig = new_figure(7.5, 4.2)
    ax = fig.add_subplot()
    lowest, top = [], []
    for i, row in enumerate(part["rows"]):
        colour = f"C{i % 10}"
        fs = np.array(row["curve"][FRICTION_AXIS], dtype=float)
        y = np.array(
            [np.nan if v is None else v for v in row["curve"][part["ensemble_column"]]], dtype=float
        )
        ax.plot(fs, y, color=colour, marker=".", label=_row_label(report, row))
        lo, hi = row["static_friction_band_lo_kn"], row["static_friction_band_hi_kn"]
        if lo is not None:
            band = (fs >= lo) & (fs <= hi)
            ax.plot(fs[band], y[band], color=colour, linewidth=4.0, alpha=0.35)
        x_opt = row["static_friction_opt_kn"]
        finite = np.isfinite(y)
        if finite.any():
            lowest.append(float(np.nanmin(y)))
            top.append(lowest[-1] * (1.0 + max(4.0 * report["within_pct"], 20.0) / 100.0))
        if x_opt is not None and finite.any():
            y_opt = float(np.interp(x_opt, fs[finite], y[finite]))
            lo, hi = row["static_friction_opt_ci_lo_kn"], row["static_friction_opt_ci_hi_kn"]
            if lo is not None:
                # a bar under the marker (a percentile interval need not hold the estimate)
                y_bar = y_opt * (1.0 - 0.02 * (1 + i % 3))
                ax.plot(
                    [lo, hi], [y_bar, y_bar], color=colour, linewidth=2.5, marker="|", markersize=8
                )
            ax.plot(
                [x_opt],
                [y_opt],
                color=colour,
                marker="v",
                markersize=8,
                linestyle="none",
                markerfacecolor="none" if row["minimum_at_grid_edge"] else colour,
            )
    if lowest and max(top) > 0.9 * min(lowest):  # near the minima: the band, the intervals
        ax.set_ylim(0.9 * min(lowest), max(top))
    ax.set_xlabel(label(FRICTION_AXIS))
    ax.set_ylabel(f"{label(metric)}, ensemble")
    ax.grid(True, alpha=0.3, linewidth=0.6)
    ax.set_title(
        f"band: within {report['within_pct']:g} % of the minimum; marker: optimum, "
        f"bar: {report['bootstrap']['confidence_pct']:g} % CI",
        fontsize="small",
    )
    ax.legend(fontsize="small")
    return fig


def excess_figure(report: dict, metric: str):
    """Excess over each row's own minimum (%) against static friction, the tolerance, the
    robust window shaded and the minimax setting marked."""
    from .figures import new_figure
    from .plotting import label

    part = report["measures"][metric]
    fig = new_figure(7.5, 4.2)
    ax = fig.add_subplot()
    top = report["within_pct"]
    for i, row in enumerate(part["rows"]):
        fs = np.array(row["curve"][FRICTION_AXIS], dtype=float)
        e = np.array([np.nan if v is None else v for v in row["curve"]["excess_pct"]], dtype=float)
        ax.plot(fs, e, color=f"C{i % 10}", marker=".", label=_row_label(report, row))
        if np.isfinite(e).any():
            top = max(top, float(np.nanmax(e)))
    ax.axhline(
        report["within_pct"],
        color="black",
        linestyle="--",
        linewidth=0.9,
        label=f"tolerance {report['within_pct']:g} %",
    )
    for window in part["window"]:
        for lo, hi in window["window_ranges_kn"]:
            ax.axvspan(lo, hi, color="tab:green", alpha=0.15, linewidth=0)
        if window["minimax_static_friction_kn"] is not None:
            ax.axvline(
                window["minimax_static_friction_kn"],
                color="tab:red",
                linewidth=1.0,
                label="minimax: least worst-case excess",
            )
    ax.set_xlabel(label(FRICTION_AXIS))
    ax.set_ylabel("excess over the minimum [%]")
    ax.set_ylim(0.0, min(top, 10.0 * report["within_pct"]) * 1.05)
    ax.grid(True, alpha=0.3, linewidth=0.6)
    ax.set_title("shaded: robust window (within the tolerance at every speed)", fontsize="small")
    ax.legend(fontsize="small")
    return fig


def _html_table(header: list[str], body: list[list[str]], caption: str) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    rows = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in body
    )
    return (
        f"<table><caption>{html.escape(caption)}</caption><thead><tr>{head}</tr></thead>"
        f"<tbody>{rows}</tbody></table>"
    )


def _img(png: bytes, alt: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


_STYLE = """
body { font-family: sans-serif; max-width: 70em; margin: 1em auto; padding: 0 1em; }
table { border-collapse: collapse; margin: 0.5em 0 1em; }
caption { text-align: left; font-weight: bold; padding: 0.2em 0; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: right; }
th { background: #eee; font-family: monospace; }
img { max-width: 100%; display: block; margin: 0.5em 0; }
code { background: #f4f4f4; }
"""


def html_text(report: dict, figures: dict[str, list[bytes]] | None = None) -> str:
    """The report as one self-contained HTML page: no external links, the figures (PNG bytes
    per measure, :func:`report_figures`) embedded as data: URIs."""
    figures = figures if figures is not None else report_figures(report)
    e = html.escape
    first, *items = _preamble(report)
    parts = [
        f"<h1>Ride report: {e(report['sweep_name'])}</h1>",
        f"<p>{e(first.replace('`', ''))}</p>",
        "<ul>" + "".join(f"<li>{e(item[2:])}</li>" for item in items if item) + "</ul>",
    ]
    for metric, part in report["measures"].items():
        parts.append(f"<h2>{e(part['label'])} (<code>{e(metric)}</code>)</h2>")
        parts.append(
            _html_table(
                *measure_table(report, metric),
                f"{metric}: optimum, confidence interval, band and flags",
            )
        )
        notes = [
            f"{_key_line(report, row)}: {row['note']}" for row in part["rows"] if row["note"]
        ] + [line[2:] for line in _needed_lines(report, part["rows"])]
        if notes:
            parts.append("<ul>" + "".join(f"<li>{e(n)}</li>" for n in notes) + "</ul>")
        parts.append(_html_table(*window_table(report, part["window"]), f"{metric}: robust window"))
        parts.append("<ul>" + "".join(f"<li>{e(w['note'])}</li>" for w in part["window"]) + "</ul>")
        parts += [
            _img(png, f"{metric} figure {i + 1}") for i, png in enumerate(figures.get(metric, []))
        ]
    if report["window_all_measures"]:
        parts.append("<h2>Robust window of all measures together</h2>")
        parts.append(
            _html_table(
                *window_table(report, report["window_all_measures"]), "all measures: robust window"
            )
        )
        parts.append(
            "<ul>"
            + "".join(f"<li>{e(w['note'])}</li>" for w in report["window_all_measures"])
            + "</ul>"
        )
    if report["omitted_measures"]:
        parts.append(
            "<p>Not reported: "
            + e("; ".join(f"{m} ({why})" for m, why in report["omitted_measures"].items()))
            + ".</p>"
        )
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>Ride report: {e(report['sweep_name'])}</title><style>{_STYLE}</style>"
        "</head><body>\n" + "\n".join(parts) + "\n</body></html>\n"
    )


def report_figures(report: dict) -> dict[str, list[bytes]]:
    """PNG bytes of the figures of every measure: :func:`measure_figure`, :func:`excess_figure`."""
    from .figures import png_bytes

    return {
        metric: [
            png_bytes(measure_figure(report, metric)),
            png_bytes(excess_figure(report, metric)),
        ]
        for metric in report["measures"]
    }


def write_report(directory: str | os.PathLike, report: dict) -> list[Path]:
    """Write ``DIR/report.md`` and ``DIR/report.html`` atomically; returns their paths."""
    directory = Path(directory)
    texts = {REPORT_MD: markdown_text(report), REPORT_HTML: html_text(report)}
    return [
        storage.write_atomically(
            directory / name, lambda tmp, text=text: Path(tmp).write_text(text, encoding="utf-8")
        )
        for name, text in texts.items()
    ]


def report_json(report: dict, written: Sequence[Path] = ()) -> str:
    """The report as one strict JSON object (NaN as null), with the files written."""
    return storage.to_json({**report, "written": [str(p) for p in written]})


def report(
    directory: str | os.PathLike,
    within_pct: float | str = DEFAULT_WITHIN_PCT,
    speeds_kmh: tuple[float, float] | str | None = None,
) -> dict[str, pd.DataFrame]:
    """The report's tables as DataFrames (``frictionride.report(DIR)``), writing nothing:
    ``{metric: its per-speed table}`` for each ride measure reported, ``"window_<metric>"``
    for each measure's robust window, and ``"window"`` for all measures at once (where there
    are two or more). The dict :func:`build_report` returns is ``.attrs["report"]`` of each."""
    doc = build_report(directory, within_pct=within_pct, speeds_kmh=speeds_kmh)
    tables = {}
    for metric, measure in doc["measures"].items():
        tables[metric] = pd.DataFrame(measure["rows"])
        tables[f"window_{metric}"] = pd.DataFrame(measure["window"])
    if doc["window_all_measures"] is not None:
        tables["window"] = pd.DataFrame(doc["window_all_measures"])
    for frame in tables.values():
        frame.attrs["report"] = doc
    return tables


make_callable(__name__, report)
