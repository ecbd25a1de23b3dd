"""Single-run figures (frictionride.figures) and ``frictionride plot`` on a run and on a sweep:
labelled axes with units, stick shading that matches the ``stick`` column, valid PNGs, and
the dispatch's errors (exit 2, nothing written)."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.image import imread

from frictionride import figures, storage
from frictionride.cli import main
from frictionride.figures import (
    RUN_FIGURES,
    acceleration_figure,
    forces_figure,
    irregularity_figure,
    relative_velocity_figure,
    spectrum_figure,
    stick_intervals,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
UNIT = re.compile(r"\[[^\]]+\]$")
SPEED_MS = 120 / 3.6


def cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "frictionride.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def check_png(path):
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    image = imread(path)
    assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 300


def small_series(n=400, dt_s=1e-3, stick=None):
    """A hand-made series with the columns of a run (not a simulation)."""
    t = np.arange(n) * dt_s
    if stick is None:
        stick = np.sin(2 * np.pi * 7.0 * t) > 0.3
    v_rel = np.where(stick, 0.0, 0.01 * np.cos(2 * np.pi * 7.0 * t))
    return pd.DataFrame(
        {
            "t_s": t,
            "x_m": SPEED_MS * t,
            "r_m": 1e-3 * np.sin(2 * np.pi * SPEED_MS * t / 10.0),
            "ac_ms2": 0.5 * np.sin(2 * np.pi * 25.0 * t),
            "friction_n": np.where(stick, 3e3, 5.5e3),
            "elastic_n": np.linspace(-2e3, 2e3, n),
            "v_rel_ms": v_rel,
            "stick": stick,
        }
    )


def labels_of(fig):
    return [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes]


def assert_units(fig):
    """Every y axis is labelled with a unit, and so is the bottom x axis of each figure."""
    for ax in fig.axes:
        assert UNIT.search(ax.get_ylabel()), ax.get_ylabel()
    assert UNIT.search(fig.axes[-1].get_xlabel()), fig.axes[-1].get_xlabel()


# ---------------------------------------------------------------------------------------
# the figure functions on small inputs


def test_every_figure_labels_its_axes_with_units():
    s = small_series()
    figs = {
        "irregularity": irregularity_figure(s, "title"),
        "acceleration": acceleration_figure(s),
        "spectrum": spectrum_figure([("run", s)]),
        "forces": forces_figure(s, 6.6e3, 5.5e3),
        "relative velocity": relative_velocity_figure(s),
    }
    for fig in figs.values():
        assert_units(fig)
        fig.canvas.draw()  # lays out without warnings (filterwarnings = error)
    assert labels_of(figs["irregularity"]) == [("distance x [m]", "irregularity r [mm]")]
    assert labels_of(figs["acceleration"]) == [("time t [s]", "car body acceleration [m/s²]")]
    assert labels_of(figs["spectrum"]) == [
        ("frequency [Hz]", "amplitude of car body acceleration [m/s²]")
    ]
    assert [ax.get_ylabel() for ax in figs["forces"].axes] == 2 * ["friction force Ff [kN]"] + 2 * [
        "elastic force Fe [kN]"
    ]
    assert [ax.get_xlabel() for ax in figs["forces"].axes[2:]] == 2 * ["time t [s]"]
    assert labels_of(figs["relative velocity"]) == [
        ("time t [s]", "relative velocity zc' − zw' [m/s]")
    ]


def test_irregularity_in_mm_over_distance():
    s = small_series()
    (line,) = irregularity_figure(s).axes[0].get_lines()[:1]
    np.testing.assert_allclose(line.get_xdata(), s["x_m"])
    np.testing.assert_allclose(line.get_ydata(), 1e3 * s["r_m"])


def test_forces_in_kn_with_friction_levels():
    s = small_series(n=300)  # fewer than two samples per envelope span: drawn as lines
    top, top_zoom, bottom, bottom_zoom = forces_figure(s, 6.6e3, 5.5e3).axes
    np.testing.assert_allclose(top.get_lines()[0].get_ydata(), s["friction_n"] * 1e-3)
    np.testing.assert_allclose(bottom.get_lines()[0].get_ydata(), s["elastic_n"] * 1e-3)
    for ax in (top, top_zoom):
        levels = sorted(line.get_ydata()[0] for line in ax.get_lines()[1:])
        assert levels == pytest.approx([-6.6, -5.5, 5.5, 6.6])
    # the short series is all zoom: the zoom panels show it whole
    np.testing.assert_allclose(bottom_zoom.get_lines()[0].get_ydata(), s["elastic_n"] * 1e-3)
    # without friction (the no-damping reference) no levels are drawn
    assert [len(ax.get_lines()) for ax in forces_figure(s).axes] == [1, 1, 1, 1]


def long_series(duration_s=15.0, dt_s=2e-3, burst_s=(9.0, 10.0)):
    """A run of ``duration_s`` seconds that switches between stick and slip every 0.1 s, and
    every 10 ms during ``burst_s``."""
    t = np.arange(round(duration_s / dt_s)) * dt_s
    period = np.where((t >= burst_s[0]) & (t < burst_s[1]), 0.02, 0.2)
    stick = (t % period) < 0.5 * period
    return small_series(n=t.size, dt_s=dt_s, stick=stick)


def test_forces_zoom_on_a_few_seconds_with_stick_shaded():
    s = long_series()
    t, stick = s["t_s"].to_numpy(), s["stick"].to_numpy()
    fig = forces_figure(s, 6.6e3, 5.5e3)
    top, top_zoom, bottom, bottom_zoom = fig.axes
    for ax in (top, bottom):
        assert ax.get_xlim() == pytest.approx((t[0], t[-1]))
    for ax in (top_zoom, bottom_zoom):
        lo, hi = ax.get_xlim()
        assert hi - lo == pytest.approx(figures.ZOOM_S)
        assert t[0] <= lo and hi <= t[-1]
        # the zoom shows its own samples, stick phases shaded exactly where the column sticks
        (line,) = ax.get_lines()[:1]
        assert line.get_xdata().min() >= lo and line.get_xdata().max() <= hi
        inside = t[(t >= lo) & (t <= hi)]
        shaded = _shaded(ax)
        hit = np.array([np.any((shaded[:, 0] <= ti) & (ti <= shaded[:, 1])) for ti in inside])
        np.testing.assert_array_equal(hit, stick[(t >= lo) & (t <= hi)])
    # by default it holds the burst of switching, and both whole-run panels mark it
    lo, hi = top_zoom.get_xlim()
    assert lo <= 9.0 and 10.0 <= hi
    for ax in (top, bottom):
        (span,) = [p for p in ax.patches if p.get_alpha() and p.get_alpha() < 1.0]
        xs = span.get_path().transformed(span.get_patch_transform()).vertices[:, 0]
        assert (xs.min(), xs.max()) == pytest.approx((lo, hi))
    texts = [x.get_text() for x in fig.legends[0].get_texts()]
    assert {"stick", "zoom window", "±Fs = ±6.6 kN", "±Fk = ±5.5 kN"} <= set(texts)
    # the whole run's friction force is its envelope: bounded by the series' extremes
    (envelope,) = [c for c in top.collections if c.get_gid() == "envelope"]
    ys = np.concatenate([p.vertices[:, 1] for p in envelope.get_paths()])
    assert ys.min() == pytest.approx(s["friction_n"].min() * 1e-3)
    assert ys.max() == pytest.approx(s["friction_n"].max() * 1e-3)
    assert all(len(line.get_xdata()) == 2 for line in top.get_lines())  # levels, no series
    fig.canvas.draw()
    # a chosen start is kept (and moved inside the run)
    assert forces_figure(s, zoom_start_s=3.0).axes[1].get_xlim() == pytest.approx((3.0, 5.0))
    assert forces_figure(s, zoom_start_s=100.0).axes[1].get_xlim() == pytest.approx(
        (t[-1] - 2.0, t[-1])
    )


def test_zoom_window():
    s = long_series(burst_s=(2.0, 2.5))
    t, stick = s["t_s"].to_numpy(), s["stick"].to_numpy()
    lo, hi = figures.zoom_window(t, stick, 1.0)
    assert hi - lo == pytest.approx(1.0) and lo <= 2.0 and 2.5 <= hi
    # no switch at all: the earliest window
    assert figures.zoom_window(t, np.zeros_like(stick), 1.0) == pytest.approx((t[0], t[0] + 1.0))
    # a window longer than the run is the run
    assert figures.zoom_window(t, stick, 100.0) == pytest.approx((t[0], t[-1]))
    with pytest.raises(figures.ParameterError, match="zoom_s"):
        figures.zoom_window(t, stick, 0.0)


def test_spectrum_peaks_at_the_signal_frequency_and_marks_v_over_3_m():
    s = small_series(n=4000)
    ax = spectrum_figure([("fast", s), ("slow", s.assign(x_m=s["x_m"] / 2))]).axes[0]
    spectrum = ax.get_lines()[0]
    f, a = spectrum.get_xdata(), spectrum.get_ydata()
    assert f[np.argmax(a)] == pytest.approx(25.0, abs=0.3)
    assert a.max() == pytest.approx(0.5, rel=0.05)  # a sine's amplitude
    cutoffs = [line.get_xdata()[0] for line in ax.get_lines() if line.get_linestyle() == "--"]
    assert cutoffs == pytest.approx([SPEED_MS / 3.0, SPEED_MS / 6.0])
    assert ax.get_xlim() == pytest.approx((0.0, 3 * SPEED_MS / 3.0))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[0] == "fast" and labels[1] == "V / 3 m = 11.1 Hz"


@pytest.mark.parametrize(
    "pattern",
    [
        [False, True, True, False, False, True, False],
        [True, True, False, True],
        [True] * 5,
        [False] * 5,
        [True],
        [False, True],
    ],
)
def test_stick_intervals_cover_exactly_the_stick_samples(pattern):
    stick = np.array(pattern)
    t = np.cumsum(np.r_[0.0, np.linspace(1.0, 2.0, stick.size - 1)])  # uneven spacing
    spans = stick_intervals(t, stick)
    assert spans.shape == (len(_runs(stick)), 2)
    inside = np.array([np.any((spans[:, 0] <= ti) & (ti <= spans[:, 1])) for ti in t])
    np.testing.assert_array_equal(inside, stick)
    assert np.all(spans[:, 1] >= spans[:, 0])
    # a span ends halfway to the next slip sample
    for (a, b), (i, j) in zip(spans, _runs(stick)):
        if i > 0:
            assert a == pytest.approx(0.5 * (t[i - 1] + t[i]))
        if j + 1 < t.size:
            assert b == pytest.approx(0.5 * (t[j] + t[j + 1]))


def _runs(stick):
    """(first, last) index of every run of True."""
    out, start = [], None
    for i, s in enumerate(list(stick) + [False]):
        if s and start is None:
            start = i
        elif not s and start is not None:
            out.append((start, i - 1))
            start = None
    return out


def _shaded(ax):
    """The x-extents of the drawn stick shading (the collection with gid 'stick')."""
    (bars,) = [c for c in ax.collections if c.get_gid() == "stick"]
    return np.array([[p.vertices[:, 0].min(), p.vertices[:, 0].max()] for p in bars.get_paths()])


def test_stick_shading_matches_the_stick_column():
    s = small_series()
    ax = relative_velocity_figure(s).axes[0]
    shaded = _shaded(ax)
    t, stick = s["t_s"].to_numpy(), s["stick"].to_numpy()
    assert 0 < stick.sum() < stick.size and len(shaded) == len(_runs(stick)) > 1
    inside = np.array([np.any((shaded[:, 0] <= ti) & (ti <= shaded[:, 1])) for ti in t])
    np.testing.assert_array_equal(inside, stick)
    # the shading spans the full height, in axes coordinates
    (bars,) = [c for c in ax.collections if c.get_gid() == "stick"]
    ys = np.concatenate([p.vertices[:, 1] for p in bars.get_paths()])
    assert ys.min() == 0.0 and ys.max() == 1.0
    assert "stick" in [t.get_text() for t in ax.get_legend().get_texts()]


def _rgb_at(fig, ax, t_s, axes_y):
    """Rendered colour (0-255) at time ``t_s`` and height ``axes_y`` (axes fraction) of ax."""
    fig.canvas.draw()
    x_px, _ = ax.transData.transform((t_s, 0.0))
    _, y_px = ax.transAxes.transform((0.0, axes_y))
    image = np.asarray(fig.canvas.buffer_rgba())
    return image[image.shape[0] - 1 - int(round(y_px)), int(round(x_px)), :3].astype(int)


def test_stick_shading_is_visible_and_in_the_legend():
    # 15 s of slip with one stick phase of 50 ms at 7.5 s, the relative velocity flat at 0
    n, dt_s = 15000, 1e-3
    t = np.arange(n) * dt_s
    stick = (t >= 7.475) & (t < 7.525)
    s = small_series(n=n, dt_s=dt_s, stick=stick).assign(v_rel_ms=0.0)
    fig = relative_velocity_figure(s)
    ax = fig.axes[0]
    shaded = _rgb_at(fig, ax, 7.5, 0.25)
    background = _rgb_at(fig, ax, 5.3, 0.25)
    assert np.all(background >= 250)  # white where it slips
    # the shading stands out from the background: at least 100 of 255 in some channel
    assert np.max(background - shaded) >= 100, shaded
    (bars,) = [c for c in ax.collections if c.get_gid() == "stick"]
    assert bars.get_alpha() == figures.STICK_ALPHA
    legend = ax.get_legend()
    (handle,) = [
        h for h, x in zip(legend.legend_handles, legend.get_texts()) if x.get_text() == "stick"
    ]
    assert handle.get_facecolor()[3] == pytest.approx(figures.STICK_ALPHA)  # as drawn


def test_no_shading_without_stick():
    s = small_series(stick=np.zeros(400, dtype=bool))
    ax = relative_velocity_figure(s).axes[0]
    assert not [c for c in ax.collections if c.get_gid() == "stick"]


def test_figures_use_no_pyplot():
    code = (
        "import sys, numpy as np, pandas as pd\n"
        "from frictionride import figures\n"
        "t = np.arange(100) * 1e-3\n"
        "s = pd.DataFrame({'t_s': t, 'x_m': 30 * t, 'r_m': 0 * t, 'ac_ms2': np.sin(90 * t),\n"
        "                  'friction_n': 0 * t, 'elastic_n': t, 'v_rel_ms': t, 'stick': t > 0.05})\n"
        "figures.run_figures(figures.RunSeries(s))\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


# ---------------------------------------------------------------------------------------
# a real run through the command line


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("run") / "run.parquet"
    proc = cli(
        "simulate",
        "--speed-kmh",
        "120",
        "--distance-m",
        "20",
        "--set",
        "run.lead_in_m=2",
        "--out",
        path,
        "--every",
        "2",
    )
    assert proc.returncode == 0, proc.stderr
    return path


def test_read_run_drops_the_lead_in(run_file):
    run = figures.read_run(run_file)
    assert run.series["x_m"].iloc[0] == pytest.approx(2.0, abs=1e-9)
    assert run.series["x_m"].iloc[-1] == pytest.approx(22.0, abs=2e-3)
    assert run.speed_kmh == 120.0
    assert run.static_friction_n == pytest.approx(0.18 * 36699.0)
    assert run.kinetic_friction_n == pytest.approx(0.15 * 36699.0)
    assert run.label == "120 km/h, Fs 6.61 kN"
    assert figures.time_step_of(run.series) == pytest.approx(2 * 5e-5)
    assert figures.speed_ms_of(run.series) == pytest.approx(SPEED_MS)
    # the shading of the real run follows its column too
    ax = figures.relative_velocity_figure(run.series).axes[0]
    t, stick = run.series["t_s"].to_numpy(), run.series["stick"].to_numpy()
    shaded = _shaded(ax)
    inside = np.array([np.any((shaded[:, 0] <= ti) & (ti <= shaded[:, 1])) for ti in t])
    np.testing.assert_array_equal(inside, stick)


def test_plot_a_run_writes_its_pngs_beside_it(run_file):
    proc = cli("plot", run_file)
    assert proc.returncode == 0, proc.stderr
    folder = run_file.with_name("run_plots")
    written = [Path(p) for p in json.loads(proc.stdout)["written"]]
    assert [p.name for p in written] == [name for name, _ in RUN_FIGURES]
    assert all(p.parent == folder for p in written)
    for path in written:
        check_png(path)
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]  # no temporaries


def test_plot_a_run_into_a_folder(run_file, tmp_path):
    out = tmp_path / "figs"
    proc = cli("plot", run_file, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(name for name, _ in RUN_FIGURES)
    for path in out.iterdir():
        check_png(path)


def test_plot_a_no_friction_run(tmp_path):
    path = tmp_path / "free.parquet"
    assert cli("simulate", "--no-friction", "--distance-m", "5", "--out", path).returncode == 0
    written = figures.plot_run(path, tmp_path / "png")
    assert len(written) == len(RUN_FIGURES)
    for p in written:
        check_png(p)
    assert figures.read_run(path).label == "60 km/h, no friction"


def test_plot_a_sweep_folder_writes_pngs(tmp_path):
    spec = tmp_path / "small.toml"
    spec.write_text(
        'name = "small"\npreset = "paper"\n[set]\n"run.distance_m" = 5.0\n'
        '[axes]\n"run.speed_kmh" = [80, 120]\n'
        'static_friction_kn = [1.0, 2.0, 3.0]\n"irregularity.seed" = { start = 0, count = 2 }\n'
    )
    d = tmp_path / "sweep"
    proc = cli("sweep", spec, "--out", d, "--jobs", "1", "--quiet")
    assert proc.returncode == 0, proc.stderr
    proc = cli("plot", d)
    assert proc.returncode == 0, proc.stderr
    pngs = sorted((d / "plots").glob("*.png"))
    assert "small_a_eff.png" in [p.name for p in pngs]  # named after the spec's name
    assert not [p for p in pngs if p.name.startswith("fig12_")]
    for p in pngs:
        check_png(p)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda d: d / "missing.parquet", "must be a sweep folder"),
        (lambda d: d, "must be a sweep folder"),  # a folder without spec.toml
        (lambda d: _text(d / "notes.txt"), "must be a sweep folder"),
        (lambda d: _text(d / "broken.parquet"), "cannot be read as Parquet"),
        (lambda d: _green(d / "green.parquet"), "kind 'green_function', not a run series"),
        (lambda d: _table(d / "plain.parquet"), "kind None, not a run series"),
    ],
)
def test_plot_refuses_anything_else(tmp_path, capsys, make, message):
    target = make(tmp_path)
    before = sorted(tmp_path.rglob("*"))
    assert main(["plot", str(target)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("frictionride: error: TARGET = ")
    assert message in err and err.count("\n") == 1
    assert sorted(tmp_path.rglob("*")) == before  # nothing written


def _text(path):
    path.write_text("not parquet\n")
    return path


def _green(path):
    storage.write_table(
        pd.DataFrame({"t_s": [0.0, 1.0], "g_m_per_ns": [0.0, 1.0]}),
        path,
        {"kind": "green_function"},
    )
    return path


def _table(path):
    pd.DataFrame({"a": [1, 2]}).to_parquet(path)
    return path


@pytest.mark.parametrize("where", [0.3, 0.5, 0.7, 0.9])
def test_a_damaged_run_file_is_refused_not_plotted(run_file, tmp_path, capsys, where):
    """A byte changed in a run's series (a value that still decodes) is caught by the
    content checksum the file records: exit 2 naming it, no figure drawn."""
    damaged = tmp_path / "damaged.parquet"
    data = bytearray(run_file.read_bytes())
    data[int(len(data) * where)] ^= 0xFF
    damaged.write_bytes(bytes(data))
    before = sorted(tmp_path.rglob("*"))
    assert main(["plot", str(damaged), "--out", str(tmp_path / "figures")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"frictionride: error: TARGET = '{damaged}': ") and "damaged" in err
    assert "Traceback" not in err and err.count("\n") == 1
    assert sorted(tmp_path.rglob("*")) == before  # nothing written
