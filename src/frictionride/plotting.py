"""Figures of a sweep: the paper's Fig. 12 (a ride measure against static friction force, one
line per speed) and the surface over friction x speed, from the aggregates of
:mod:`frictionride.aggregate`.

Figures are :class:`matplotlib.figure.Figure` objects on the Agg canvas; pyplot and its global
state are never touched.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from . import aggregate
from .aggregate import FRICTION_AXIS, SEED_AXIS, optimum_columns, split_unit, stat_column
from .errors import ParameterError
from .figures import new_figure, save_png

SPEED_AXIS = "speed_kmh"
#: (figure file stem, metric) of the figures plot_sweep draws.
FIGURE_METRICS = (("a_eff", "a_eff_ms2"), ("stick_fraction", "stick_fraction"))

_QUANTITIES = {
    "a_eff_ms2": "effective acceleration",
    "a_max_ms2": "peak acceleration",
    "stick_fraction": "stick fraction",
    "a_wb_rms_ms2": "Wb-weighted RMS acceleration",
    "sperling_wz": "Sperling index Wz",
    FRICTION_AXIS: "static friction force Fs",
    SPEED_AXIS: "speed",
    "carbody_mass_kg": "car body mass",
}
_UNIT_TEXT = {"ms2": "m/s²", "kmh": "km/h", "hz": "Hz", "kn": "kN", "n": "N", "mm": "mm",
              "m": "m", "s": "s", "kg": "kg", "": "-"}


def label(column: str) -> str:
    """Axis label with unit: ``"speed_kmh"`` -> ``"speed [km/h]"``."""
    base, unit = split_unit(column)
    return f"{_QUANTITIES.get(column, base.replace('_', ' '))} [{_UNIT_TEXT[unit]}]"


def _value_text(column: str, value) -> str:
    base, unit = split_unit(column)
    number = f"{value:g}" if isinstance(value, (int, float, np.number)) else str(value)
    if column == SPEED_AXIS:
        return f"{number} km/h"
    name = _QUANTITIES.get(column, base.replace("_", " "))
    return f"{name} {number} {_UNIT_TEXT[unit]}" if unit else f"{name} {number}"


def _combination_text(keys: Sequence[str], values: Sequence) -> str:
    return ", ".join(_value_text(k, v) for k, v in zip(keys, values)) or "all runs"


def _style(ax, xlabel: str, ylabel: str) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3, linewidth=0.6)


def _colours(n: int):
    from matplotlib import colormaps

    if n <= 10:
        return [colormaps["tab10"](i) for i in range(n)]
    return list(colormaps["viridis"](np.linspace(0.0, 0.9, n)))


def _groups(frame: pd.DataFrame, keys: list[str]):
    """(values tuple, rows) for every combination of ``keys``, sorted; one group if none."""
    if not keys:
        return [((), frame)]
    return list(frame.groupby(keys, sort=True, dropna=False))


def _matching(frame: pd.DataFrame, keys: Sequence[str], values: Sequence) -> pd.DataFrame:
    mask = np.ones(len(frame), dtype=bool)
    for k, v in zip(keys, values):
        mask &= (frame[k] == v).to_numpy()
    return frame[mask]


def fig12_figure(surface: pd.DataFrame, optimum: pd.DataFrame, axes: Sequence[str],
                 metric: str = "a_eff_ms2") -> Figure:
    """Ensemble mean of ``metric`` against static friction force, one line per speed (and
    per combination of any other non-seed axis), the p05-p95 band over seeds shaded and the
    optimum marked (hollow where it was clamped to the grid edge) when ``optimum`` holds one
    for ``metric``."""
    keys = [a for a in axes if a not in (FRICTION_AXIS, SEED_AXIS)]
    names = optimum_columns(metric)
    marked = names["opt"] in optimum.columns and not optimum.empty
    fig = new_figure(7.5, 4.5)
    ax = fig.add_subplot()
    groups = _groups(surface, keys)
    for colour, (values, rows) in zip(_colours(len(groups)), groups):
        rows = rows.sort_values(FRICTION_AXIS)
        x = rows[FRICTION_AXIS].to_numpy(dtype=float)
        ax.plot(x, rows[stat_column(metric, "mean")], color=colour, marker=".",
                label=_combination_text(keys, values))
        if rows["n_seeds"].max() > 1:
            ax.fill_between(x, rows[stat_column(metric, "p05")], rows[stat_column(metric, "p95")],
                            color=colour, alpha=0.18, linewidth=0)
        if marked:
            _mark_optimum(ax, _matching(optimum, keys, values), names, colour)
    _style(ax, label(FRICTION_AXIS), label(metric))
    n_seeds = int(surface["n_seeds"].max())
    ax.set_title(f"ensemble mean over {n_seeds} seed{'s' if n_seeds > 1 else ''}"
                 + (", band p05–p95" if n_seeds > 1 else ""), fontsize="medium")
    fig.legend(loc="outside right upper", fontsize="small")
    return fig


def _mark_optimum(ax, rows: pd.DataFrame, names: dict[str, str], colour) -> None:
    """Optimum of the ensemble mean, with the p05-p95 range of the per-seed optima."""
    for _, row in rows.iterrows():
        edge = bool(row[names["edge"]])
        ax.plot(row[names["opt"]], row[names["min"]], marker="v", markersize=9,
                markeredgecolor=colour, markerfacecolor="none" if edge else colour,
                linestyle="none")
        if row[names["p95"]] > row[names["p05"]]:
            ax.hlines(row[names["min"]], row[names["p05"]], row[names["p95"]], color=colour,
                      linewidth=2.5, alpha=0.6)


def surface_figure(surface: pd.DataFrame, optimum: pd.DataFrame, axes: Sequence[str],
                   metric: str = "a_eff_ms2") -> Figure:
    """Ensemble mean of ``metric`` over static friction x speed (one panel per combination of
    any other non-seed axis, one colour scale), with the optimum curve of the effective
    acceleration overlaid."""
    keys = [a for a in axes if a not in (FRICTION_AXIS, SPEED_AXIS, SEED_AXIS)]
    column = stat_column(metric, "mean")
    panels = _groups(surface, keys)
    ncols = min(len(panels), 3)
    nrows = -(-len(panels) // ncols)
    fig = new_figure(4.2 * ncols + 1.5, 3.6 * nrows + 0.6)
    grid = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    norm = Normalize(np.nanmin(surface[column]), np.nanmax(surface[column]))
    names = optimum_columns("a_eff_ms2")
    mesh = None
    for ax, (values, rows) in zip(grid.flat, panels):
        table = rows.pivot(index=SPEED_AXIS, columns=FRICTION_AXIS, values=column)
        mesh = ax.pcolormesh(table.columns.to_numpy(dtype=float), table.index.to_numpy(dtype=float),
                             np.ma.masked_invalid(table.to_numpy(dtype=float)), norm=norm,
                             cmap="viridis", shading="nearest")
        best = _matching(optimum, keys, values).sort_values(SPEED_AXIS) \
            if names["opt"] in optimum.columns else optimum.iloc[:0]
        if not best.empty:
            if names["near_hi"] in best.columns:
                # where the mean is a plateau the optimum is noise: show how flat it is
                ax.hlines(best[SPEED_AXIS], best[names["near_lo"]], best[names["near_hi"]],
                          colors="white", linewidths=1.0, alpha=0.9,
                          label="Fs within 1 % of the minimum")
            ax.plot(best[names["opt"]], best[SPEED_AXIS], color="white", marker="o",
                    markeredgecolor="black", label="optimum Fs (min. effective acceleration)")
        _style(ax, label(FRICTION_AXIS), label(SPEED_AXIS))
        if keys:
            ax.set_title(_combination_text(keys, values), fontsize="medium")
    for ax in list(grid.flat)[len(panels):]:
        ax.set_visible(False)
    fig.colorbar(mesh, ax=grid, label=f"{label(metric)}, ensemble mean")
    if grid.flat[0].get_legend_handles_labels()[0]:
        fig.legend(*grid.flat[0].get_legend_handles_labels(), loc="outside lower center",
                   fontsize="small")
    return fig


def optima_figure(optimum: pd.DataFrame, axes: Sequence[str],
                  metrics: Sequence[str] = aggregate.OPTIMUM_METRICS) -> Figure:
    """Static friction force minimising each ride measure of ``metrics`` (effective, Wb-weighted
    acceleration, Sperling Wz) against speed: one colour per measure, one line style per
    combination of any other non-seed axis, the p05-p95 range of the per-seed optima as a
    bar, hollow markers where the optimum was clamped to the grid edge. Measures without an
    optimum in ``optimum`` are left out."""
    keys = [a for a in axes if a not in (FRICTION_AXIS, SPEED_AXIS, SEED_AXIS)]
    drawn = [m for m in metrics if optimum_columns(m)["opt"] in optimum.columns
             and optimum[optimum_columns(m)["opt"]].notna().any()]
    groups = _groups(optimum, keys)
    fig = new_figure(7.5, 4.5)
    ax = fig.add_subplot()
    speeds = optimum[SPEED_AXIS].to_numpy(dtype=float)
    # bars of the measures side by side instead of on top of each other
    dodge = 0.01 * (np.nanmax(speeds) - np.nanmin(speeds) if speeds.size else 0.0)
    for k, (colour, metric) in enumerate(zip(_colours(len(drawn)), drawn)):
        names = optimum_columns(metric)
        shift = (k - 0.5 * (len(drawn) - 1)) * dodge
        for i, (values, rows) in enumerate(groups):
            rows = rows.sort_values(SPEED_AXIS)
            v = rows[SPEED_AXIS].to_numpy(dtype=float) + shift
            opt = rows[names["opt"]].to_numpy(dtype=float)
            edge = rows[names["edge"]].to_numpy(dtype=bool)
            text = _QUANTITIES.get(metric, split_unit(metric)[0].replace("_", " "))
            ax.plot(v, opt, color=colour, linestyle=("-", "--", ":", "-.")[i % 4], marker="o",
                    markerfacecolor=colour, markeredgecolor=colour,
                    label=text + (f", {_combination_text(keys, values)}" if keys else ""))
            ax.plot(v[edge], opt[edge], linestyle="none", marker="o", markerfacecolor="white",
                    markeredgecolor=colour)
            ax.vlines(v, rows[names["p05"]], rows[names["p95"]], color=colour, linewidth=2.0,
                      alpha=0.5)
    _style(ax, label(SPEED_AXIS), f"optimum {label(FRICTION_AXIS)}")
    ax.set_title("minimum of each ensemble-mean ride measure\nbars: p05–p95 of per-seed "
                 "optima; hollow: at the grid edge", fontsize="small")
    if drawn:
        fig.legend(loc="outside right upper", fontsize="small")
    return fig


def load_aggregates(directory: str | os.PathLike, axes: Sequence[str] | None = None
                    ) -> tuple[pd.DataFrame, pd.DataFrame, list[str]]:
    """``(surface, optimum, axes)`` of the sweep in ``directory``.

    The aggregate files are (re)computed and written when missing, older than a file of
    ``DIR/runs``, or written for other axes than ``axes``. Without ``axes`` the axes recorded
    in ``surface.parquet`` are used, else those the sweep recorded in its runs files.
    """
    directory = Path(directory)
    surface_path = directory / aggregate.SURFACE_FILE
    optimum_path = directory / aggregate.OPTIMUM_FILE
    present = surface_path.is_file() and optimum_path.is_file()
    recorded = aggregate.stored_axes(surface_path) if present else None
    axes = list(axes) if axes is not None else recorded or aggregate.runs_axes(directory)
    if axes is None:
        raise ParameterError(
            "axes", None, "pass the sweep's axis columns: neither the aggregates nor the runs "
            f"files in {directory} record them")
    if not present or axes != recorded or _runs_newer(directory, surface_path, optimum_path):
        aggregate.write_aggregates(directory, axes)
    return pd.read_parquet(surface_path), pd.read_parquet(optimum_path), axes


def _runs_newer(directory: Path, *outputs: Path) -> bool:
    written = min(p.stat().st_mtime for p in outputs)
    return any(p.stat().st_mtime > written for p in aggregate.runs_files(directory))


def plot_sweep(directory: str | os.PathLike, out_folder: str | os.PathLike | None = None,
               axes: Sequence[str] | None = None) -> list[Path]:
    """Draw the figures of the sweep in ``directory`` into ``out_folder`` (``DIR/plots``).

    ``fig12_a_eff.png`` and ``fig12_stick_fraction.png`` (against static friction force, one
    line per speed); with three or more speeds also ``surface_a_eff.png`` and
    ``surface_stick_fraction.png``; with two or more speeds and the optima of the weighted
    measures in ``optimum.parquet`` also ``optima_vs_speed.png`` (:func:`optima_figure`).
    Every figure is drawn against static friction, so a sweep without a friction axis gives
    none. Returns the paths written.
    """
    directory = Path(directory)
    surf, opt, axes = load_aggregates(directory, axes)
    out = Path(out_folder) if out_folder is not None else directory / "plots"
    if FRICTION_AXIS not in axes:
        return []
    drawn = [m for m in FIGURE_METRICS if stat_column(m[1], "mean") in surf.columns]
    written = [save_png(fig12_figure(surf, opt, axes, metric), out / f"fig12_{stem}.png")
               for stem, metric in drawn]
    if (SPEED_AXIS in axes and surf[SPEED_AXIS].nunique() >= 3
            and surf[FRICTION_AXIS].nunique() >= 2):
        written += [save_png(surface_figure(surf, opt, axes, metric),
                                out / f"surface_{stem}.png") for stem, metric in drawn]
    weighted = [optimum_columns(m)["opt"] for m in aggregate.OPTIMUM_METRICS[1:]]
    if (SPEED_AXIS in axes and opt[SPEED_AXIS].nunique() >= 2
            and any(c in opt.columns and opt[c].notna().any() for c in weighted)):
        written.append(save_png(optima_figure(opt, axes), out / "optima_vs_speed.png"))
    return written
