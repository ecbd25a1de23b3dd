"""Aggregates of a synthetic sweep, checked against numpy on the same numbers."""

import numpy as np
import pandas as pd
import pytest

from frictionride import ParameterError
from frictionride.aggregate import (
    average_column,
    ensemble_column,
    optima,
    optimum,
    optimum_columns,
    parabolic_minimum,
    stat_column,
    surface,
    write_aggregates,
)

FRICTION_KN = np.linspace(1.0, 4.0, 7)
SPEEDS_KMH = np.array([80.0, 120.0])
VERTEX_KN = {80.0: 2.6, 120.0: 2.45}  # a_eff parabola vertex per speed (before seed shift)
CURVATURE = {80.0: 0.3, 120.0: 0.5}
FLOOR_MS2 = {80.0: 0.4, 120.0: 0.7}
SHIFT_KN = np.array([-0.2, -0.1, 0.0, 0.15, 0.3])  # per-seed shift of the vertex
OFFSET_MS2 = np.array([0.02, -0.01, 0.0, 0.03, -0.015])  # per-seed offset
MOVED = [
    "a_max_ms2",
    "stick_fraction",
    "peak_frequency_hz",
    "hf_energy_fraction",
    "dq_min_n",
    "dq_max_n",
    "stick_distance_m",
    "irregularity_rms_mm",
]


def a_eff(speed, fs, seed_index, vertex=None):
    vertex = VERTEX_KN[speed] if vertex is None else vertex
    return (
        FLOOR_MS2[speed]
        + OFFSET_MS2[seed_index]
        + CURVATURE[speed] * (fs - vertex - SHIFT_KN[seed_index]) ** 2
    )


def synthetic_runs(seeds=5, speeds=SPEEDS_KMH, masses=None, extra=(), vertex=None, rng_seed=1):
    """Runs table of a speed x friction x seed sweep (optionally x car body mass), shuffled."""
    rng = np.random.default_rng(rng_seed)
    rows = []
    for mass in masses if masses is not None else [9350.0]:
        for speed in speeds:
            for fs in FRICTION_KN:
                for s in range(seeds):
                    a = a_eff(speed, fs, s, vertex) * mass / 9350.0
                    row = {
                        "run_id": f"r{len(rows)}",
                        "group_id": f"g{speed:g}",
                        "speed_kmh": speed,
                        "static_friction_kn": fs,
                        "seed": 100 + s,
                        "carbody_mass_kg": mass,
                        "dt_s": 5e-5,
                        "level": "low",
                        "a_eff_ms2": a,
                        "slip_events": int(rng.integers(0, 50)),
                        "contact_loss": bool(rng.random() < 0.1),
                        "contact_loss_steps": 0,
                        "steps": 100,
                        "elapsed_s": 0.1,
                        "kinetic_friction_kn": fs * 0.15 / 0.18,
                    }
                    for name in MOVED + list(extra):
                        row[name] = rng.normal(1.0, 0.3)
                    rows.append(row)
    frame = pd.DataFrame(rows)
    return frame.sample(frac=1.0, random_state=3).reset_index(drop=True)


def cube(runs, column, keys):
    """``column`` as an array over (keys..., seed), from a sort of the runs table."""
    ordered = runs.sort_values(keys + ["seed"])
    shape = [runs[k].nunique() for k in keys] + [runs["seed"].nunique()]
    return ordered[column].to_numpy(dtype=float).reshape(shape)


AXES = ["speed_kmh", "static_friction_kn", "seed"]


def test_column_names():
    assert stat_column("a_eff_ms2", "mean") == "a_eff_mean_ms2"
    assert stat_column("hf_energy_fraction", "mean") == "hf_energy_fraction_mean"
    assert stat_column("dq_min_n", "p05") == "dq_min_p05_n"
    assert stat_column("sperling_wz", "std") == "sperling_wz_std"
    assert optimum_columns("a_wb_rms_ms2")["opt"] == "static_friction_opt_a_wb_rms_kn"


def test_surface_statistics_match_numpy():
    runs = synthetic_runs()
    surf = surface(runs, AXES)
    keys = ["speed_kmh", "static_friction_kn"]
    assert len(surf) == 2 * 7
    assert list(surf.columns[:2]) == keys
    assert surf[keys].equals(surf[keys].sort_values(keys).reset_index(drop=True))
    assert (surf["n_seeds"] == 5).all()
    for metric in ["a_eff_ms2", "slip_events"] + MOVED:
        values = cube(runs, metric, keys).reshape(-1, 5)
        np.testing.assert_allclose(
            surf[stat_column(metric, "mean")], values.mean(axis=1), rtol=1e-13
        )
        np.testing.assert_allclose(
            surf[stat_column(metric, "std")], values.std(axis=1, ddof=1), rtol=1e-12
        )
        for q in (5, 50, 95):
            np.testing.assert_allclose(
                surf[stat_column(metric, f"p{q:02d}")], np.percentile(values, q, axis=1), rtol=1e-12
            )
    lost = cube(runs, "contact_loss", keys).reshape(-1, 5).astype(bool)
    np.testing.assert_array_equal(surf["contact_loss_any"], lost.any(axis=1))
    np.testing.assert_allclose(surf["contact_loss_fraction"], lost.mean(axis=1))
    assert "stick_fraction_mean" in surf and "a_max_mean_ms2" in surf
    assert "a_wb_rms_mean_ms2" not in surf and "seed" not in surf


def test_surface_takes_later_metrics_and_skips_nan():
    runs = synthetic_runs(extra=("a_wb_rms_ms2", "sperling_wz"))
    runs.loc[0, "peak_frequency_hz"] = np.nan
    surf = surface(runs, AXES)
    for name in ("a_wb_rms_mean_ms2", "a_wb_rms_p95_ms2", "sperling_wz_mean", "sperling_wz_std"):
        assert name in surf
    point = (surf.speed_kmh == runs.speed_kmh[0]) & (
        surf.static_friction_kn == runs.static_friction_kn[0]
    )
    same = (runs.speed_kmh == runs.speed_kmh[0]) & (
        runs.static_friction_kn == runs.static_friction_kn[0]
    )
    kept = runs.loc[same, "peak_frequency_hz"].dropna().to_numpy()
    assert kept.size == 4
    assert surf.loc[point, "peak_frequency_mean_hz"].item() == pytest.approx(kept.mean())
    assert surf.loc[point, "n_seeds"].item() == 5


def ensemble_rms(speed, vertex=None, friction_kn=FRICTION_KN):
    """sqrt(mean a_eff^2) over the five seeds at every grid friction, by numpy."""
    return np.array(
        [
            np.sqrt(np.mean([a_eff(speed, fs, s, vertex) ** 2 for s in range(5)]))
            for fs in friction_kn
        ]
    )


def vertex_through_lowest_three(x, y):
    """The minimum of the parabola through the lowest sample and its neighbours (polyfit)."""
    i = int(np.argmin(y))
    c2, c1, c0 = np.polyfit(x[i - 1 : i + 2], y[i - 1 : i + 2], 2)
    x_min = -c1 / (2.0 * c2)
    return x_min, c0 + c1 * x_min + c2 * x_min**2


def test_surface_ensemble_columns_match_numpy():
    runs = synthetic_runs(extra=("a_wb_rms_ms2", "sperling_wz"))
    runs["sperling_wz"] += 2.0  # Wz is positive
    surf = surface(runs, AXES)
    keys = ["speed_kmh", "static_friction_kn"]
    assert ensemble_column("a_eff_ms2") == "a_eff_ens_rms_ms2"
    assert ensemble_column("a_wb_rms_ms2") == "a_wb_rms_ens_rms_ms2"
    assert ensemble_column("sperling_wz") == "sperling_wz_ens"
    for metric, power in (("a_eff_ms2", 2.0), ("a_wb_rms_ms2", 2.0), ("sperling_wz", 1 / 0.15)):
        values = cube(runs, metric, keys).reshape(-1, 5)
        expected = np.mean(values**power, axis=1) ** (1.0 / power)
        np.testing.assert_allclose(surf[ensemble_column(metric)], expected, rtol=1e-12)
        # a power mean of order > 1 lies above the mean where the seeds differ
        assert (surf[ensemble_column(metric)] > surf[stat_column(metric, "mean")]).all()
    assert "a_max_ens_rms_ms2" not in surf and "stick_fraction_ens" not in surf
    assert average_column("a_eff_ms2") == "a_eff_ens_rms_ms2"
    assert average_column("a_eff_ms2", "mean") == "a_eff_mean_ms2"
    assert average_column("a_max_ms2") == "a_max_mean_ms2"  # no ensemble power: the mean
    with pytest.raises(ParameterError, match="average"):
        average_column("a_eff_ms2", "median")


def test_optimum_minimises_the_ensemble_rms_by_default():
    runs = synthetic_runs()
    opt = optimum(runs, AXES)
    assert opt.equals(optimum(runs, AXES, average="ensemble"))
    for _, row in opt.iterrows():
        v = row["speed_kmh"]
        x_min, y_min = vertex_through_lowest_three(FRICTION_KN, ensemble_rms(v))
        assert row["static_friction_opt_kn"] == pytest.approx(x_min, rel=1e-9)
        assert row["a_eff_min_ms2"] == pytest.approx(y_min, rel=1e-9)
        assert not row["at_grid_edge"]
    # not the mean's vertex (VERTEX_KN + mean shift, test_optimum_of_the_mean_is_...)
    mean_opt = optimum(runs, AXES, average="mean")["static_friction_opt_kn"].to_numpy()
    assert np.all(np.abs(opt["static_friction_opt_kn"].to_numpy() - mean_opt) > 1e-5)
    with pytest.raises(ParameterError, match="average"):
        optimum(runs, AXES, average="median")
    with pytest.raises(ParameterError, match="bootstrap_samples"):
        optimum(runs, AXES, bootstrap_samples=0)


def test_the_ensemble_rms_counts_the_seeds_spread():
    """Seeds that agree at high friction and disagree at low friction, about the same mean
    curve: the mean of per-seed RMS values does not see the spread, the ensemble RMS (the
    RMS of all sections pooled) does, and its optimum moves up, away from the spread."""
    spread = 0.8 * np.exp(-(FRICTION_KN - 1.0) / 1.5)  # relative spread, falling with friction
    z = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])  # mean 0
    rows = [
        {
            "speed_kmh": 80.0,
            "static_friction_kn": fs,
            "seed": s,
            "a_eff_ms2": (0.5 + 0.2 * (fs - 2.5) ** 2) * (1.0 + c * z[s]),
        }
        for fs, c in zip(FRICTION_KN, spread)
        for s in range(5)
    ]
    runs = pd.DataFrame(rows)
    mean_opt = optimum(runs, AXES, average="mean")["static_friction_opt_kn"].item()
    ens_opt = optimum(runs, AXES)["static_friction_opt_kn"].item()
    assert mean_opt == pytest.approx(2.5, rel=1e-12)  # the mean curve is the parabola
    assert ens_opt > mean_opt + 0.005


def test_optimum_of_the_mean_is_the_parabola_vertex():
    runs = synthetic_runs()
    opt = optimum(runs, AXES, average="mean")
    assert list(opt["speed_kmh"]) == [80.0, 120.0]
    for _, row in opt.iterrows():
        v = row["speed_kmh"]
        # the mean over seeds of k (x - x0 - s)^2 + c is a parabola with vertex x0 + mean(s)
        assert row["static_friction_opt_kn"] == pytest.approx(
            VERTEX_KN[v] + SHIFT_KN.mean(), rel=1e-12
        )
        expected_min = FLOOR_MS2[v] + OFFSET_MS2.mean() + CURVATURE[v] * SHIFT_KN.var()
        assert row["a_eff_min_ms2"] == pytest.approx(expected_min, rel=1e-12)
        assert not row["at_grid_edge"]
        seed_opt = VERTEX_KN[v] + SHIFT_KN
        for q in (5, 50, 95):
            assert row[f"static_friction_opt_p{q:02d}_kn"] == pytest.approx(
                np.percentile(seed_opt, q), rel=1e-12
            )
        assert row["n_seeds"] == 5


def test_near_optimum_range_by_hand():
    """The grid frictions whose ensemble value lies within 1 % of the curve's minimum."""
    runs = synthetic_runs()
    opt = optimum(runs, AXES).set_index("speed_kmh")
    of_mean = optimum(runs, AXES, average="mean").set_index("speed_kmh")
    for v in SPEEDS_KMH:
        ens = ensemble_rms(v)
        near = FRICTION_KN[ens <= 1.01 * ens.min()]
        assert opt.loc[v, "static_friction_near_opt_lo_kn"] == near.min()
        assert opt.loc[v, "static_friction_near_opt_hi_kn"] == near.max()
        # the mean of k (x - x0 - s)^2 + c + o, on the grid
        mean = np.array([np.mean([a_eff(v, fs, s) for s in range(5)]) for fs in FRICTION_KN])
        near = FRICTION_KN[mean <= 1.01 * mean.min()]
        assert of_mean.loc[v, "static_friction_near_opt_lo_kn"] == near.min()
        assert of_mean.loc[v, "static_friction_near_opt_hi_kn"] == near.max()
    # by hand, one seed: within 1 % of 1.0 are 1.0 and 1.008, not 1.015 nor 1.05
    values = [1.30, 1.15, 1.015, 1.0, 1.008, 1.05, 1.2]
    one = pd.DataFrame(
        {"speed_kmh": 80.0, "static_friction_kn": FRICTION_KN, "seed": 0, "a_eff_ms2": values}
    )
    row = optimum(one, AXES).iloc[0]
    assert (row["static_friction_near_opt_lo_kn"], row["static_friction_near_opt_hi_kn"]) == (
        FRICTION_KN[3],
        FRICTION_KN[4],
    )
    flat = synthetic_runs()
    flat["a_eff_ms2"] = 0.5 + 1e-4 * flat["static_friction_kn"]  # a plateau: all within 1 %
    opt = optimum(flat, AXES)
    assert (opt["static_friction_near_opt_lo_kn"] == FRICTION_KN[0]).all()
    assert (opt["static_friction_near_opt_hi_kn"] == FRICTION_KN[-1]).all()


def test_minimum_at_the_grid_edge_is_clamped_and_flagged():
    runs = synthetic_runs(vertex=0.3)  # every seed's vertex lies below the first grid point
    opt = optimum(runs, AXES)
    assert opt["at_grid_edge"].all()
    np.testing.assert_array_equal(opt["static_friction_opt_kn"], FRICTION_KN[0])
    np.testing.assert_array_equal(opt["static_friction_opt_p95_kn"], FRICTION_KN[0])
    for _, row in opt.iterrows():
        v = row["speed_kmh"]
        assert row["a_eff_min_ms2"] == pytest.approx(ensemble_rms(v, 0.3)[0], rel=1e-13)
    of_mean = optimum(runs, AXES, average="mean")
    assert of_mean["at_grid_edge"].all()
    for _, row in of_mean.iterrows():
        grid_mean = np.mean([a_eff(row["speed_kmh"], FRICTION_KN[0], s, 0.3) for s in range(5)])
        assert row["a_eff_min_ms2"] == pytest.approx(grid_mean, rel=1e-13)


def test_parabolic_minimum_cases():
    x = np.array([0.0, 1.0, 3.0, 4.0])  # uneven spacing
    assert parabolic_minimum(x, 2.0 * (x - 1.7) ** 2 + 0.5) == pytest.approx((1.7, 0.5, False))
    assert parabolic_minimum(x, np.ones(4)) == (0.0, 1.0, True)  # flat: lowest first point
    assert parabolic_minimum(x, -x) == (4.0, -4.0, True)
    x_min, y_min, edge = parabolic_minimum([], [])
    assert np.isnan(x_min) and np.isnan(y_min) and edge


def test_single_seed():
    runs = synthetic_runs(seeds=1)
    surf = surface(runs, AXES)
    assert (surf["n_seeds"] == 1).all()
    assert surf["a_eff_std_ms2"].isna().all()
    np.testing.assert_array_equal(surf["a_eff_p05_ms2"], surf["a_eff_mean_ms2"])
    np.testing.assert_array_equal(surf["a_eff_p95_ms2"], surf["a_eff_mean_ms2"])
    opt = optimum(runs, AXES)
    np.testing.assert_allclose(
        opt["static_friction_opt_kn"], [VERTEX_KN[v] + SHIFT_KN[0] for v in SPEEDS_KMH], rtol=1e-12
    )
    np.testing.assert_array_equal(opt["static_friction_opt_p05_kn"], opt["static_friction_opt_kn"])
    assert (opt["n_seeds"] == 1).all()
    # one seed: no bootstrap, no confidence interval
    assert opt["static_friction_opt_ci_lo_kn"].isna().all()
    assert opt["static_friction_opt_ci_hi_kn"].isna().all()


def test_no_seed_axis():
    runs = synthetic_runs(seeds=1).drop(columns="seed")
    axes = ["speed_kmh", "static_friction_kn"]
    surf = surface(runs, axes)
    assert len(surf) == 14 and (surf["n_seeds"] == 1).all()
    opt = optimum(runs, axes)
    np.testing.assert_allclose(
        opt["static_friction_opt_kn"], [VERTEX_KN[v] + SHIFT_KN[0] for v in SPEEDS_KMH], rtol=1e-12
    )
    np.testing.assert_array_equal(opt["static_friction_opt_p50_kn"], opt["static_friction_opt_kn"])
    assert (opt["n_seeds"] == 1).all()
    assert opt["static_friction_opt_ci_lo_kn"].isna().all()


def test_extra_axis():
    masses = [9350.0, 18700.0]
    runs = synthetic_runs(masses=masses)
    axes = ["carbody_mass_kg", "speed_kmh", "static_friction_kn", "seed"]
    surf = surface(runs, axes)
    keys = axes[:3]
    assert len(surf) == 2 * 2 * 7
    values = cube(runs, "a_eff_ms2", keys).reshape(-1, 5)
    np.testing.assert_allclose(surf["a_eff_mean_ms2"], values.mean(axis=1), rtol=1e-13)
    opt = optimum(runs, axes)
    assert list(zip(opt.carbody_mass_kg, opt.speed_kmh)) == [
        (m, v) for m in masses for v in SPEEDS_KMH
    ]
    # scaling a_eff by the mass ratio moves the minimum value but not its place
    np.testing.assert_allclose(
        opt["static_friction_opt_kn"].to_numpy()[2:],
        opt["static_friction_opt_kn"].to_numpy()[:2],
        rtol=1e-12,
    )
    np.testing.assert_allclose(
        opt["a_eff_min_ms2"].to_numpy()[2:], 2.0 * opt["a_eff_min_ms2"].to_numpy()[:2], rtol=1e-12
    )
    of_mean = optimum(runs, axes, average="mean")
    np.testing.assert_allclose(
        of_mean["static_friction_opt_kn"],
        [VERTEX_KN[v] + SHIFT_KN.mean() for _ in masses for v in SPEEDS_KMH],
        rtol=1e-12,
    )


def test_optimum_of_another_metric_and_without_friction_axis():
    runs = synthetic_runs()
    runs["a_wb_rms_ms2"] = 2.0 * runs["a_eff_ms2"]
    opt = optimum(runs, AXES, metric="a_wb_rms_ms2")
    names = [
        "static_friction_opt_a_wb_rms_kn",
        "a_wb_rms_min_ms2",
        "at_grid_edge_a_wb_rms",
        "static_friction_opt_a_wb_rms_p05_kn",
        "static_friction_opt_a_wb_rms_p95_kn",
        "static_friction_opt_a_wb_rms_ci_lo_kn",
        "static_friction_opt_a_wb_rms_ci_hi_kn",
    ]
    assert all(n in opt for n in names)
    ref = optimum(runs, AXES)
    np.testing.assert_allclose(
        opt["static_friction_opt_a_wb_rms_kn"], ref["static_friction_opt_kn"], rtol=1e-12
    )
    np.testing.assert_allclose(opt["a_wb_rms_min_ms2"], 2.0 * ref["a_eff_min_ms2"], rtol=1e-12)
    fixed = runs[runs.static_friction_kn == FRICTION_KN[2]]
    empty = optimum(fixed, ["speed_kmh", "seed"])
    assert empty.empty and "static_friction_opt_kn" in empty and "speed_kmh" in empty
    with pytest.raises(ParameterError, match="metric"):
        optimum(runs, AXES, metric="nonexistent_ms2")
    with pytest.raises(ParameterError, match="axes"):
        surface(runs, ["speed_kmh", "mu_x"])


def test_write_aggregates(tmp_path):
    runs = synthetic_runs()
    folder = tmp_path / "runs"
    folder.mkdir()
    for i, (_, group) in enumerate(runs.groupby("speed_kmh")):
        group.to_parquet(folder / f"group-{i}.parquet", index=False)
    paths = write_aggregates(tmp_path, AXES)
    assert paths == {
        "surface": tmp_path / "surface.parquet",
        "optimum": tmp_path / "optimum.parquet",
    }
    pd.testing.assert_frame_equal(
        pd.read_parquet(paths["surface"]), surface(runs, AXES), check_dtype=False
    )
    pd.testing.assert_frame_equal(
        pd.read_parquet(paths["optimum"]), optimum(runs, AXES), check_dtype=False
    )
    # each aggregate with its whole-file checksum record, nothing else
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "_optimum.parquet.sha256",
        "_surface.parquet.sha256",
        "optimum.parquet",
        "runs",
        "surface.parquet",
    ]


def test_write_aggregates_without_runs(tmp_path):
    with pytest.raises(ParameterError, match="runs/"):
        write_aggregates(tmp_path, AXES)
    (tmp_path / "runs").mkdir()
    with pytest.raises(ParameterError, match="runs/"):
        write_aggregates(tmp_path, AXES)


def test_write_aggregates_puts_the_three_optima_side_by_side(tmp_path):
    runs = synthetic_runs(masses=[9350.0, 18700.0])
    runs["a_wb_rms_ms2"] = 0.5 * runs["a_eff_ms2"] + 0.1 * runs["static_friction_kn"]
    runs["sperling_wz"] = 2.0 + runs["a_eff_ms2"] - 0.05 * runs["static_friction_kn"]
    folder = tmp_path / "runs"
    folder.mkdir()
    for i, (_, group) in enumerate(runs.groupby(["carbody_mass_kg", "speed_kmh"])):
        group.to_parquet(folder / f"group-{i}.parquet", index=False)
    axes = ["carbody_mass_kg", "speed_kmh", "static_friction_kn", "seed"]
    written = pd.read_parquet(write_aggregates(tmp_path, axes)["optimum"])
    a_eff = optimum(runs, axes)
    pd.testing.assert_frame_equal(written[list(a_eff.columns)], a_eff, check_dtype=False)
    for metric in ("a_wb_rms_ms2", "sperling_wz"):
        other = optimum(runs, axes, metric=metric).drop(columns="n_seeds")
        pd.testing.assert_frame_equal(written[list(other.columns)], other, check_dtype=False)
    # the weighted measures pull the optimum down (Wb) and up (Sperling) from a_eff's
    assert (written["static_friction_opt_a_wb_rms_kn"] < written["static_friction_opt_kn"]).all()
    assert (written["static_friction_opt_sperling_wz_kn"] > written["static_friction_opt_kn"]).all()
    assert len(written) == 4 and list(written.columns[:2]) == ["carbody_mass_kg", "speed_kmh"]
    # without axes besides friction and seed: one row
    one = optima(runs[(runs.speed_kmh == 80.0) & (runs.carbody_mass_kg == 9350.0)], AXES[1:])
    assert len(one) == 1 and "static_friction_opt_sperling_wz_kn" in one
