"""Figures of one run, from the series Parquet that ``frictionride simulate --out`` writes:
the paper's Figs. 3-11.

- :func:`irregularity_figure`: the irregularity over the section (Fig. 3);
- :func:`acceleration_figure`: car body acceleration against time (Figs. 4, 6);
- :func:`spectrum_figure`: its amplitude spectrum, one or more runs (Figs. 5, 7, 11);
- :func:`forces_figure`: friction and elastic forces in the suspension (Figs. 8, 9);
- :func:`relative_velocity_figure`: relative velocity, stick phases shaded (Fig. 10).

Figures are :class:`matplotlib.figure.Figure` objects on the Agg canvas; pyplot and its global
state are never touched. Series columns carry SI units (see README); the figures show forces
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
    ("suspension_forces.png", "friction and elastic forces in the suspension (Figs. 8, 9)"),
    ("relative_velocity.png", "relative velocity, stick phases shaded (Fig. 10)"),
)

STICK_COLOUR = "tab:orange"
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
        return (float(self.parameters.get("irregularity.wavelength_min_m", 3.0)),
                float(self.parameters.get("irregularity.wavelength_max_m", 120.0)))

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
            track = (f"{self.parameters.get('irregularity.level', 'low')} level, "
                     f"seed {self.parameters.get('irregularity.seed', 0)}")
        return f"{self.label} ({track})"


def read_run(path: str | os.PathLike) -> RunSeries:
    """The run series at ``path`` (written by ``frictionride simulate --out``), restricted to
    its evaluated section. Raises :class:`ParameterError` for any other file."""
    path = Path(path)
    meta = _metadata(path)
    if meta.get("kind") != RUN_SERIES_KIND:
        raise ParameterError("TARGET", str(path),
                             f"is a Parquet file of kind {meta.get('kind')!r}, not a run series "
                             "written by `frictionride simulate --out`")
    parameters = meta.get("parameters", {})
    summary = meta.get("summary", {})
    start_m = summary.get("section_start_m", parameters.get("run.lead_in_m", 0.0))
    series = section_of(pd.read_parquet(path), start_m)
    if len(series) < 2:
        raise ParameterError("TARGET", str(path),
                             "holds fewer than two samples of the evaluated section")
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
    ax.text(0.01, 0.97, f"RMS {rms:.3g} mm, peak {np.max(np.abs(r_mm)):.4g} mm",
            transform=ax.transAxes, va="top", fontsize="small")
    ax.set_xlim(x[0], x[-1])
    return fig


def acceleration_figure(series: pd.DataFrame, title: str | None = None) -> Figure:
    """Car body acceleration (m/s²) against time (s), with its RMS (effective acceleration)."""
    t = series["t_s"].to_numpy()
    ac = series["ac_ms2"].to_numpy()
    fig = new_figure()
    ax = _axes(fig, _T_LABEL, "car body acceleration [m/s²]", title)
    ax.plot(t, ac, linewidth=0.6, color="tab:blue")
    ax.text(0.01, 0.97, f"RMS {np.sqrt(np.mean(ac**2)):.3g} m/s², peak {np.max(np.abs(ac)):.3g} m/s²",
            transform=ax.transAxes, va="top", fontsize="small")
    ax.set_xlim(t[0], t[-1])
    return fig


def spectrum_figure(runs: Sequence[tuple[str, pd.DataFrame]], wavelength_min_m: float = 3.0,
                    f_max_hz: float | None = None, title: str | None = None) -> Figure:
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
        ax.axvline(cutoff, color=colour, linestyle="--", linewidth=0.9,
                   label=f"V / {wavelength_min_m:g} m = {cutoff:.3g} Hz")
    ax.set_xlim(0.0, f_max)
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize="small")
    return fig


def forces_figure(series: pd.DataFrame, static_friction_n: float | None = None,
                  kinetic_friction_n: float | None = None, title: str | None = None) -> Figure:
    """Friction force Ff (upper panel) and elastic force Fe (lower panel) of the suspension,
    kN, against time (s), with the static (±Fs) and kinetic (±Fk) friction levels where
    given."""
    t = series["t_s"].to_numpy()
    fig = new_figure(7.5, 5.0)
    top, bottom = fig.subplots(2, 1, sharex=True)
    for ax, column, name, colour in ((top, "friction_n", "friction force Ff [kN]", "tab:red"),
                                     (bottom, "elastic_n", "elastic force Fe [kN]", "tab:blue")):
        ax.plot(t, series[column].to_numpy() * 1e-3, color=colour, linewidth=0.6)
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3, linewidth=0.6)
    for level, style, name in ((static_friction_n, "--", "±Fs"), (kinetic_friction_n, ":", "±Fk")):
        if level:
            top.axhline(level * 1e-3, color="black", linestyle=style, linewidth=0.8,
                        label=f"{name} = ±{level * 1e-3:.3g} kN")
            top.axhline(-level * 1e-3, color="black", linestyle=style, linewidth=0.8)
    if top.get_legend_handles_labels()[0]:
        top.legend(fontsize="small", loc="upper right", framealpha=0.9)
    bottom.set_xlabel(_T_LABEL)
    bottom.set_xlim(t[0], t[-1])
    if title:
        top.set_title(title, fontsize="medium")
    return fig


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
    edges = np.concatenate([[t[0] - 0.5 * (t[1] - t[0])], 0.5 * (t[1:] + t[:-1]),
                            [t[-1] + 0.5 * (t[-1] - t[-2])]])
    change = np.diff(np.concatenate([[0], s.astype(np.int8), [0]]))
    starts = np.flatnonzero(change == 1)      # first sample of a run
    stops = np.flatnonzero(change == -1)      # one past its last sample
    return np.column_stack([edges[starts], edges[stops]])


def relative_velocity_figure(series: pd.DataFrame, title: str | None = None) -> Figure:
    """Relative velocity zc' - zw' (m/s) against time (s), the stick phases shaded
    (:func:`stick_intervals` of the ``stick`` column, one collection with gid ``"stick"``)."""
    t = series["t_s"].to_numpy()
    spans = stick_intervals(t, series["stick"].to_numpy())
    fig = new_figure()
    ax = _axes(fig, _T_LABEL, "relative velocity zc' − zw' [m/s]", title)
    if len(spans):
        bars = ax.broken_barh([(a, b - a) for a, b in spans], (0.0, 1.0),
                              transform=ax.get_xaxis_transform(), facecolor=STICK_COLOUR,
                              alpha=0.25, linewidth=0, label="stick")
        bars.set_gid("stick")
    ax.plot(t, series["v_rel_ms"].to_numpy(), color="tab:blue", linewidth=0.6,
            label="relative velocity")
    ax.axhline(0.0, color="black", linewidth=0.5)
    stick_share = float(np.mean(series["stick"].to_numpy()))
    ax.text(0.01, 0.97, f"stick {100 * stick_share:.1f} % of the samples",
            transform=ax.transAxes, va="top", fontsize="small")
    ax.set_xlim(t[0], t[-1])
    ax.legend(fontsize="small", loc="upper right")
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
