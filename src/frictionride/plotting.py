"""Figures of a sweep: the paper's Fig. 12 (a ride measure against static friction force, one
line per speed) and the surface over friction x speed, from the aggregates of
:mod:`frictionride.aggregate`.

Figures are :class:`matplotlib.figure.Figure` objects on the Agg canvas; pyplot and its global
state are never touched.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from . import aggregate, folder, storage
from .aggregate import (
    FRICTION_AXIS,
    SEED_AXIS,
    SPEED_AXIS,
    matching,
    optimum_columns,
    split_unit,
    stat_column,
)
from .errors import ParameterError
from .figures import new_figure, save_png

#: (figure file stem, metric) of the figures plot_sweep draws.
FIGURE_METRICS = (("a_eff", "a_eff_ms2"), ("stick_fraction", "stick_fraction"))
#: legend texts of the optimum markers of :func:`fig12_figure`
OPTIMUM_LABEL = "optimum (bar: per-seed p05–p95)"
OPTIMUM_LABEL_ONE_SEED = "optimum"
EDGE_OPTIMUM_LABEL = "optimum at the grid edge (not refined)"
_MARKER = {"marker": "v", "markersize": 9, "linestyle": "none"}
_NEUTRAL = "0.35"

_QUANTITIES = {
    "a_eff_ms2": "effective acceleration",
    "a_max_ms2": "peak acceleration",
    "stick_fraction": "stick fraction",
    "a_wb_rms_ms2": "Wb-weighted RMS acceleration",
    "sperling_wz": "Sperling index Wz",
    FRICTION_AXIS: "static friction force Fs",
    SPEED_AXIS: "speed",
    "carbody_mass_kg": "car body mass",
    "friction_law": "friction law",
}
_UNIT_TEXT = {
    "ms2": "m/s²",
    "kmh": "km/h",
    "hz": "Hz",
    "kn": "kN",
    "n": "N",
    "mm": "mm",
    "m": "m",
    "s": "s",
    "kg": "kg",
    "": "-",
}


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


def _measure_text(metric: str) -> str:
    return _QUANTITIES.get(metric, split_unit(metric)[0].replace("_", " "))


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


def fig12_figure(
    surface: pd.DataFrame, optimum: pd.DataFrame, axes: Sequence[str], metric: str = "a_eff_ms2"
) -> Figure:
    """Ensemble mean of ``metric`` against static friction force, one line per speed (and
    per combination of any other non-seed axis), the p05-p95 band over seeds shaded and the
    optimum marked (hollow where it was clamped to the grid edge) when ``optimum`` holds one
    for ``metric``.

    A marker (a line with gid ``"optimum"``) sits on its mean curve, at the optimum friction
    and the curve's value there (:func:`on_curve`), not at the refining parabola's minimum,
    which lies below the curve between grid points (it is ``optimum.parquet``'s ``*_min_*``
    column). The legend holds one entry for the markers of every line, and one for the
    hollow ones where there are any.
    """
    keys = [a for a in axes if a not in (FRICTION_AXIS, SEED_AXIS)]
    names = optimum_columns(metric)
    marked = names["opt"] in optimum.columns and not optimum.empty
    fig = new_figure(7.5, 4.5)
    ax = fig.add_subplot()
    groups = _groups(surface, keys)
    # the curve whose minimum the optimum is (the ensemble value; the mean where absent)
    mean_column = aggregate.average_column(metric)
    if mean_column not in surface.columns:
        mean_column = stat_column(metric, "mean")
    n_seeds = int(surface["n_seeds"].max())
    drawn_edge = False
    for colour, (values, rows) in zip(_colours(len(groups)), groups):
        rows = rows.sort_values(FRICTION_AXIS)
        x = rows[FRICTION_AXIS].to_numpy(dtype=float)
        y = rows[mean_column].to_numpy(dtype=float)
        ax.plot(x, y, color=colour, marker=".", label=_combination_text(keys, values))
        if rows["n_seeds"].max() > 1:
            ax.fill_between(
                x,
                rows[stat_column(metric, "p05")],
                rows[stat_column(metric, "p95")],
                color=colour,
                alpha=0.18,
                linewidth=0,
            )
        if marked:
            drawn_edge |= _mark_optimum(ax, matching(optimum, keys, values), names, colour, x, y)
    _style(ax, label(FRICTION_AXIS), label(metric))
    average = "ensemble RMS" if mean_column != stat_column(metric, "mean") else "ensemble mean"
    if metric == "sperling_wz" and average != "ensemble mean":
        average = "ensemble Wz"
    fewest = int(surface["n_seeds"].min())
    seeds = (
        f"{n_seeds} seed{'s' if n_seeds > 1 else ''}"
        if fewest == n_seeds
        else f"{fewest} to {n_seeds} seeds a level (an adaptive sweep: the most near the optimum)"
    )
    ax.set_title(
        f"{average} over {seeds}" + (", band p05–p95" if n_seeds > 1 else ""),
        fontsize="medium",
    )
    handles, texts = ax.get_legend_handles_labels()
    if any(line.get_gid() == "optimum" for line in ax.get_lines()):
        # one entry for the markers of all lines, in a neutral colour
        handles.append(
            Line2D(
                [],
                [],
                color=_NEUTRAL,
                linewidth=2.5,
                markerfacecolor=_NEUTRAL,
                **{**_MARKER, "linestyle": "-" if n_seeds > 1 else "none"},
            )
        )
        texts.append(OPTIMUM_LABEL if n_seeds > 1 else OPTIMUM_LABEL_ONE_SEED)
        if drawn_edge:
            handles.append(
                Line2D([], [], markeredgecolor=_NEUTRAL, markerfacecolor="none", **_MARKER)
            )
            texts.append(EDGE_OPTIMUM_LABEL)
    fig.legend(handles, texts, loc="outside right upper", fontsize="small")
    return fig


def on_curve(x, y, x_at: float) -> float:
    """Value at ``x_at`` of the polyline ``y(x)`` as drawn (linear between its finite points,
    ``x`` ascending); NaN outside them."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    finite = np.isfinite(x) & np.isfinite(y)
    if not finite.any() or not np.isfinite(x_at):
        return np.nan
    return float(np.interp(x_at, x[finite], y[finite], left=np.nan, right=np.nan))


def _mark_optimum(ax, rows: pd.DataFrame, names: dict[str, str], colour, x, y) -> bool:
    """Optimum of the ensemble mean on its curve ``y(x)``, with the p05-p95 range of the
    per-seed optima; True when a marker at the grid edge (hollow) was drawn."""
    edge_drawn = False
    for _, row in rows.iterrows():
        x_opt = float(row[names["opt"]])
        y_opt = on_curve(x, y, x_opt)
        if not np.isfinite(y_opt):
            continue
        edge = bool(row[names["edge"]])
        edge_drawn |= edge
        ax.plot(
            [x_opt],
            [y_opt],
            markeredgecolor=colour,
            markerfacecolor="none" if edge else colour,
            gid="optimum",
            **_MARKER,
        )
        if row[names["p95"]] > row[names["p05"]]:
            ax.hlines(
                y_opt, row[names["p05"]], row[names["p95"]], color=colour, linewidth=2.5, alpha=0.6
            )
    return edge_drawn


def surface_figure(
    surface: pd.DataFrame, optimum: pd.DataFrame, axes: Sequence[str], metric: str = "a_eff_ms2"
) -> Figure:
    """Ensemble value of ``metric`` (the one its optimum minimises, the mean where absent)
    over static friction x speed (one panel per combination of any other non-seed axis, one
    colour scale), with the optimum curve of the effective acceleration overlaid."""
    keys = [a for a in axes if a not in (FRICTION_AXIS, SPEED_AXIS, SEED_AXIS)]
    column = aggregate.average_column(metric)
    if column not in surface.columns:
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
        mesh = ax.pcolormesh(
            table.columns.to_numpy(dtype=float),
            table.index.to_numpy(dtype=float),
            np.ma.masked_invalid(table.to_numpy(dtype=float)),
            norm=norm,
            cmap="viridis",
            shading="nearest",
        )
        best = (
            matching(optimum, keys, values).sort_values(SPEED_AXIS)
            if names["opt"] in optimum.columns
            else optimum.iloc[:0]
        )
        if not best.empty:
            if names["near_hi"] in best.columns:
                # where the mean is a plateau the optimum is noise: show how flat it is
                ax.hlines(
                    best[SPEED_AXIS],
                    best[names["near_lo"]],
                    best[names["near_hi"]],
                    colors="white",
                    linewidths=1.0,
                    alpha=0.9,
                    label="Fs within 1 % of the minimum",
                )
            ax.plot(
                best[names["opt"]],
                best[SPEED_AXIS],
                color="white",
                marker="o",
                markeredgecolor="black",
                label="optimum Fs (min. effective acceleration)",
            )
        _style(ax, label(FRICTION_AXIS), label(SPEED_AXIS))
        if keys:
            ax.set_title(_combination_text(keys, values), fontsize="medium")
    for ax in list(grid.flat)[len(panels) :]:
        ax.set_visible(False)
    fig.colorbar(
        mesh,
        ax=grid,
        label=f"{label(metric)}, "
        + ("ensemble mean" if column == stat_column(metric, "mean") else "ensemble value"),
    )
    if grid.flat[0].get_legend_handles_labels()[0]:
        fig.legend(
            *grid.flat[0].get_legend_handles_labels(), loc="outside lower center", fontsize="small"
        )
    return fig


#: line styles of :func:`optima_figure`: one per combination of the axes within a panel
_LINE_STYLES = ("-", "--", ":", "-.")
_OPTIMA_TITLE = (
    "minimum of each ride measure's ensemble value\nbars: p05–p95 of per-seed optima; "
    "hollow: at the grid edge"
)


def optima_figure(
    optimum: pd.DataFrame, axes: Sequence[str], metrics: Sequence[str] = aggregate.OPTIMUM_METRICS
) -> Figure:
    """Static friction force minimising each ride measure of ``metrics`` (effective, Wb-weighted
    acceleration, Sperling Wz) against speed: one colour per measure, the p05-p95 range of the
    per-seed optima as a bar, hollow markers where the optimum was clamped to the grid edge.
    Measures without an optimum in ``optimum`` are left out.

    Where the sweep has other axes than speed, friction and seed, the figure has one panel per
    value of the first of them (side by side, sharing the y axis, each titled with its value),
    and within a panel one line style per combination of the remaining ones (the same style
    for the same combination in every panel); without, one panel. Each line is labelled with
    its measure (and its combination of the remaining axes); the legend holds one entry per
    measure and one per line style."""
    keys = [a for a in axes if a not in (FRICTION_AXIS, SPEED_AXIS, SEED_AXIS)]
    panel_keys, style_keys = keys[:1], keys[1:]
    drawn = [
        m
        for m in metrics
        if optimum_columns(m)["opt"] in optimum.columns
        and optimum[optimum_columns(m)["opt"]].notna().any()
    ]
    panels = _groups(optimum, panel_keys)
    # one list of combinations for every panel: a line style means one combination throughout
    styles = [values for values, _ in _groups(optimum, style_keys)]
    fig = new_figure(7.5 if not panel_keys else 3.6 * len(panels) + 3.4, 4.5)
    grid = fig.subplots(1, len(panels), squeeze=False, sharex=True, sharey=True)[0]
    speeds = optimum[SPEED_AXIS].to_numpy(dtype=float)
    # bars of the measures side by side instead of on top of each other
    dodge = 0.01 * (np.nanmax(speeds) - np.nanmin(speeds) if speeds.size else 0.0)
    colours = _colours(len(drawn))
    for ax, (_, panel) in zip(grid, panels):
        for k, (colour, metric) in enumerate(zip(colours, drawn)):
            names = optimum_columns(metric)
            shift = (k - 0.5 * (len(drawn) - 1)) * dodge
            text = _measure_text(metric)
            for i, values in enumerate(styles):
                rows = matching(panel, style_keys, values).sort_values(SPEED_AXIS)
                if rows.empty:
                    continue
                v = rows[SPEED_AXIS].to_numpy(dtype=float) + shift
                opt = rows[names["opt"]].to_numpy(dtype=float)
                edge = rows[names["edge"]].to_numpy(dtype=bool)
                ax.plot(
                    v,
                    opt,
                    color=colour,
                    linestyle=_LINE_STYLES[i % 4],
                    marker="o",
                    markerfacecolor=colour,
                    markeredgecolor=colour,
                    label=text
                    + (f", {_combination_text(style_keys, values)}" if style_keys else ""),
                )
                ax.plot(
                    v[edge],
                    opt[edge],
                    linestyle="none",
                    marker="o",
                    markerfacecolor="white",
                    markeredgecolor=colour,
                )
                ax.vlines(
                    v,
                    rows[names["p05"]],
                    rows[names["p95"]],
                    color=colour,
                    linewidth=2.0,
                    alpha=0.5,
                )
    for j, (ax, (values, _)) in enumerate(zip(grid, panels)):
        _style(ax, label(SPEED_AXIS), f"optimum {label(FRICTION_AXIS)}" if j == 0 else "")
        if panel_keys:
            ax.set_title(_combination_text(panel_keys, values), fontsize="medium")
    if panel_keys:
        fig.suptitle(_OPTIMA_TITLE, fontsize="small")
    else:
        grid[0].set_title(_OPTIMA_TITLE, fontsize="small")
    if drawn:
        handles = [Line2D([], [], color=colour, marker="o", linestyle="-") for colour in colours]
        texts = [_measure_text(m) for m in drawn]
        if style_keys:
            handles += [
                Line2D([], [], color=_NEUTRAL, linestyle=_LINE_STYLES[i % 4])
                for i in range(len(styles))
            ]
            texts += [_combination_text(style_keys, values) for values in styles]
        fig.legend(handles, texts, loc="outside right upper", fontsize="small")
    return fig


def load_aggregates(
    directory: str | os.PathLike, axes: Sequence[str] | None = None
) -> tuple[pd.DataFrame, pd.DataFrame, list[str]]:
    """``(surface, optimum, axes)`` of the sweep in ``directory``.

    The aggregate files are (re)computed and written when missing, older than a file of
    ``DIR/runs``, or written for other axes than ``axes``. Without ``axes`` the axes recorded
    in ``surface.parquet`` are used, else those the sweep recorded in its runs files.
    """
    directory = Path(directory)
    surface_path = directory / aggregate.SURFACE_FILE
    optimum_path = directory / aggregate.OPTIMUM_FILE
    for path in (surface_path, optimum_path):
        if path.is_file() and not _sound_aggregate(path):
            # derived from the runs: set aside (never deleted) and made anew below
            folder.set_aside(directory, path)
    present = surface_path.is_file() and optimum_path.is_file()
    recorded = aggregate.stored_axes(surface_path) if present else None
    axes = list(axes) if axes is not None else recorded or aggregate.runs_axes(directory)
    if axes is None:
        raise ParameterError(
            "axes",
            None,
            "pass the sweep's axis columns: neither the aggregates nor the runs "
            f"files in {directory} record them",
        )
    if not present or axes != recorded or _runs_newer(directory, surface_path, optimum_path):
        aggregate.write_aggregates(directory, axes)
    return pd.read_parquet(surface_path), pd.read_parquet(optimum_path), axes


def _sound_aggregate(path: Path) -> bool:
    try:
        storage.read_verified(path)
    except storage.DamagedFileError:
        return False
    return True


def _runs_newer(directory: Path, *outputs: Path) -> bool:
    written = min(p.stat().st_mtime for p in outputs)
    return any(p.stat().st_mtime > written for p in aggregate.runs_files(directory))


def sweep_name(directory: str | os.PathLike) -> str:
    """The sweep's own name: ``name`` in ``DIR/spec.toml``, or the folder's name where there
    is no spec (a runs dataset made by hand)."""
    from .sweep import SPEC_FILE

    directory = Path(directory)
    spec_path = directory / SPEC_FILE
    if not spec_path.is_file():
        return directory.resolve().name
    return folder.load_spec(directory).name


def file_stem(name: str) -> str:
    """``name`` as the start of a file name: every run of characters other than letters,
    digits, ``.``, ``-`` and ``_`` replaced by ``_``, no leading or trailing ``.``, ``-`` or
    ``_`` (no hidden file, no option-like name), at most 100 characters; ``"sweep"`` if
    nothing is left. ``"Fig 12: 80/120 km/h"`` -> ``"Fig_12_80_120_km_h"``."""
    stem = re.sub(r"[^\w.-]+", "_", name).strip("._-")[:100].rstrip("._-")
    return stem or "sweep"


def plot_sweep(
    directory: str | os.PathLike,
    out_folder: str | os.PathLike | None = None,
    axes: Sequence[str] | None = None,
) -> list[Path]:
    """Draw the figures of the sweep in ``directory`` into ``out_folder`` (``DIR/plots``),
    each file named after the sweep, ``NAME = file_stem(sweep_name(directory))``.

    ``NAME_a_eff.png`` and ``NAME_stick_fraction.png`` (:func:`fig12_figure`: against static
    friction force, one line per speed); with three or more speeds also
    ``NAME_surface_a_eff.png`` and ``NAME_surface_stick_fraction.png``; with two or more speeds
    and the optima of the weighted measures in ``optimum.parquet`` also
    ``NAME_optima_vs_speed.png`` (:func:`optima_figure`). Every figure is drawn against static
    friction, so a sweep without a friction axis gives none. Returns the paths written.
    """
    directory = Path(directory)
    surf, opt, axes = load_aggregates(directory, axes)
    out = Path(out_folder) if out_folder is not None else directory / "plots"
    if FRICTION_AXIS not in axes:
        return []
    name = file_stem(sweep_name(directory))
    drawn = [m for m in FIGURE_METRICS if stat_column(m[1], "mean") in surf.columns]
    written = [
        save_png(fig12_figure(surf, opt, axes, metric), out / f"{name}_{stem}.png")
        for stem, metric in drawn
    ]
    if (
        SPEED_AXIS in axes
        and surf[SPEED_AXIS].nunique() >= 3
        and surf[FRICTION_AXIS].nunique() >= 2
    ):
        written += [
            save_png(surface_figure(surf, opt, axes, metric), out / f"{name}_surface_{stem}.png")
            for stem, metric in drawn
        ]
    weighted = [optimum_columns(m)["opt"] for m in aggregate.OPTIMUM_METRICS[1:]]
    if (
        SPEED_AXIS in axes
        and opt[SPEED_AXIS].nunique() >= 2
        and any(c in opt.columns and opt[c].notna().any() for c in weighted)
    ):
        written.append(save_png(optima_figure(opt, axes), out / f"{name}_optima_vs_speed.png"))
    return written
