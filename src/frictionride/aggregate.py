"""Ensemble statistics of a sweep: the response surface over the grid and the static friction
force that minimises a ride measure (the minimum of the paper's Fig. 12).

Input is the runs table a sweep writes to ``DIR/runs/`` (one row per run, axis values and
summary metrics as columns). The seed axis is averaged out; the friction axis is searched for
the minimum. pandas and numpy only.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from . import storage
from .errors import ParameterError

FRICTION_AXIS = "static_friction_kn"
SEED_AXIS = "seed"
#: Percentiles (numpy's linear interpolation) reported over seeds.
PERCENTILES = (5, 50, 95)

#: Summary metrics that get mean/std/p05/p50/p95 over seeds, where present in the runs table.
STATISTIC_METRICS = (
    "a_eff_ms2", "a_max_ms2", "stick_fraction", "stick_distance_m", "slip_events",
    "peak_frequency_hz", "hf_energy_fraction", "dq_min_n", "dq_max_n", "irregularity_rms_mm",
    "a_wb_rms_ms2", "sperling_wz",
)

#: Ride measures whose optimum ``optimum.parquet`` holds side by side (where in the runs table).
OPTIMUM_METRICS = ("a_eff_ms2", "a_wb_rms_ms2", "sperling_wz")

RUNS_FOLDER = "runs"
SURFACE_FILE = "surface.parquet"
OPTIMUM_FILE = "optimum.parquet"

# unit suffixes of column names; a statistic goes between the quantity and its unit
_UNITS = ("ms2", "kmh", "hz", "kn", "n", "mm", "m", "s", "kg")
_GRID_KEY = "_grid"  # stands in for an empty list of group keys


def split_unit(name: str) -> tuple[str, str]:
    """``"a_eff_ms2"`` -> ``("a_eff", "ms2")``; ``"stick_fraction"`` -> ``("stick_fraction", "")``."""
    for unit in _UNITS:
        if name.endswith("_" + unit):
            return name[: -len(unit) - 1], unit
    return name, ""


def stat_column(metric: str, stat: str) -> str:
    """Column name of statistic ``stat`` of ``metric``: ``<quantity>_<stat>_<unit>``
    (``a_eff_mean_ms2``, ``hf_energy_fraction_p95``)."""
    base, unit = split_unit(metric)
    return f"{base}_{stat}_{unit}" if unit else f"{base}_{stat}"


#: "near the optimum": the ensemble mean within this share of its minimum
NEAR_OPTIMUM = 0.01


def optimum_columns(metric: str = "a_eff_ms2") -> dict[str, str]:
    """Output column names of :func:`optimum` for ``metric``, keyed by role
    (``opt``, ``min``, ``p05``, ``p50``, ``p95``, ``edge``)."""
    base, _ = split_unit(metric)
    tag = "" if metric == "a_eff_ms2" else f"_{base}"
    names = {
        "opt": f"static_friction_opt{tag}_kn",
        "min": stat_column(metric, "min"),
        "edge": f"at_grid_edge{tag}",
        "near_lo": f"static_friction_near_opt{tag}_lo_kn",
        "near_hi": f"static_friction_near_opt{tag}_hi_kn",
    }
    for q in PERCENTILES:
        names[f"p{q:02d}"] = f"static_friction_opt{tag}_p{q:02d}_kn"
    return names


def _checked_axes(runs: pd.DataFrame, axes: Sequence[str]) -> list[str]:
    axes = list(axes)
    missing = [a for a in axes if a not in runs.columns]
    if missing or len(set(axes)) != len(axes):
        raise ParameterError(
            "axes", axes,
            f"distinct columns of the runs table (not found: {missing})" if missing
            else "distinct column names (one is repeated)")
    return axes


def _grouped(runs: pd.DataFrame, keys: list[str]):
    """``runs`` grouped by ``keys`` (sorted, NaN keys kept), and the keys used: a constant
    stand-in when there are none, so that one group holds every run."""
    if not keys:
        runs = runs.assign(**{_GRID_KEY: 0})
        keys = [_GRID_KEY]
    return runs.groupby(keys, sort=True, dropna=False), keys


def _finish(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.drop(columns=[_GRID_KEY], errors="ignore").reset_index(drop=True)


def surface(runs: pd.DataFrame, axes: Sequence[str]) -> pd.DataFrame:
    """Statistics over seeds at every point of the grid without the seed axis.

    One row per combination of the non-seed axes, sorted by them, with ``n_seeds`` (runs at
    the point), ``contact_loss_any``, ``contact_loss_fraction`` and, for every metric of
    :data:`STATISTIC_METRICS` in ``runs``, ``mean``, ``std`` (ddof=1, NaN for one seed),
    ``p05``, ``p50``, ``p95`` named by :func:`stat_column` (``a_eff_mean_ms2``, ...), in the
    metric's unit. NaN metric values (undefined for a run) are left out of its statistics.
    """
    axes = _checked_axes(runs, axes)
    metrics = [m for m in STATISTIC_METRICS if m in runs.columns]
    data = runs.astype({m: float for m in metrics})
    if "contact_loss" in data.columns:
        data["contact_loss"] = data["contact_loss"].eq(True)  # a missing flag is no loss
    grouped, keys = _grouped(data, [a for a in axes if a != SEED_AXIS])
    parts = {"n_seeds": grouped.size()}
    for m in metrics:
        col = grouped[m]
        parts[stat_column(m, "mean")] = col.mean()
        parts[stat_column(m, "std")] = col.std(ddof=1)
        for q in PERCENTILES:
            parts[stat_column(m, f"p{q:02d}")] = col.quantile(q / 100.0)
    if "contact_loss" in data.columns:
        parts["contact_loss_any"] = grouped["contact_loss"].any()
        parts["contact_loss_fraction"] = grouped["contact_loss"].mean()
    return _finish(pd.DataFrame(parts).reset_index())


def parabolic_minimum(x, y) -> tuple[float, float, bool]:
    """Minimum of the sampled curve ``y(x)`` (``x`` ascending), refined by the parabola through
    the lowest sample and its two neighbours.

    Returns ``(x_min, y_min, not_refined)``. ``not_refined`` is True, and the lowest sample is
    returned, when it is the first or last one or when the three points do not bend upward
    (flat); ``(nan, nan, True)`` for an empty curve.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size == 0:
        return np.nan, np.nan, True
    i = int(np.argmin(y))
    if i == 0 or i == x.size - 1:
        return float(x[i]), float(y[i]), True
    (x0, x1, x2), (y0, y1, y2) = x[i - 1:i + 2], y[i - 1:i + 2]
    slope01 = (y1 - y0) / (x1 - x0)
    curvature = ((y2 - y1) / (x2 - x1) - slope01) / (x2 - x0)
    if not curvature > 0.0:
        return float(x1), float(y1), True
    # Newton form p(x) = y0 + slope01 (x - x0) + curvature (x - x0)(x - x1)
    x_min = 0.5 * (x0 + x1) - slope01 / (2.0 * curvature)
    y_min = y0 + slope01 * (x_min - x0) + curvature * (x_min - x0) * (x_min - x1)
    return float(x_min), float(y_min), False


def _curve(runs: pd.DataFrame, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ``metric`` against static friction, NaN points left out."""
    mean = runs.groupby(FRICTION_AXIS, sort=True)[metric].mean().dropna()
    return mean.index.to_numpy(dtype=float), mean.to_numpy(dtype=float)


def _empty_optimum(runs: pd.DataFrame, keys: list[str], names: dict[str, str]) -> pd.DataFrame:
    frame = runs[keys].iloc[:0].copy()
    for role, name in names.items():
        frame[name] = pd.Series(dtype=bool if role == "edge" else float)
    frame["n_seeds"] = pd.Series(dtype="int64")
    return frame.reset_index(drop=True)


def optimum(runs: pd.DataFrame, axes: Sequence[str], metric: str = "a_eff_ms2") -> pd.DataFrame:
    """Static friction force that minimises the ensemble mean of ``metric``, at every point of
    the grid without the friction and seed axes (for Fig. 12: at every speed).

    Columns (for ``a_eff_ms2``; see :func:`optimum_columns` for other metrics):
    ``static_friction_opt_kn`` (vertex of the parabola through the lowest grid point of the
    mean curve and its neighbours), ``a_eff_min_ms2`` (the parabola's value there),
    ``at_grid_edge`` (True when not refined: the minimum lies at an end of the friction axis,
    or the three points do not bend upward; the grid point is reported then),
    ``static_friction_opt_p05_kn`` / ``_p50_`` / ``_p95_`` (percentiles over seeds of every
    seed's own refined optimum), ``static_friction_near_opt_lo_kn`` / ``_hi_kn`` (the lowest
    and highest grid friction whose ensemble mean lies within :data:`NEAR_OPTIMUM` of the
    minimum: a wide range, or one reaching the end of the axis, says the curve is a plateau
    and the optimum itself is noise) and ``n_seeds``.

    Without a friction axis there is nothing to minimise over: the table is empty (with these
    columns). Without a seed axis ``n_seeds`` is 1 and the percentiles equal the optimum.
    """
    axes = _checked_axes(runs, axes)
    if metric not in runs.columns:
        raise ParameterError("metric", metric, "a metric column of the runs table")
    names = optimum_columns(metric)
    keys = [a for a in axes if a not in (FRICTION_AXIS, SEED_AXIS)]
    if FRICTION_AXIS not in axes:
        return _empty_optimum(runs, keys, names)
    by_seed = SEED_AXIS in axes
    data = runs.astype({metric: float, FRICTION_AXIS: float})
    grouped, group_keys = _grouped(data, keys)
    rows = []
    for key, group in grouped:
        fs, mean = _curve(group, metric)
        x_opt, y_opt, edge = parabolic_minimum(fs, mean)
        near = fs[mean <= (1.0 + NEAR_OPTIMUM) * mean.min()] if mean.size else fs
        if by_seed:
            seed_opt = np.array([parabolic_minimum(*_curve(one, metric))[0]
                                 for _, one in group.groupby(SEED_AXIS, sort=True)])
            seed_opt = seed_opt[np.isfinite(seed_opt)]
        else:
            seed_opt = np.array([x_opt])
        spread = (np.percentile(seed_opt, PERCENTILES) if seed_opt.size
                  else np.full(len(PERCENTILES), np.nan))
        row = dict(zip(group_keys, key))
        row.update({names["opt"]: x_opt, names["min"]: y_opt, names["edge"]: edge,
                    names["near_lo"]: float(near.min()) if near.size else np.nan,
                    names["near_hi"]: float(near.max()) if near.size else np.nan})
        row.update({names[f"p{q:02d}"]: float(v) for q, v in zip(PERCENTILES, spread)})
        row["n_seeds"] = int(group[SEED_AXIS].nunique()) if by_seed else 1
        rows.append(row)
    return _finish(pd.DataFrame(rows))


def optima(runs: pd.DataFrame, axes: Sequence[str],
           metrics: Sequence[str] = OPTIMUM_METRICS) -> pd.DataFrame:
    """:func:`optimum` of the first of ``metrics`` and of every other one present in ``runs``,
    joined on the axes without friction and seed: one row per grid point, the first metric's
    columns (for ``a_eff_ms2`` under their unchanged names) and ``n_seeds`` first, then each
    further metric's columns named by :func:`optimum_columns`."""
    first, *others = metrics
    table = optimum(runs, axes, first)
    keys = [a for a in _checked_axes(runs, axes) if a not in (FRICTION_AXIS, SEED_AXIS)]
    for metric in (m for m in others if m in runs.columns):
        part = optimum(runs, axes, metric).drop(columns="n_seeds")
        table = (table.merge(part, on=keys, how="left", validate="one_to_one") if keys
                 else pd.concat([table, part], axis=1))
    return table


def runs_files(directory: str | os.PathLike) -> list[Path]:
    """The files of the ``DIR/runs`` Parquet dataset, sorted (hidden and ``_`` files, such
    as an interrupted write's temporary, are not part of it)."""
    folder = Path(directory) / RUNS_FOLDER
    return sorted(p for p in folder.iterdir() if p.is_file() and not p.name.startswith((".", "_"))) \
        if folder.is_dir() else []


def runs_axes(directory: str | os.PathLike) -> list[str] | None:
    """The axes the sweep recorded in the metadata of its first runs file, if any."""
    files = runs_files(directory)
    return stored_axes(files[0]) if files else None


def read_runs(directory: str | os.PathLike) -> pd.DataFrame:
    """The runs table of the sweep in ``directory`` (all Parquet files of ``DIR/runs``)."""
    folder = Path(directory) / RUNS_FOLDER
    if not runs_files(directory):
        raise ParameterError("directory", str(directory),
                             f"must hold a non-empty {RUNS_FOLDER}/ Parquet dataset written by a sweep")
    runs = pd.read_parquet(folder)
    if runs.empty:
        raise ParameterError("directory", str(directory), f"{RUNS_FOLDER}/ holds no runs")
    return runs


def stored_axes(path: str | os.PathLike) -> list[str] | None:
    """Axes recorded in the metadata of a runs file (the sweep writes them) or of an
    aggregate file written by :func:`write_aggregates`."""
    axes = storage.read_metadata(path).get("axes")
    return list(axes) if axes is not None else None


def write_aggregates(directory: str | os.PathLike, axes: Sequence[str]) -> dict[str, Path]:
    """Read ``DIR/runs``, write ``DIR/surface.parquet`` and ``DIR/optimum.parquet`` atomically
    (the axes are recorded in their metadata); returns ``{"surface": path, "optimum": path}``.
    ``optimum.parquet`` holds the optima of :data:`OPTIMUM_METRICS` (see :func:`optima`).

    Raises :class:`~frictionride.errors.ParameterError` when ``DIR/runs`` is missing or empty.
    """
    directory = Path(directory)
    runs = read_runs(directory)
    axes = _checked_axes(runs, axes)
    tables = {"surface": (surface(runs, axes), SURFACE_FILE),
              "optimum": (optima(runs, axes), OPTIMUM_FILE)}
    return {kind: storage.write_table(frame, directory / name,
                                      {"kind": kind, "axes": axes, "n_runs": len(runs)})
            for kind, (frame, name) in tables.items()}
