"""Figures of a synthetic sweep: files written and named after the sweep, valid PNGs, labelled
axes with units, optimum markers on their curves and in the legend."""

import numpy as np
import pandas as pd
import pytest
from matplotlib.image import imread

from frictionride import ParameterError
from frictionride.aggregate import optima, optimum, optimum_columns, surface
from frictionride.plotting import (
    EDGE_OPTIMUM_LABEL,
    OPTIMUM_LABEL,
    OPTIMUM_LABEL_ONE_SEED,
    fig12_figure,
    file_stem,
    on_curve,
    optima_figure,
    plot_sweep,
    surface_figure,
    sweep_name,
)
from frictionride.storage import write_table

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
FRICTION_KN = np.linspace(1.0, 4.0, 7)
AXES = ["speed_kmh", "static_friction_kn", "seed"]
NAME = "synthetic"
FIG12 = [f"{NAME}_a_eff.png", f"{NAME}_stick_fraction.png"]
SURFACES = [f"{NAME}_surface_a_eff.png", f"{NAME}_surface_stick_fraction.png"]
OPTIMA = [f"{NAME}_optima_vs_speed.png"]


def synthetic_runs(speeds, seeds=3, masses=(9350.0,)):
    rng = np.random.default_rng(0)
    rows = []
    for mass in masses:
        for speed in speeds:
            for fs in FRICTION_KN:
                for seed in range(seeds):
                    a = 0.3 + speed / 200.0 + 0.4 * (fs - 2.6 - 0.1 * seed) ** 2
                    rows.append(
                        {
                            "run_id": f"r{len(rows)}",
                            "group_id": f"g{speed:g}",
                            "speed_kmh": speed,
                            "static_friction_kn": fs,
                            "seed": seed,
                            "carbody_mass_kg": mass,
                            "a_eff_ms2": a * mass / 9350.0,
                            "a_max_ms2": 3 * a,
                            "stick_fraction": np.clip(fs / 4.0, 0, 1),
                            "contact_loss": False,
                            "peak_frequency_hz": rng.normal(2.5),
                            "hf_energy_fraction": rng.random(),
                        }
                    )
    return pd.DataFrame(rows)


def write_spec(directory, name=NAME):
    """A ``spec.toml`` named ``name`` (its axes are not read by the plots)."""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "spec.toml").write_text(
        f'name = "{name}"\npreset = "paper"\n[axes]\n"run.speed_kmh" = [60, 80, 120]\n'
        "static_friction_kn = [1.0, 4.0]\n"
    )


def write_runs(directory, runs, metadata=None):
    """The runs as a sweep writes them: one file per group, named after it."""
    for gid, group in runs.groupby("group_id"):
        write_table(
            group,
            directory / "runs" / f"group-{gid}.parquet",
            {"kind": "sweep_runs", "group_id": gid, **(metadata or {})},
            checksum=True,
        )


def write_sweep(directory, runs, name=NAME):
    if name is not None:
        write_spec(directory, name)
    write_runs(directory, runs)
    return directory


def check_png(path):
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    image = imread(path)
    assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 300


def test_plot_sweep_writes_every_figure(tmp_path):
    write_sweep(tmp_path, synthetic_runs([60.0, 80.0, 120.0]))
    paths = plot_sweep(tmp_path, axes=AXES)
    assert [p.name for p in paths] == FIG12 + SURFACES
    assert all(p.parent == tmp_path / "plots" for p in paths)
    for path in paths:
        check_png(path)
    assert (tmp_path / "surface.parquet").is_file() and (tmp_path / "optimum.parquet").is_file()
    # the second time the axes come from the aggregates' metadata
    again = plot_sweep(tmp_path, out_folder=tmp_path / "again")
    assert [p.name for p in again] == FIG12 + SURFACES
    assert not [p for p in (tmp_path / "plots").iterdir() if p.name.startswith(".")]


def test_two_speeds_draw_no_surface(tmp_path):
    write_sweep(tmp_path, synthetic_runs([80.0, 120.0]))
    paths = plot_sweep(tmp_path, axes=AXES)
    assert [p.name for p in paths] == FIG12
    assert not any((tmp_path / "plots" / name).exists() for name in SURFACES)


def test_axes_are_needed_without_aggregates(tmp_path):
    write_sweep(tmp_path, synthetic_runs([80.0, 120.0]))
    with pytest.raises(ParameterError, match="axes"):
        plot_sweep(tmp_path)


def test_axes_recorded_in_the_runs_files(tmp_path):
    write_spec(tmp_path)
    write_runs(tmp_path, synthetic_runs([80.0, 120.0]), {"axes": AXES})
    assert [p.name for p in plot_sweep(tmp_path)] == FIG12


def test_figures_have_labels_with_units():
    runs = synthetic_runs([60.0, 80.0, 120.0])
    surf, opt = surface(runs, AXES), optimum(runs, AXES)
    fig = fig12_figure(surf, opt, AXES)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "static friction force Fs [kN]"
    assert ax.get_ylabel() == "effective acceleration [m/s²]"
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        "60 km/h",
        "80 km/h",
        "120 km/h",
        OPTIMUM_LABEL,
    ]
    assert (
        fig12_figure(surf, opt, AXES, "stick_fraction").axes[0].get_ylabel() == "stick fraction [-]"
    )
    fig = surface_figure(surf, opt, AXES)
    plot_ax, colourbar_ax = fig.axes
    assert plot_ax.get_xlabel() == "static friction force Fs [kN]"
    assert plot_ax.get_ylabel() == "speed [km/h]"
    assert "[m/s²]" in colourbar_ax.get_ylabel()
    fig.canvas.draw()  # lays out without warnings
    # the colours are the curve the optimum minimises: the ensemble RMS over seeds, not the
    # mean of the per-seed values
    mesh = plot_ax.collections[0]
    table = surf.pivot(index="speed_kmh", columns="static_friction_kn", values="a_eff_ens_rms_ms2")
    np.testing.assert_allclose(
        np.ma.getdata(mesh.get_array()).ravel(), table.to_numpy().ravel(), rtol=1e-12
    )
    assert not np.allclose(
        table.to_numpy(),
        surf.pivot(
            index="speed_kmh", columns="static_friction_kn", values="a_eff_mean_ms2"
        ).to_numpy(),
    )
    line = fig12_figure(surf, opt, AXES).axes[0].get_lines()[0]
    rows = surf[surf.speed_kmh == 60.0].sort_values("static_friction_kn")
    np.testing.assert_allclose(line.get_ydata(), rows["a_eff_ens_rms_ms2"], rtol=1e-12)


def test_extra_axis_is_labelled_and_paneled(tmp_path):
    axes = ["carbody_mass_kg", "speed_kmh", "static_friction_kn", "seed"]
    runs = synthetic_runs([60.0, 80.0, 120.0], masses=(9350.0, 18700.0))
    surf, opt = surface(runs, axes), optimum(runs, axes)
    labels = [t.get_text() for t in fig12_figure(surf, opt, axes).legends[0].get_texts()]
    assert labels[0] == "car body mass 9350 kg, 60 km/h" and len(labels) == 7
    assert labels[-1] == OPTIMUM_LABEL  # one entry for the six lines' markers
    fig = surface_figure(surf, opt, axes)
    assert len(fig.axes) == 3  # two panels and one colourbar
    assert [a.get_title() for a in fig.axes[:2]] == [
        "car body mass 9350 kg",
        "car body mass 18700 kg",
    ]
    write_sweep(tmp_path, runs)
    for path in plot_sweep(tmp_path, axes=axes):
        check_png(path)


def test_three_optima_against_speed(tmp_path):
    runs = synthetic_runs([60.0, 80.0, 120.0])
    runs["a_wb_rms_ms2"] = 0.6 * runs["a_eff_ms2"] + 0.05 * runs["static_friction_kn"]
    runs["sperling_wz"] = 2.0 + runs["a_eff_ms2"] - 0.05 * runs["static_friction_kn"]
    write_sweep(tmp_path, runs)
    paths = plot_sweep(tmp_path, axes=AXES)
    assert [p.name for p in paths] == FIG12 + SURFACES + OPTIMA
    check_png(paths[-1])
    fig = optima_figure(optima(runs, AXES), AXES)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "speed [km/h]"
    assert ax.get_ylabel() == "optimum static friction force Fs [kN]"
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        "effective acceleration",
        "Wb-weighted RMS acceleration",
        "Sperling index Wz",
    ]
    fig.canvas.draw()  # lays out without warnings


# ---------------------------------------------------------------------------------------
# the optimum marker: on its curve, and in the legend once


def v_shaped_runs(friction_kn, seeds=3, speeds=(80.0, 120.0)):
    """A mean curve 0.5 + V/400 + 3 |Fs - 2.3 kN| (m/s²): between grid points the parabola
    through the lowest point and its neighbours dips below every grid point."""
    rows = []
    for speed in speeds:
        for fs in friction_kn:
            for seed in range(seeds):
                a = 0.5 + speed / 400.0 + 3.0 * abs(fs - 2.3) + 0.02 * (seed - 1) * fs
                rows.append(
                    {
                        "run_id": f"r{len(rows)}",
                        "group_id": f"g{speed:g}",
                        "speed_kmh": speed,
                        "static_friction_kn": fs,
                        "seed": seed,
                        "a_eff_ms2": a,
                        "stick_fraction": fs / 10.0,
                    }
                )
    return pd.DataFrame(rows)


def _markers(ax):
    return [line for line in ax.get_lines() if line.get_gid() == "optimum"]


def _curve(ax, text):
    (line,) = [line for line in ax.get_lines() if line.get_label() == text]
    return line.get_xdata(), line.get_ydata()


@pytest.mark.parametrize("seeds", [1, 3])
def test_optimum_marker_lies_on_its_curve(seeds):
    grid = [0.5, 1.0, 2.0, 3.0, 5.0, 7.0]
    runs = v_shaped_runs(grid, seeds)
    surf, opt = surface(runs, AXES), optimum(runs, AXES)
    names = optimum_columns()
    ax = fig12_figure(surf, opt, AXES).axes[0]
    markers = _markers(ax)
    assert len(markers) == 2
    for marker, speed in zip(markers, (80.0, 120.0)):
        x, y = _curve(ax, f"{speed:g} km/h")
        (x_m,), (y_m,) = marker.get_xdata(), marker.get_ydata()
        row = opt[opt["speed_kmh"] == speed].iloc[0]
        assert x_m == pytest.approx(row[names["opt"]])
        assert not row[names["edge"]] and x[0] < x_m < x[-1]
        # on the drawn polyline, hence between its lowest and highest grid point
        assert y_m == pytest.approx(np.interp(x_m, x, y), rel=1e-12)
        assert y.min() <= y_m <= y.max()
        # where the parabola's minimum (what was drawn before) lies below every grid point
        assert row[names["min"]] < y.min() - 0.05
    fig12_figure(surf, opt, AXES).canvas.draw()


def test_optimum_marker_at_the_grid_edge_is_hollow_and_on_the_curve():
    runs = v_shaped_runs([2.5, 3.0, 4.0, 6.0])  # rising: the minimum is the first grid point
    surf, opt = surface(runs, AXES), optimum(runs, AXES)
    fig = fig12_figure(surf, opt, AXES)
    ax = fig.axes[0]
    for marker, speed in zip(_markers(ax), (80.0, 120.0)):
        x, y = _curve(ax, f"{speed:g} km/h")
        assert (marker.get_xdata()[0], marker.get_ydata()[0]) == pytest.approx((x[0], y[0]))
        assert marker.get_markerfacecolor() == "none"
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert texts == ["80 km/h", "120 km/h", OPTIMUM_LABEL, EDGE_OPTIMUM_LABEL]


def test_one_legend_entry_for_the_optimum_markers():
    runs = v_shaped_runs([0.5, 1.0, 2.0, 3.0, 5.0, 7.0], speeds=(60.0, 80.0, 100.0, 120.0))
    surf, opt = surface(runs, AXES), optimum(runs, AXES)
    fig = fig12_figure(surf, opt, AXES)
    assert len(_markers(fig.axes[0])) == 4
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert texts == ["60 km/h", "80 km/h", "100 km/h", "120 km/h", OPTIMUM_LABEL]
    # the entry shows the marker (and the p05-p95 bar as its line)
    handle = fig.legends[0].legend_handles[-1]
    assert handle.get_marker() == _markers(fig.axes[0])[0].get_marker()
    assert handle.get_linestyle() == "-"
    # one seed: no bar, and the entry says so
    one = v_shaped_runs([0.5, 1.0, 2.0, 3.0, 5.0, 7.0], seeds=1)
    fig = fig12_figure(surface(one, AXES), optimum(one, AXES), AXES)
    assert [t.get_text() for t in fig.legends[0].get_texts()][-1] == OPTIMUM_LABEL_ONE_SEED
    assert fig.legends[0].legend_handles[-1].get_linestyle() == "None"
    # no optimum, no entry
    fig = fig12_figure(surface(one, AXES), optimum(one, AXES).iloc[:0], AXES)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["80 km/h", "120 km/h"]


def test_on_curve():
    x = np.array([1.0, 2.0, 3.0, 4.0])
    y = np.array([3.0, 1.0, np.nan, 5.0])
    assert on_curve(x, y, 1.5) == pytest.approx(2.0)
    assert on_curve(x, y, 3.0) == pytest.approx(3.0)  # across the missing point
    assert np.isnan(on_curve(x, y, 0.5)) and np.isnan(on_curve(x, y, np.nan))
    assert np.isnan(on_curve(x, np.full(4, np.nan), 2.0))


# ---------------------------------------------------------------------------------------
# file names from the sweep's own name


def test_figures_are_named_after_the_sweep(tmp_path):
    runs = synthetic_runs([60.0, 80.0, 120.0])
    runs["a_wb_rms_ms2"] = 0.6 * runs["a_eff_ms2"]
    d = write_sweep(tmp_path / "custom", runs, name="Fig 12: custom/grid")
    assert sweep_name(d) == "Fig 12: custom/grid"
    paths = plot_sweep(d, axes=AXES)
    stem = "Fig_12_custom_grid"
    assert [p.name for p in paths] == [
        f"{stem}_a_eff.png",
        f"{stem}_stick_fraction.png",
        f"{stem}_surface_a_eff.png",
        f"{stem}_surface_stick_fraction.png",
        f"{stem}_optima_vs_speed.png",
    ]
    assert sorted(p.name for p in (d / "plots").iterdir()) == sorted(p.name for p in paths)
    # without a spec (runs made by hand) the folder's name stands in
    bare = write_sweep(tmp_path / "by hand", synthetic_runs([80.0, 120.0]), name=None)
    assert sweep_name(bare) == "by hand"
    assert [p.name for p in plot_sweep(bare, axes=AXES)] == [
        "by_hand_a_eff.png",
        "by_hand_stick_fraction.png",
    ]


@pytest.mark.parametrize(
    "name, stem",
    [
        ("fig12", "fig12"),
        ("Fig 12: 80/120 km/h", "Fig_12_80_120_km_h"),
        ("../../etc/passwd", "etc_passwd"),
        (".hidden", "hidden"),
        ("--option", "option"),
        ("Fahrt ü v1.2", "Fahrt_ü_v1.2"),
        ("???", "sweep"),
        ("x" * 300, "x" * 100),
    ],
)
def test_file_stem(name, stem):
    assert file_stem(name) == stem


# ---------------------------------------------------------------------------------------
# the optima figure: one panel per value of the first other axis, line styles for the rest

MEASURES = {
    "a_eff_ms2": "effective acceleration",
    "a_wb_rms_ms2": "Wb-weighted RMS acceleration",
    "sperling_wz": "Sperling index Wz",
}
PRESETS = ("y25-empty", "y25-laden")
LAWS = ("constant", "lenoir")
SPEEDS = (60.0, 80.0, 120.0)


def synthetic_optima(presets=PRESETS, laws=LAWS, speeds=SPEEDS):
    """An optimum table as aggregate.optima writes it, every value telling its row apart:
    the optimum of measure k at (preset i, law j, speed v) is 1 + i + 0.1 j + 0.01 k + v/1000;
    the last speed of each line at the grid edge."""
    rows = []
    for i, preset in enumerate(presets):
        for j, law in enumerate(laws):
            for v in speeds:
                row = {"preset": preset, "friction_law": law, "speed_kmh": v, "n_seeds": 4}
                for k, metric in enumerate(MEASURES):
                    names = optimum_columns(metric)
                    opt = 1.0 + i + 0.1 * j + 0.01 * k + v / 1000.0
                    row.update(
                        {
                            names["opt"]: opt,
                            names["min"]: 0.5,
                            names["edge"]: v == speeds[-1],
                            names["p05"]: opt - 0.2,
                            names["p50"]: opt,
                            names["p95"]: opt + 0.3,
                            names["ci_lo"]: opt - 0.1,
                            names["ci_hi"]: opt + 0.1,
                            names["near_lo"]: opt - 0.5,
                            names["near_hi"]: opt + 0.5,
                        }
                    )
                rows.append(row)
    return pd.DataFrame(rows)


def _lines(ax):
    """The measure lines of a panel, by label (the edge markers have none)."""
    return {
        line.get_label(): line for line in ax.get_lines() if not line.get_label().startswith("_")
    }


def _dodge(k, speeds=SPEEDS, n=len(MEASURES)):
    return (k - 0.5 * (n - 1)) * 0.01 * (max(speeds) - min(speeds))


def test_optima_figure_has_a_panel_per_value_of_the_first_other_axis():
    table = synthetic_optima()
    axes = ["preset", "friction_law", "speed_kmh", "static_friction_kn", "seed"]
    fig = optima_figure(table, axes)
    assert len(fig.axes) == 2
    assert [ax.get_title() for ax in fig.axes] == ["preset y25-empty", "preset y25-laden"]
    left, right = fig.axes
    assert left.get_shared_y_axes().joined(left, right)
    assert left.get_ylabel() == "optimum static friction force Fs [kN]" and not right.get_ylabel()
    assert [ax.get_xlabel() for ax in fig.axes] == ["speed [km/h]"] * 2
    for ax, preset in zip(fig.axes, PRESETS):
        lines = _lines(ax)
        # one line per measure and law, and nothing of the other preset
        assert sorted(lines) == sorted(
            f"{text}, friction law {law}" for text in MEASURES.values() for law in LAWS
        )
        for k, (metric, text) in enumerate(MEASURES.items()):
            names = optimum_columns(metric)
            for j, law in enumerate(LAWS):
                line = lines[f"{text}, friction law {law}"]
                rows = table[(table.preset == preset) & (table.friction_law == law)].sort_values(
                    "speed_kmh"
                )
                xy = line.get_xydata()
                np.testing.assert_allclose(xy[:, 0], rows["speed_kmh"] + _dodge(k), rtol=1e-12)
                np.testing.assert_allclose(xy[:, 1], rows[names["opt"]], rtol=1e-12)
                # a law keeps its line style in every panel; a measure its colour
                assert line.get_linestyle() == ("-", "--")[j]
                assert (
                    line.get_color()
                    == _lines(fig.axes[0])[f"{text}, friction law {law}"].get_color()
                )
        # the hollow markers at the grid edge: the last speed of every line
        hollow = [line for line in ax.get_lines() if line.get_markerfacecolor() == "white"]
        assert len(hollow) == len(MEASURES) * len(LAWS)
        assert all(line.get_xdata()[0] == pytest.approx(SPEEDS[-1], abs=1.0) for line in hollow)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        *MEASURES.values(),
        "friction law constant",
        "friction law lenoir",
    ]
    fig.canvas.draw()  # lays out without warnings


def test_optima_figure_with_one_other_axis_has_panels_and_no_line_styles():
    table = synthetic_optima(laws=("lenoir",)).drop(columns="friction_law")
    fig = optima_figure(table, ["preset", "speed_kmh", "static_friction_kn"])
    assert [ax.get_title() for ax in fig.axes] == ["preset y25-empty", "preset y25-laden"]
    for ax, preset in zip(fig.axes, PRESETS):
        lines = _lines(ax)
        assert sorted(lines) == sorted(MEASURES.values())
        rows = table[table.preset == preset].sort_values("speed_kmh")
        for k, (metric, text) in enumerate(MEASURES.items()):
            np.testing.assert_allclose(
                lines[text].get_xydata(),
                np.column_stack(
                    [rows["speed_kmh"] + _dodge(k), rows[optimum_columns(metric)["opt"]]]
                ),
                rtol=1e-12,
            )
            assert lines[text].get_linestyle() == "-"
    assert [t.get_text() for t in fig.legends[0].get_texts()] == list(MEASURES.values())
    # without other axes: one panel, as before
    one = table[table.preset == PRESETS[0]].drop(columns="preset")
    fig = optima_figure(one, ["speed_kmh", "static_friction_kn", "seed"])
    assert len(fig.axes) == 1 and "minimum of each" in fig.axes[0].get_title()
    assert sorted(_lines(fig.axes[0])) == sorted(MEASURES.values())


def test_string_axes_are_aggregated_and_plotted(tmp_path):
    runs = pd.concat(
        [
            synthetic_runs([60.0, 80.0, 120.0]).assign(preset=p, friction_law=law)
            for p in PRESETS
            for law in LAWS
        ],
        ignore_index=True,
    )
    runs["a_eff_ms2"] *= runs["preset"].map({PRESETS[0]: 1.0, PRESETS[1]: 1.3})
    runs["a_wb_rms_ms2"] = 0.6 * runs["a_eff_ms2"] + 0.05 * runs["static_friction_kn"]
    runs["sperling_wz"] = 2.0 + runs["a_eff_ms2"] - 0.05 * runs["static_friction_kn"]
    runs["run_id"] = [f"r{i}" for i in range(len(runs))]
    runs["group_id"] = (
        runs["preset"] + "-" + runs["friction_law"] + "-" + runs["speed_kmh"].map("{:g}".format)
    )
    axes = ["preset", "friction_law", "speed_kmh", "static_friction_kn", "seed"]
    write_sweep(tmp_path, runs)
    paths = plot_sweep(tmp_path, axes=axes)
    assert [p.name for p in paths] == FIG12 + SURFACES + OPTIMA
    for path in paths:
        check_png(path)
    opt = pd.read_parquet(tmp_path / "optimum.parquet")  # aggregate.optima's, as plotted
    assert len(opt) == 2 * 2 * 3 and set(opt["preset"]) == set(PRESETS)
    assert opt["static_friction_opt_kn"].notna().all()
    fig = optima_figure(opt, axes)
    assert [ax.get_title() for ax in fig.axes] == [f"preset {p}" for p in PRESETS]
    # four panels of the surface: every preset and law
    surf = pd.read_parquet(tmp_path / "surface.parquet")
    assert len(surf) == 2 * 2 * 3 * len(FRICTION_KN)
    titles = [
        ax.get_title()
        for ax in surface_figure(surf, opt, axes).axes
        if ax.get_visible() and ax.get_title()
    ]
    assert titles == [f"preset {p}, friction law {law}" for p in PRESETS for law in LAWS]
