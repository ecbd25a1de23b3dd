"""Figures of one run, from the series Parquet that ``frictionride simulate --out`` writes:
the paper's Figs. 3-11.

- :func:`irregularity_figure`: the irregularity over the section (Fig. 3);
- :func:`acceleration_figure`: car body acceleration against time (Figs. 4, 6);
- :func:`spectrum_figure`: its amplitude spectrum, one or more runs (Figs. 5, 7, 11);
- :func:`forces_figure`: friction and elastic forces in the suspension, the whole run and a
  zoom of a few seconds with the stick phases shaded (Figs. 8, 9);
- :func:`relative_velocity_figure`: relative velocity, stick phases shaded (Fig. 10).

Figures are :class:`matplotlib.figure.Figure` objects on the Agg canvas; pyplot and its global
state are never touched. Series columns carry SI units (see docs/guide/outputs.md); the figures show forces
in kN and the irregularity in mm.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from . import storage
from .errors import ParameterError
from .metrics import amplitude_spectrum

#: ``kind`` in the metadata of a series written by ``frictionride simulate --out``.
RUN_SERIES_KIND = "run_series"
DPI = 150
#: (file name, what it shows) of the figures :func:`plot_run` writes, in order.
RUN_FIGURES = (
    ("irregularity.png", "irregularity over the section (Fig. 3)"),
    ("carbody_acceleration.png", "car body acceleration against time (Figs. 4, 6)"),
    ("carbody_spectrum.png", "amplitude spectrum of the car body acceleration (Figs. 5, 7, 11)"),
    (
        "suspension_forces.png",
        "friction and elastic forces in the suspension, whole run and a zoom (Figs. 8, 9)",
    ),
    ("relative_velocity.png", "relative velocity, stick phases shaded (Fig. 10)"),
)

STICK_COLOUR = "tab:orange"
#: opacity of the stick shading: strong enough to see under the curves, light enough to read them
STICK_ALPHA = 0.5
#: seconds shown by the zoom of :func:`forces_figure`
ZOOM_S = 2.0
#: time bins of the whole-run friction force envelope
_ENVELOPE_BINS = 200
_T_LABEL = "time t [s]"


@dataclass(frozen=True)
class RunSeries:
    """A run read back from its series Parquet: the evaluated section's ``series`` (the
    lead-in dropped), the resolved ``parameters`` and the run's ``summary``."""

    series: pd.DataFrame
    parameters: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)
    path: Path | None = None

    @property
    def speed_kmh(self) -> float:
        return float(self.parameters.get("run.speed_kmh", speed_ms_of(self.series) * 3.6))

    @property
    def friction(self) -> bool:
        return bool(self.parameters.get("vehicle.friction", True))

    @property
    def static_friction_n(self) -> float | None:
        kn = self.summary.get("static_friction_kn")
        return None if kn is None or not self.friction else 1e3 * float(kn)

    @property
    def kinetic_friction_n(self) -> float | None:
        kn = self.summary.get("kinetic_friction_kn")
        return None if kn is None or not self.friction else 1e3 * float(kn)

    @property
    def wavelength_band_m(self) -> tuple[float, float]:
        """(shortest, longest) wavelength of the synthesised irregularity, m."""
        return (
            float(self.parameters.get("irregularity.wavelength_min_m", 3.0)),
            float(self.parameters.get("irregularity.wavelength_max_m", 120.0)),
        )

    @property
    def label(self) -> str:
        """``"120 km/h, Fs 6.61 kN"`` or ``"60 km/h, no friction"``."""
        fs = self.static_friction_n
        friction = "no friction" if fs is None else f"Fs {fs / 1e3:.3g} kN"
        return f"{self.speed_kmh:g} km/h, {friction}"

    @property
    def title(self) -> str:
        if self.parameters.get("irregularity.profile_path"):
            track = "measured profile"
        else:
            track = (
                f"{self.parameters.get('irregularity.level', 'low')} level, "
                f"seed {self.parameters.get('irregularity.seed', 0)}"
            )
        return f"{self.label} ({track})"


def read_run(path: str | os.PathLike) -> RunSeries:
    """The run series at ``path`` (written by ``frictionride simulate --out``), restricted to
    its evaluated section, its content checked against the checksum it recorded (and its
    bytes against a whole-file checksum beside it, if it has one). Raises
    :class:`ParameterError` for any other file, and for a damaged one."""
    path = Path(path)
    _metadata(path)  # a file that is not Parquet at all is refused as such
    try:
        table, meta, _ = storage.read_verified(path)
    except storage.DamagedFileError as exc:
        raise ParameterError("TARGET", str(path), f"is damaged: {exc}") from None
    if meta.get("kind") != RUN_SERIES_KIND:
        raise ParameterError(
            "TARGET",
            str(path),
            f"is a Parquet file of kind {meta.get('kind')!r}, not a run series "
            "written by `frictionride simulate --out`",
        )
    parameters = meta.get("parameters", {})
    summary = meta.get("summary", {})
    start_m = summary.get("section_start_m", parameters.get("run.lead_in_m", 0.0))
    series = section_of(table.to_pandas(), start_m)
    if len(series) < 2:
        raise ParameterError(
            "TARGET", str(path), "holds fewer than two samples of the evaluated section"
        )
    return RunSeries(series, parameters, summary, path)


def _metadata(path: Path) -> dict:
    try:
        return storage.read_metadata(path)
    except (OSError, ValueError) as exc:  # pyarrow's ArrowInvalid is a ValueError
        raise ParameterError("TARGET", str(path), f"cannot be read as Parquet ({exc})") from None


def section_of(series: pd.DataFrame, lead_in_m: float = 0.0) -> pd.DataFrame:
    """The rows of the evaluated section, ``x_m >= lead_in_m`` (to a millionth of a step)."""
    if not lead_in_m:
        return series
    x = series["x_m"].to_numpy()
    step = float(np.median(np.diff(x))) if x.size > 1 else 0.0
    return series[x >= lead_in_m - 1e-6 * step].reset_index(drop=True)


def speed_ms_of(series: pd.DataFrame) -> float:
    """Speed of a run from its series (x = V t), m/s."""
    t = series["t_s"].to_numpy()
    x = series["x_m"].to_numpy()
    return float((x[-1] - x[0]) / (t[-1] - t[0]))


def time_step_of(series: pd.DataFrame) -> float:
    """Sampling interval of a series (every N-th step kept: N dt), s."""
    t = series["t_s"].to_numpy()
    return float((t[-1] - t[0]) / (t.size - 1))


# --------------------------------------------------------------------------------------
# figures


def new_figure(width_in: float = 7.5, height_in: float = 3.8) -> Figure:
    """The package's figure: constrained layout (room for outside legends and colourbars),
    an Agg canvas, :data:`DPI`. The sweep figures of :mod:`frictionride.plotting` use it too."""
    fig = Figure(figsize=(width_in, height_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _axes(fig: Figure, xlabel: str, ylabel: str, title: str | None):
    ax = fig.add_subplot()
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3, linewidth=0.6)
    if title:
        ax.set_title(title, fontsize="medium")
    return ax


def irregularity_figure(series: pd.DataFrame, title: str | None = None) -> Figure:
    """Irregularity r (mm) against distance (m), with its RMS and peak over the series."""
    x = series["x_m"].to_numpy()
    r_mm = series["r_m"].to_numpy() * 1e3
    fig = new_figure()
    ax = _axes(fig, "distance x [m]", "irregularity r [mm]", title)
    ax.plot(x, r_mm, linewidth=0.7, color="tab:blue")
    ax.axhline(0.0, color="black", linewidth=0.5)
    rms = float(np.sqrt(np.mean(r_mm**2)))
    ax.text(
        0.01,
        0.97,
        f"RMS {rms:.3g} mm, peak {np.max(np.abs(r_mm)):.4g} mm",
        transform=ax.transAxes,
        va="top",
        fontsize="small",
    )
    ax.set_xlim(x[0], x[-1])
    return fig


def acceleration_figure(series: pd.DataFrame, title: str | None = None) -> Figure:
    """Car body acceleration (m/s²) against time (s), with its RMS (effective acceleration)."""
    t = series["t_s"].to_numpy()
    ac = series["ac_ms2"].to_numpy()
    fig = new_figure()
    ax = _axes(fig, _T_LABEL, "car body acceleration [m/s²]", title)
    ax.plot(t, ac, linewidth=0.6, color="tab:blue")
    ax.text(
        0.01,
        0.97,
        f"RMS {np.sqrt(np.mean(ac**2)):.3g} m/s², peak {np.max(np.abs(ac)):.3g} m/s²",
        transform=ax.transAxes,
        va="top",
        fontsize="small",
    )
    ax.set_xlim(t[0], t[-1])
    return fig


def spectrum_figure(
    runs: Sequence[tuple[str, pd.DataFrame]],
    wavelength_min_m: float = 3.0,
    f_max_hz: float | None = None,
    title: str | None = None,
) -> Figure:
    """Amplitude spectrum of the car body acceleration of each ``(label, series)``
    (:func:`frictionride.metrics.amplitude_spectrum`, Hann window), with a dashed line at the
    highest frequency the irregularity excites, V / ``wavelength_min_m``, for each speed.

    ``f_max_hz`` defaults to three times the highest of those frequencies.
    """
    cutoffs = [speed_ms_of(s) / wavelength_min_m for _, s in runs]
    f_max = f_max_hz if f_max_hz is not None else 3.0 * max(cutoffs)
    fig = new_figure()
    ax = _axes(fig, "frequency [Hz]", "amplitude of car body acceleration [m/s²]", title)
    for i, ((name, series), cutoff) in enumerate(zip(runs, cutoffs)):
        colour = f"C{i}"
        freq, amp = amplitude_spectrum(series["ac_ms2"].to_numpy(), time_step_of(series))
        keep = freq <= f_max
        ax.plot(freq[keep], amp[keep], color=colour, linewidth=0.8, label=name)
        ax.axvline(
            cutoff,
            color=colour,
            linestyle="--",
            linewidth=0.9,
            label=f"V / {wavelength_min_m:g} m = {cutoff:.3g} Hz",
        )
    ax.set_xlim(0.0, f_max)
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize="small")
    return fig


def forces_figure(
    series: pd.DataFrame,
    static_friction_n: float | None = None,
    kinetic_friction_n: float | None = None,
    title: str | None = None,
    *,
    zoom_s: float = ZOOM_S,
    zoom_start_s: float | None = None,
) -> Figure:
    """Friction force Ff (upper row) and elastic force Fe (lower row) of the suspension, kN,
    against time (s): the whole run on the left, a zoom of ``zoom_s`` seconds on the right
    (the stick phases shaded, :func:`stick_intervals`), with the static (±Fs) and kinetic (±Fk)
    friction levels where given. The zoom starts at ``zoom_start_s``, by default where the
    window holds the most stick-slip switches (:func:`zoom_window`); the whole-run panels mark
    it. Over the whole run the friction force switches too often to draw as a line: it is
    drawn as its min-max envelope over :data:`_ENVELOPE_BINS` spans of time (a collection
    with gid ``"envelope"``) when the run has at least two samples per span.

    ``fig.axes`` is ``[Ff whole run, Ff zoom, Fe whole run, Fe zoom]``; each row shares one
    force scale.
    """
    t = series["t_s"].to_numpy()
    stick = series["stick"].to_numpy(dtype=bool)
    window = zoom_window(t, stick, zoom_s, zoom_start_s)
    in_window = (t >= window[0]) & (t <= window[1])
    fig = new_figure(10.0, 5.6)
    grid = fig.subplots(2, 2, sharex="col", sharey="row", width_ratios=(1.0, 1.25))
    rows = (
        ("friction_n", "friction force Ff [kN]", "tab:red"),
        ("elastic_n", "elastic force Fe [kN]", "tab:blue"),
    )
    for (whole, zoom), (column, name, colour) in zip(grid, rows):
        kn = series[column].to_numpy() * 1e-3
        if column == "friction_n" and t.size >= 2 * _ENVELOPE_BINS:
            x, low, high = _envelope(t, kn, _ENVELOPE_BINS)
            whole.fill_between(
                x,
                low,
                high,
                step="post",
                color=colour,
                alpha=0.6,
                linewidth=0,
                gid="envelope",
                label=f"Ff min–max per {(t[-1] - t[0]) / _ENVELOPE_BINS:.2g} s",
            )
        else:
            whole.plot(t, kn, color=colour, linewidth=0.6)
        zoom.plot(t[in_window], kn[in_window], color=colour, linewidth=0.9)
        _shade_stick(zoom, t[in_window], stick[in_window])
        whole.axvspan(
            *window,
            color="0.5",
            alpha=0.2,
            linewidth=0,
            label="zoom window" if column == "friction_n" else None,
        )
        for ax in (whole, zoom):
            ax.set_ylabel(name)
            ax.grid(True, alpha=0.3, linewidth=0.6)
            ax.yaxis.set_tick_params(labelleft=True)
    (top_whole, top_zoom), (bottom_whole, bottom_zoom) = grid
    for level, style, name in ((static_friction_n, "--", "±Fs"), (kinetic_friction_n, ":", "±Fk")):
        if level:
            for ax in (top_whole, top_zoom):
                for sign in (1.0, -1.0):
                    ax.axhline(
                        sign * level * 1e-3,
                        color="black",
                        linestyle=style,
                        linewidth=0.8,
                        label=f"{name} = ±{level * 1e-3:.3g} kN"
                        if sign > 0 and ax is top_whole
                        else None,
                    )
    for ax in (bottom_whole, bottom_zoom):
        ax.set_xlabel(_T_LABEL)
    bottom_whole.set_xlim(t[0], t[-1])
    bottom_zoom.set_xlim(*window)
    top_whole.set_title("whole run", fontsize="medium")
    top_zoom.set_title(f"zoom: {window[0]:.2f}–{window[1]:.2f} s", fontsize="medium")
    handles, labels = top_whole.get_legend_handles_labels()
    zoom_handles, zoom_labels = top_zoom.get_legend_handles_labels()
    fig.legend(
        handles + zoom_handles,
        labels + zoom_labels,
        loc="outside lower center",
        ncols=4,
        fontsize="small",
    )
    if title:
        fig.suptitle(title, fontsize="medium")
    return fig


def zoom_window(
    t_s, stick, span_s: float = ZOOM_S, start_s: float | None = None
) -> tuple[float, float]:
    """``(start, stop)`` (s) of a window of ``span_s`` seconds inside the series' time span:
    from ``start_s`` (moved inside the span) if given, else the earliest window holding the
    most stick-slip switches of ``stick``. The whole span when it is no longer than
    ``span_s``."""
    t = np.asarray(t_s, dtype=float)
    s = np.asarray(stick, dtype=bool)
    if not span_s > 0.0:
        raise ParameterError("zoom_s", span_s, "must be a positive number of seconds")
    if t[-1] - t[0] <= span_s:
        return float(t[0]), float(t[-1])
    latest = t[-1] - span_s
    if start_s is not None:
        start = min(max(float(start_s), t[0]), latest)
        return start, start + span_s
    switches = t[1:][s[1:] != s[:-1]]
    starts = t[t <= latest]
    count = np.searchsorted(switches, starts + span_s, side="right") - np.searchsorted(
        switches, starts, side="left"
    )
    start = float(starts[int(np.argmax(count))])
    return start, start + span_s


def _envelope(t: np.ndarray, y: np.ndarray, bins: int):
    """Min and max of ``y`` over ``bins`` runs of consecutive samples, as steps from each run's
    first time (for ``fill_between(..., step="post")``), the last run closed at ``t[-1]``."""
    first = np.linspace(0, t.size, bins + 1).astype(int)[:-1]
    low = np.minimum.reduceat(y, first)
    high = np.maximum.reduceat(y, first)
    return np.append(t[first], t[-1]), np.append(low, low[-1]), np.append(high, high[-1])


def stick_intervals(t_s, stick) -> np.ndarray:
    """``(k, 2)`` array of the time spans (s) covered by the stick samples: one span per run of
    consecutive ``stick`` samples, reaching halfway to the neighbouring slip samples (and half a
    sample interval beyond the first and last sample), so a time lies in a span exactly when
    its nearest sample sticks."""
    t = np.asarray(t_s, dtype=float)
    s = np.asarray(stick, dtype=bool)
    if t.size == 0 or not s.any():
        return np.empty((0, 2))
    if t.size == 1:
        return np.array([[t[0], t[0]]])
    edges = np.concatenate(
        [[t[0] - 0.5 * (t[1] - t[0])], 0.5 * (t[1:] + t[:-1]), [t[-1] + 0.5 * (t[-1] - t[-2])]]
    )
    change = np.diff(np.concatenate([[0], s.astype(np.int8), [0]]))
    starts = np.flatnonzero(change == 1)  # first sample of a run
    stops = np.flatnonzero(change == -1)  # one past its last sample
    return np.column_stack([edges[starts], edges[stops]])


def _shade_stick(ax, t: np.ndarray, stick: np.ndarray) -> None:
    """Shade the stick phases over the full height of ``ax`` (one collection, gid ``"stick"``,
    legend label ``"stick"``)."""
    spans = stick_intervals(t, stick)
    if not len(spans):
        return
    # no edge: an edge would widen every phase by a line width and overstate the stick share
    bars = ax.broken_barh(
        [(a, b - a) for a, b in spans],
        (0.0, 1.0),
        transform=ax.get_xaxis_transform(),
        facecolor=STICK_COLOUR,
        alpha=STICK_ALPHA,
        linewidth=0,
        label="stick",
        zorder=0.5,
    )
    bars.set_gid("stick")


def relative_velocity_figure(series: pd.DataFrame, title: str | None = None) -> Figure:
    """Relative velocity zc' - zw' (m/s) against time (s), the stick phases shaded
    (:func:`stick_intervals` of the ``stick`` column, one collection with gid ``"stick"``)."""
    t = series["t_s"].to_numpy()
    fig = new_figure()
    ax = _axes(fig, _T_LABEL, "relative velocity zc' − zw' [m/s]", title)
    _shade_stick(ax, t, series["stick"].to_numpy(dtype=bool))
    ax.plot(
        t, series["v_rel_ms"].to_numpy(), color="tab:blue", linewidth=0.6, label="relative velocity"
    )
    ax.axhline(0.0, color="black", linewidth=0.5)
    stick_share = float(np.mean(series["stick"].to_numpy()))
    ax.text(
        0.01,
        0.97,
        f"stick {100 * stick_share:.1f} % of the samples",
        transform=ax.transAxes,
        va="top",
        fontsize="small",
        bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1.5},
    )
    ax.set_xlim(t[0], t[-1])
    ax.legend(fontsize="small", loc="upper right", framealpha=0.9)
    return fig


def run_figures(run: RunSeries) -> dict[str, Figure]:
    """Every figure of :data:`RUN_FIGURES` for ``run``, keyed by file name."""
    s, title = run.series, run.title
    figs = (
        irregularity_figure(s, title),
        acceleration_figure(s, title),
        spectrum_figure([(run.label, s)], run.wavelength_band_m[0], title=title),
        forces_figure(s, run.static_friction_n, run.kinetic_friction_n, title),
        relative_velocity_figure(s, title),
    )
    return {name: fig for (name, _), fig in zip(RUN_FIGURES, figs)}


# --------------------------------------------------------------------------------------
# output


def save_png(fig: Figure, path: str | os.PathLike) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (:func:`frictionride.storage.write_atomically`)."""
    return storage.write_atomically(path, lambda tmp: fig.savefig(tmp, format="png", dpi=DPI))


def png_bytes(fig: Figure) -> bytes:
    """``fig`` as PNG bytes (for ``IPython.display.Image`` in a notebook)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def default_out_folder(path: str | os.PathLike) -> Path:
    """``<stem>_plots/`` beside the series file."""
    path = Path(path)
    return path.with_name(f"{path.stem}_plots")


def plot_run(path: str | os.PathLike, out_folder: str | os.PathLike | None = None) -> list[Path]:
    """Draw the figures of the run series at ``path`` into ``out_folder`` (default
    ``<stem>_plots/`` beside it); returns the paths written, in :data:`RUN_FIGURES` order."""
    run = read_run(path)
    out = Path(out_folder) if out_folder is not None else default_out_folder(path)
    return [save_png(fig, out / name) for name, fig in run_figures(run).items()]
