"""Ensemble statistics of a sweep: the response surface over the grid and the static friction
force that minimises a ride measure (the minimum of the paper's Fig. 12).

Input is the runs table a sweep writes to ``DIR/runs/`` (one row per run, axis values and
summary metrics as columns). The seed axis is averaged out; the friction axis is searched for
the minimum. pandas and numpy only.

Which average over seeds: the optimum minimises the *ensemble* value of a ride measure, the
power mean that pools the seeds' equal sections into one long stretch of track
(:data:`ENSEMBLE_POWERS`: the RMS of the per-seed RMS values for the RMS accelerations, the
Wz of the seed-averaged weighted spectrum for Sperling). A section's mean square estimates
the process's mean square without bias whatever its length, so the pooled value converges to
the ride on that track quality as seeds are added; the mean of per-seed RMS values falls
short of it by about half their relative variance (Jensen), a bias that shrinks as the
section grows and is largest where the seeds disagree most (light friction), so its optimum
would depend on ``run.distance_m``. The plain mean stays in ``surface.parquet`` and is
``average="mean"`` of :func:`optimum`.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from . import folder, storage
from .errors import FolderNote, ParameterError
from .spec import OPTIMUM_MEASURES

FRICTION_AXIS = "static_friction_kn"
SEED_AXIS = "seed"
SPEED_AXIS = "speed_kmh"
#: Percentiles (numpy's linear interpolation) reported over seeds.
PERCENTILES = (5, 50, 95)

#: Summary metrics that get mean/std/p05/p50/p95 over seeds, where present in the runs table.
STATISTIC_METRICS = (
    "a_eff_ms2",
    "a_max_ms2",
    "stick_fraction",
    "stick_distance_m",
    "slip_events",
    "peak_frequency_hz",
    "hf_energy_fraction",
    "dq_min_n",
    "dq_max_n",
    "irregularity_rms_mm",
    "a_wb_rms_ms2",
    "sperling_wz",
    # the wagon's car body over its pivots (frictionride.vehicle)
    "a_eff_pivot_front_ms2",
    "a_wb_rms_pivot_front_ms2",
    "sperling_wz_pivot_front",
    "a_eff_pivot_rear_ms2",
    "a_wb_rms_pivot_rear_ms2",
    "sperling_wz_pivot_rear",
)

#: Ride measures whose optimum ``optimum.parquet`` holds side by side (where in the runs table).
OPTIMUM_METRICS = OPTIMUM_MEASURES

#: Sperling's Wz is a constant times (the weighted spectrum's integral)^0.15
#: (:func:`frictionride.comfort.sperling_wz`).
SPERLING_EXPONENT = 0.15
#: The power p in which each ride measure adds up over equal stretches of track: p = 2 (the
#: mean square) for the RMS accelerations, 1/0.15 (the weighted spectrum's integral) for
#: Sperling's Wz. Their ensemble value over seeds is the power mean (mean x^p)^(1/p).
ENSEMBLE_POWERS = {"a_eff_ms2": 2.0, "a_wb_rms_ms2": 2.0, "sperling_wz": 1.0 / SPERLING_EXPONENT}
for _side in ("front", "rear"):  # the wagon's car body over its pivots, alike
    ENSEMBLE_POWERS.update(
        {
            f"a_eff_pivot_{_side}_ms2": 2.0,
            f"a_wb_rms_pivot_{_side}_ms2": 2.0,
            f"sperling_wz_pivot_{_side}": 1.0 / SPERLING_EXPONENT,
        }
    )
#: How :func:`optimum` averages over seeds: ``"ensemble"`` (the power mean of
#: :data:`ENSEMBLE_POWERS`; the plain mean for other metrics) or ``"mean"`` (of the per-seed
#: values).
AVERAGES = ("ensemble", "mean")
DEFAULT_AVERAGE = "ensemble"

#: The bootstrap of the optimum over seeds: replicates, generator seed (numpy
#: ``default_rng``) and the two-sided confidence of its percentile interval.
BOOTSTRAP_SAMPLES = 1000
BOOTSTRAP_SEED = 0
CONFIDENCE = 0.90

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


def ensemble_power(metric: str, average: str = DEFAULT_AVERAGE) -> float:
    """The power p of the power mean over seeds that ``average`` takes of ``metric``
    (1: the plain mean)."""
    if average not in AVERAGES:
        raise ParameterError("average", average, f"one of {', '.join(AVERAGES)}")
    return ENSEMBLE_POWERS.get(metric, 1.0) if average == "ensemble" else 1.0


def ensemble_column(metric: str) -> str:
    """Column of :func:`surface` holding the ensemble value of ``metric`` (one of
    :data:`ENSEMBLE_POWERS`): ``a_eff_ens_rms_ms2``, ``a_wb_rms_ens_rms_ms2``,
    ``sperling_wz_ens``."""
    return stat_column(metric, "ens_rms" if ENSEMBLE_POWERS[metric] == 2.0 else "ens")


def average_column(metric: str, average: str = DEFAULT_AVERAGE) -> str:
    """Column of :func:`surface` holding the curve whose minimum :func:`optimum` seeks."""
    return (
        stat_column(metric, "mean")
        if ensemble_power(metric, average) == 1.0
        else ensemble_column(metric)
    )


def ensemble_average(values, power: float, axis: int = -1) -> np.ndarray:
    """Power mean ``(mean x^power)^(1/power)`` of ``values`` along ``axis``, NaN values left
    out, NaN where there are none (no warning)."""
    values = np.asarray(values, dtype=float)
    finite = ~np.isnan(values)
    count = finite.sum(axis=axis)
    powered = values if power == 1.0 else values**power
    total = np.where(finite, powered, 0.0).sum(axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    return mean if power == 1.0 else mean ** (1.0 / power)


def bootstrap_indices(
    n_seeds: int, samples: int = BOOTSTRAP_SAMPLES, seed: int = BOOTSTRAP_SEED
) -> np.ndarray:
    """The seeds each bootstrap replicate takes, as positions in the sorted seeds:
    ``numpy.random.default_rng(seed).integers(0, n_seeds, size=(samples, n_seeds))``.
    A fresh generator for every grid point and measure: each replicate draws the same seeds
    at every speed (a seed is one track, run at every speed)."""
    return np.random.default_rng(seed).integers(0, n_seeds, size=(samples, n_seeds))


#: "near the optimum": the ensemble value within this share of its minimum
NEAR_OPTIMUM = 0.01


def optimum_columns(metric: str = "a_eff_ms2") -> dict[str, str]:
    """Output column names of :func:`optimum` for ``metric``, keyed by role
    (``opt``, ``min``, ``edge``, ``near_lo``, ``near_hi``, ``ci_lo``, ``ci_hi``, ``p05``,
    ``p50``, ``p95``)."""
    base, _ = split_unit(metric)
    tag = "" if metric == "a_eff_ms2" else f"_{base}"
    names = {
        "opt": f"static_friction_opt{tag}_kn",
        "min": stat_column(metric, "min"),
        "edge": f"at_grid_edge{tag}",
        "near_lo": f"static_friction_near_opt{tag}_lo_kn",
        "near_hi": f"static_friction_near_opt{tag}_hi_kn",
        "ci_lo": f"static_friction_opt{tag}_ci_lo_kn",
        "ci_hi": f"static_friction_opt{tag}_ci_hi_kn",
    }
    for q in PERCENTILES:
        names[f"p{q:02d}"] = f"static_friction_opt{tag}_p{q:02d}_kn"
    return names


def _checked_axes(runs: pd.DataFrame, axes: Sequence[str]) -> list[str]:
    axes = list(axes)
    missing = [a for a in axes if a not in runs.columns]
    if missing or len(set(axes)) != len(axes):
        raise ParameterError(
            "axes",
            axes,
            f"distinct columns of the runs table (not found: {missing})"
            if missing
            else "distinct column names (one is repeated)",
        )
    return axes


def _grouped(runs: pd.DataFrame, keys: list[str]):
    """``runs`` grouped by ``keys`` (sorted, NaN keys kept), and the keys used: a constant
    stand-in when there are none, so that one group holds every run."""
    if not keys:
        # joined, not inserted: a wide runs table may come in many blocks
        runs = pd.concat([runs, pd.DataFrame({_GRID_KEY: 0}, index=runs.index)], axis=1)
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
    metric's unit; for the ride measures of :data:`ENSEMBLE_POWERS` also their ensemble value
    (:func:`ensemble_column`: ``a_eff_ens_rms_ms2`` = sqrt(mean a_eff^2) over seeds, the RMS
    of all the seeds' sections pooled; ``sperling_wz_ens`` = (mean Wz^(1/0.15))^0.15, the Wz
    of their mean weighted spectrum), the curve :func:`optimum` minimises. NaN metric values
    (undefined for a run) are left out of its statistics.
    """
    axes = _checked_axes(runs, axes)
    metrics = [m for m in STATISTIC_METRICS if m in runs.columns]
    data = runs.astype({m: float for m in metrics})
    if "contact_loss" in data.columns:
        data["contact_loss"] = data["contact_loss"].eq(True)  # a missing flag is no loss
    powered = {m: f"_{m}_powered" for m in metrics if m in ENSEMBLE_POWERS}
    # joined at once: a runs table of many columns (a wagon's per-wheel ones) is in many
    # blocks, where inserting columns one by one is slow (and pandas warns)
    data = pd.concat(
        [
            data,
            pd.DataFrame(
                {name: data[m] ** ENSEMBLE_POWERS[m] for m, name in powered.items()},
                index=data.index,
            ),
        ],
        axis=1,
    )
    grouped, keys = _grouped(data, [a for a in axes if a != SEED_AXIS])
    parts = {"n_seeds": grouped.size()}
    for m in metrics:
        col = grouped[m]
        parts[stat_column(m, "mean")] = col.mean()
        if m in powered:
            parts[ensemble_column(m)] = grouped[powered[m]].mean() ** (1.0 / ENSEMBLE_POWERS[m])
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
    (x0, x1, x2), (y0, y1, y2) = x[i - 1 : i + 2], y[i - 1 : i + 2]
    slope01 = (y1 - y0) / (x1 - x0)
    curvature = ((y2 - y1) / (x2 - x1) - slope01) / (x2 - x0)
    if not curvature > 0.0:
        return float(x1), float(y1), True
    # Newton form p(x) = y0 + slope01 (x - x0) + curvature (x - x0)(x - x1)
    x_min = 0.5 * (x0 + x1) - slope01 / (2.0 * curvature)
    y_min = y0 + slope01 * (x_min - x0) + curvature * (x_min - x0) * (x_min - x1)
    return float(x_min), float(y_min), False


def full_block(group: pd.DataFrame) -> pd.DataFrame:
    """The runs of one grid point that its optimum is taken from: those at the friction
    levels run with the most seeds (all of them, on a rectangular grid).

    An adaptive sweep (:mod:`frictionride.adaptive`) adds seeds near the optimum only, so a
    point's levels far from it hold fewer seeds; their curve there is another ensemble's,
    noisier, and a minimum or a bootstrap replicate's would compare unlike averages. They
    stay in :func:`surface`, each with its own ``n_seeds``."""
    if SEED_AXIS not in group.columns:
        return group
    counts = group.groupby(FRICTION_AXIS, sort=True)[SEED_AXIS].nunique()
    if counts.nunique() <= 1:
        return group
    full = counts.index[counts == counts.max()]
    return group[group[FRICTION_AXIS].isin(full)]


def _seed_cube(group: pd.DataFrame, metric: str, by_seed: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(friction_kn, values)`` of one grid point: the sorted frictions and ``metric`` as a
    (friction, seed) array over the sorted seeds, NaN where a run is missing or undefined."""
    if by_seed:
        table = (
            group.groupby([FRICTION_AXIS, SEED_AXIS], sort=True)[metric].mean().unstack(SEED_AXIS)
        )
    else:
        table = group.groupby(FRICTION_AXIS, sort=True)[metric].mean().to_frame()
    return table.index.to_numpy(dtype=float), table.to_numpy(dtype=float)


def _curve_minimum(friction_kn: np.ndarray, curve: np.ndarray) -> tuple[float, float, bool]:
    """:func:`parabolic_minimum` of a curve over the friction grid, NaN points left out."""
    finite = ~np.isnan(curve)
    return parabolic_minimum(friction_kn[finite], curve[finite])


def _bootstrap_optima(
    friction_kn: np.ndarray, values: np.ndarray, power: float, indices: np.ndarray
) -> np.ndarray:
    """The optimum of every bootstrap replicate: the seeds (columns of ``values``) each row
    of ``indices`` takes, averaged and minimised as :func:`optimum` does."""
    curves = ensemble_average(values[:, indices], power).T  # (replicate, friction)
    return np.array([_curve_minimum(friction_kn, c)[0] for c in curves])


def _empty_optimum(runs: pd.DataFrame, keys: list[str], names: dict[str, str]) -> pd.DataFrame:
    frame = runs[keys].iloc[:0].copy()
    for role, name in names.items():
        frame[name] = pd.Series(dtype=bool if role == "edge" else float)
    frame["n_seeds"] = pd.Series(dtype="int64")
    return frame.reset_index(drop=True)


def optimum(
    runs: pd.DataFrame,
    axes: Sequence[str],
    metric: str = "a_eff_ms2",
    average: str = DEFAULT_AVERAGE,
    bootstrap_samples: int = BOOTSTRAP_SAMPLES,
    bootstrap_seed: int = BOOTSTRAP_SEED,
    confidence: float = CONFIDENCE,
) -> pd.DataFrame:
    """Static friction force that minimises the ensemble value of ``metric`` over seeds, at
    every point of the grid without the friction and seed axes (for Fig. 12: at every speed).

    The curve minimised is ``average`` over seeds at every grid friction: ``"ensemble"`` (the
    default) the power mean of :data:`ENSEMBLE_POWERS` (for ``a_eff_ms2`` sqrt(mean a_eff^2),
    :func:`surface`'s ``a_eff_ens_rms_ms2``; see the module's docstring for why), ``"mean"``
    the mean of the per-seed values (``a_eff_mean_ms2``).

    Columns (for ``a_eff_ms2``; see :func:`optimum_columns` for other metrics):
    ``static_friction_opt_kn`` (vertex of the parabola through the lowest grid point of the
    curve and its neighbours), ``a_eff_min_ms2`` (the parabola's value there),
    ``at_grid_edge`` (True when not refined: the minimum lies at an end of the friction axis,
    or the three points do not bend upward; the grid point is reported then),
    ``static_friction_opt_ci_lo_kn`` / ``_ci_hi_kn`` (the :data:`CONFIDENCE` percentile
    interval of the same estimate over ``bootstrap_samples`` replicates of the seeds drawn
    with replacement, :func:`bootstrap_indices` with ``bootstrap_seed``: reproducible; NaN
    with fewer than two seeds), ``static_friction_opt_p05_kn`` / ``_p50_`` / ``_p95_``
    (percentiles over seeds of every seed's own refined optimum: the spread of one track's
    answer, not the uncertainty of the ensemble's), ``static_friction_near_opt_lo_kn`` /
    ``_hi_kn`` (the lowest and highest grid friction whose curve lies within
    :data:`NEAR_OPTIMUM` of its minimum: a wide range, or one reaching the end of the axis,
    says the curve is a plateau and the optimum itself is noise) and ``n_seeds``.

    Without a friction axis there is nothing to minimise over: the table is empty (with these
    columns). Without a seed axis ``n_seeds`` is 1 and the percentiles equal the optimum.
    Where a point's friction levels hold unequal numbers of seeds (an adaptive sweep), all
    of this is taken over :func:`full_block`, the levels with the most seeds, and
    ``n_seeds`` counts those seeds.
    """
    axes = _checked_axes(runs, axes)
    if metric not in runs.columns:
        raise ParameterError("metric", metric, "a metric column of the runs table")
    power = ensemble_power(metric, average)
    if (
        isinstance(bootstrap_samples, bool)
        or not isinstance(bootstrap_samples, (int, np.integer))
        or bootstrap_samples < 1
    ):
        raise ParameterError("bootstrap_samples", bootstrap_samples, "an integer >= 1")
    if (
        isinstance(bootstrap_seed, bool)
        or not isinstance(bootstrap_seed, (int, np.integer))
        or bootstrap_seed < 0
    ):
        raise ParameterError("bootstrap_seed", bootstrap_seed, "an integer >= 0")
    if (
        isinstance(confidence, bool)
        or not isinstance(confidence, (int, float))
        or not 0.0 < confidence < 1.0
    ):
        raise ParameterError("confidence", confidence, "a number in (0, 1)")
    names = optimum_columns(metric)
    keys = [a for a in axes if a not in (FRICTION_AXIS, SEED_AXIS)]
    if FRICTION_AXIS not in axes:
        return _empty_optimum(runs, keys, names)
    by_seed = SEED_AXIS in axes
    data = runs.astype({metric: float, FRICTION_AXIS: float})
    grouped, group_keys = _grouped(data, keys)
    tail = 50.0 * (1.0 - confidence)
    rows = []
    for key, group in grouped:
        group = full_block(group) if by_seed else group
        fs, values = _seed_cube(group, metric, by_seed)
        curve = ensemble_average(values, power)
        x_opt, y_opt, edge = _curve_minimum(fs, curve)
        finite = ~np.isnan(curve)
        fs_finite, curve_finite = fs[finite], curve[finite]
        near = (
            fs_finite[curve_finite <= (1.0 + NEAR_OPTIMUM) * curve_finite.min()]
            if curve_finite.size
            else fs_finite
        )
        seed_opt = np.array([_curve_minimum(fs, column)[0] for column in values.T])
        seed_opt = seed_opt[np.isfinite(seed_opt)]
        spread = (
            np.percentile(seed_opt, PERCENTILES)
            if seed_opt.size
            else np.full(len(PERCENTILES), np.nan)
        )
        ci = np.full(2, np.nan)
        if values.shape[1] >= 2:
            replicates = _bootstrap_optima(
                fs,
                values,
                power,
                bootstrap_indices(values.shape[1], bootstrap_samples, bootstrap_seed),
            )
            replicates = replicates[np.isfinite(replicates)]
            if replicates.size:
                ci = np.percentile(replicates, [tail, 100.0 - tail])
        row = dict(zip(group_keys, key))
        row.update(
            {
                names["opt"]: x_opt,
                names["min"]: y_opt,
                names["edge"]: edge,
                names["near_lo"]: float(near.min()) if near.size else np.nan,
                names["near_hi"]: float(near.max()) if near.size else np.nan,
                names["ci_lo"]: float(ci[0]),
                names["ci_hi"]: float(ci[1]),
            }
        )
        row.update({names[f"p{q:02d}"]: float(v) for q, v in zip(PERCENTILES, spread)})
        row["n_seeds"] = int(group[SEED_AXIS].nunique()) if by_seed else 1
        rows.append(row)
    return _finish(pd.DataFrame(rows))


def optima(
    runs: pd.DataFrame, axes: Sequence[str], metrics: Sequence[str] = OPTIMUM_METRICS, **options
) -> pd.DataFrame:
    """:func:`optimum` of the first of ``metrics`` and of every other one present in ``runs``,
    joined on the axes without friction and seed: one row per grid point, the first metric's
    columns (for ``a_eff_ms2`` under their unchanged names) and ``n_seeds`` first, then each
    further metric's columns named by :func:`optimum_columns`. ``options`` go to
    :func:`optimum` (``average``, ``bootstrap_samples``, ``bootstrap_seed``)."""
    first, *others = metrics
    table = optimum(runs, axes, first, **options)
    keys = [a for a in _checked_axes(runs, axes) if a not in (FRICTION_AXIS, SEED_AXIS)]
    for metric in (m for m in others if m in runs.columns):
        part = optimum(runs, axes, metric, **options).drop(columns="n_seeds")
        table = (
            table.merge(part, on=keys, how="left", validate="one_to_one")
            if keys
            else pd.concat([table, part], axis=1)
        )
    return table


def matching(frame: pd.DataFrame, keys: Sequence[str], values: Sequence) -> pd.DataFrame:
    """The rows of ``frame`` whose ``keys`` hold ``values`` (a NaN value matches NaN)."""
    mask = np.ones(len(frame), dtype=bool)
    for k, v in zip(keys, values):
        column = frame[k]
        mask &= (column.isna() if pd.isna(v) else column == v).to_numpy()
    return frame[mask]


def runs_files(directory: str | os.PathLike) -> list[Path]:
    """The files of the ``DIR/runs`` Parquet dataset, sorted (hidden and ``_`` files, such
    as an interrupted write's temporary, are not part of it)."""
    return folder.runs_files(directory)


def runs_axes(directory: str | os.PathLike) -> list[str] | None:
    """The axes the sweep recorded in the metadata of its first runs file, if any."""
    files = runs_files(directory)
    return stored_axes(files[0]) if files else None


def runs_frame(tables) -> pd.DataFrame:
    """One runs DataFrame from group tables (pyarrow, keyed by group id), in group-id order:
    how a folder's files and an in-memory sweep become the same table."""
    import pyarrow as pa

    frame = pa.concat_tables(
        [tables[g] for g in sorted(tables)], promote_options="default"
    ).to_pandas()
    # files of earlier versions kept the runs' parameters in pandas' attrs too, which pandas
    # deep-copies into every frame an operation makes; the files' own metadata has them
    frame.attrs = {}
    return frame


def read_runs(directory: str | os.PathLike) -> pd.DataFrame:
    """The runs table of the sweep in ``directory`` (all Parquet files of ``DIR/runs``)."""
    if not runs_files(directory):
        raise ParameterError(
            "directory",
            str(directory),
            f"must hold a non-empty {RUNS_FOLDER}/ Parquet dataset written by a sweep",
        )
    # every file verified (rows and checksum as recorded, named after its group, no run twice)
    state = folder.require_clean(directory, keep_tables=True)
    for note in state.notes():
        warnings.warn(note, FolderNote, stacklevel=2)
    runs = runs_frame({g: c.table for g, c in state.sound.items()})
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
    ``optimum.parquet`` holds the optima of :data:`OPTIMUM_METRICS` (see :func:`optima`), with
    the average and the bootstrap that made them in its metadata.

    Raises :class:`~frictionride.errors.ParameterError` when ``DIR/runs`` is missing or empty.
    """
    directory = Path(directory)
    runs = read_runs(directory)
    axes = _checked_axes(runs, axes)
    tables = {
        "surface": (surface(runs, axes), SURFACE_FILE, {}),
        "optimum": (
            optima(runs, axes),
            OPTIMUM_FILE,
            {
                "average": DEFAULT_AVERAGE,
                "bootstrap": {
                    "samples": BOOTSTRAP_SAMPLES,
                    "generator_seed": BOOTSTRAP_SEED,
                    "confidence": CONFIDENCE,
                },
            },
        ),
    }
    return {
        kind: storage.write_table(
            frame,
            directory / name,
            {"kind": kind, "axes": axes, "n_runs": len(runs), **extra},
            checksum=True,
        )
        for kind, (frame, name, extra) in tables.items()
    }
