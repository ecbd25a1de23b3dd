"""Synthetic a_eff curves whose ensemble optimum is known, with seed-to-seed noise calibrated
from real runs: the adaptive sweep's stopping rule tested against the truth.

Calibration (``data/adaptive_calibration.json``): a uniform sweep of the paper's vehicle at
80 and 120 km/h, static friction 0.25-10 kN in 0.25 kN steps, 160 seeds (1000-1159),
``irregularity.rms_mm = 2.19``. Per speed it holds the mean over seeds of ln a_eff at every
level, ``m``, and each of the 160 tracks' deviation from it, ``d_j``.

The synthetic world is those 160 tracks: a synthetic seed draws one of them, the same track
at both speeds (as a real seed is), and its curve is ``a(F) = exp(m(F) + d_j(F))`` with
``m`` and ``d_j`` cubic splines through the levels, so that an adaptive sweep may ask for
any friction between them. Its noise is the real runs' own, heavy tails and correlation
across friction and speed included (a Gaussian model fitted to them gave intervals a third
narrower than the real runs' at 32 seeds). The ensemble value the optimum minimises,
sqrt(E a^2), is the mean over the 160 tracks, ``exp(m) sqrt(mean_j exp(2 d_j))``, known
exactly; its minimum is the true optimum.

``python tests/synthetic_curves.py --reps 400`` runs the coverage study of the
documentation (docs/guide/adaptive.md); the test suite runs a smaller one.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize_scalar

from frictionride import adaptive, spec as spec_mod

CALIBRATION = Path(__file__).with_name("data") / "adaptive_calibration.json"


class SyntheticCurves:
    """The calibrated model at each speed; ``rep`` makes an independent set of tracks."""

    def __init__(self, rep: int = 0, path: Path = CALIBRATION):
        doc = json.loads(Path(path).read_text())
        self.rep = rep
        self.speeds = {}
        for speed, part in doc["speeds"].items():
            f = np.asarray(part["friction_kn"])
            self.speeds[float(speed)] = (
                CubicSpline(f, part["log_mean"]),
                CubicSpline(f, np.asarray(part["deviations"]).T),  # (level, track)
                (float(f[0]), float(f[-1])),
            )
        self.n_tracks = len(doc["seeds"])

    def track(self, seed: int) -> int:
        """The calibration track a synthetic seed of this repetition draws."""
        return int(np.random.default_rng([self.rep, int(seed)]).integers(self.n_tracks))

    def a_eff(self, speed_kmh: float, friction_kn, seed: int) -> np.ndarray:
        mean, deviations, _ = self.speeds[float(speed_kmh)]
        f = np.asarray(friction_kn, dtype=float)
        return np.exp(mean(f) + deviations(f)[..., self.track(seed)])

    def ensemble(self, speed_kmh: float, friction_kn) -> np.ndarray:
        mean, deviations, _ = self.speeds[float(speed_kmh)]
        f = np.asarray(friction_kn, dtype=float)
        return np.exp(mean(f)) * np.sqrt(np.mean(np.exp(2.0 * deviations(f)), axis=-1))

    def true_optimum(self, speed_kmh: float) -> float:
        lo, hi = self.speeds[float(speed_kmh)][2]
        grid = np.linspace(lo, hi, 4001)
        i = int(np.argmin(self.ensemble(speed_kmh, grid)))
        res = minimize_scalar(
            lambda x: float(self.ensemble(speed_kmh, x)),
            bounds=(grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]),
            method="bounded",
            options={"xatol": 1e-7},
        )
        return float(res.x)


def spec(
    target_kn: float,
    speeds=(80.0, 120.0),
    step_kn: float = 1.0,
    seeds: int = 4,
    budget: int | None = None,
    confidence: float = 0.9,
    max_step_kn: float | None = None,
) -> spec_mod.SweepSpec:
    """An adaptive spec over the calibrated range, starting from ``step_kn`` and ``seeds``."""
    adaptive_table = {"target_ci_kn": target_kn, "confidence": confidence}
    if budget is not None:
        adaptive_table["budget_runs"] = budget
    if max_step_kn is not None:
        adaptive_table["max_step_kn"] = max_step_kn
    return spec_mod.parse(
        {
            "name": "synthetic",
            "axes": {
                "run.speed_kmh": list(speeds),
                "static_friction_kn": {"start": 0.25, "stop": 10.0, "step": step_kn},
                "irregularity.seed": {"start": 0, "count": seeds},
            },
            "adaptive": adaptive_table,
        }
    )


def evaluator(model: SyntheticCurves, sweep: spec_mod.SweepSpec):
    """``evaluate`` for :func:`frictionride.adaptive.run_rounds`: the model's values of the
    spec's grid (``None``) or of a round's blocks, every run so far as a runs table."""
    return curve_evaluator(model.a_eff, sweep)


def curve_evaluator(curve, sweep: spec_mod.SweepSpec):
    """:func:`evaluator` of any ``curve(speed_kmh, friction_kn array, seed)`` -> a_eff."""
    tables: list[pd.DataFrame] = []

    def cells_of(block_spec):
        speeds = block_spec.axes["run.speed_kmh"]
        rows = []
        for v in speeds:
            for seed in block_spec.axes["irregularity.seed"]:
                f = np.asarray(block_spec.axes["static_friction_kn"], dtype=float)
                for fi, a in zip(f, curve(v, f, seed)):
                    rows.append((v, float(fi), int(seed), float(a)))
        return pd.DataFrame(rows, columns=["speed_kmh", "static_friction_kn", "seed", "a_eff_ms2"])

    def evaluate(new_round):
        if new_round is None:
            tables.append(cells_of(sweep))
        else:
            tables.extend(cells_of(adaptive.block_spec(sweep, b)) for b in new_round.blocks)
        return pd.concat(tables, ignore_index=True)

    return evaluate


def study(reps: int, target_kn: float, first_rep: int = 0, **spec_options) -> pd.DataFrame:
    """One adaptive sweep per repetition on independent tracks: per speed, the interval
    reached, whether it covers the true optimum, the runs spent and the rounds."""
    sweep = spec(target_kn, **spec_options)
    rows = []
    for rep in range(first_rep, first_rep + reps):
        model = SyntheticCurves(rep)
        outcome = adaptive.run_rounds(sweep, evaluator(model, sweep))
        for status in outcome.statuses:
            speed = dict(status.point)["run.speed_kmh"]
            truth = model.true_optimum(speed)
            rows.append(
                {
                    "rep": rep,
                    "speed_kmh": speed,
                    "true_opt_kn": truth,
                    "opt_kn": status.optimum_kn,
                    "ci_lo_kn": status.ci_lo_kn,
                    "ci_hi_kn": status.ci_hi_kn,
                    "half_width_kn": status.half_width_kn,
                    "covered": status.ci_lo_kn <= truth <= status.ci_hi_kn,
                    "bootstrap_lo_kn": status.bootstrap_lo_kn,
                    "bootstrap_hi_kn": status.bootstrap_hi_kn,
                    "bootstrap_covered": status.bootstrap_lo_kn <= truth <= status.bootstrap_hi_kn,
                    "runs": status.runs,
                    "n_seeds": status.n_seeds,
                    "state": status.state,
                    "rounds": len(outcome.rounds),
                    "uniform_runs": adaptive.uniform_runs(sweep, status),
                }
            )
    return pd.DataFrame(rows)


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion k/n (95 % by default)."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=400)
    parser.add_argument("--target-ci-kn", type=float, default=0.1)
    parser.add_argument("--confidence", type=float, default=0.9)
    args = parser.parse_args(argv)
    table = study(args.reps, args.target_ci_kn, confidence=args.confidence)
    for speed, part in table.groupby("speed_kmh"):
        k, n = int(part.covered.sum()), len(part)
        lo, hi = wilson(k, n)
        kb = int(part.bootstrap_covered.sum())
        print(
            f"{speed:g} km/h: coverage {k}/{n} = {k / n:.3f} (95 % {lo:.3f}-{hi:.3f}), "
            f"of the bootstrap interval alone {kb / n:.3f}; "
            f"half-width median {part.half_width_kn.median():.4f} kN; runs median "
            f"{part.runs.median():.0f} (uniform grid for the same seeds "
            f"{part.uniform_runs.median():.0f}); states {part.state.value_counts().to_dict()}"
        )
    k, n = int(table.covered.sum()), len(table)
    lo, hi = wilson(k, n)
    print(
        f"both: {k}/{n} = {k / n:.3f} (95 % {lo:.3f}-{hi:.3f}); rounds median {table.rounds.median()}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
