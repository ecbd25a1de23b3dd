"""Adaptive sweeps: rounds of runs, each placed where the optimum is still uncertain, until
every point's optimum is known to the half-width asked.

A point is a combination of the spec's axes other than friction and seed (for Fig. 12, a
speed). Round 0 is the spec's grid. After each round, every point's optimum and its
bootstrap interval are taken from its *block*, the friction levels run with the most seeds
(:func:`frictionride.aggregate.full_block`; the whole grid after round 0), exactly as
``optimum.parquet`` takes them. Then each point that has not met the target gets one action:

1. **widen**: the interval, or the optimum, reaches the block's first or last level and the
   spec's friction range goes further. Two levels are added beyond that end, run with all
   of the block's seeds (levels run before with fewer seeds get the missing ones);
2. **refine**: the friction spacing about the interval is coarser than ``max_step_kn``. The
   midpoints of the block's levels there are added, run with all of the block's seeds;
3. **seeds**: the point has not met the target (below). New seeds, the next integers after
   the point's highest, are run at the block's levels within two spacings of the wider
   (:data:`WINDOW_CONFIDENCE`) interval, and at least two levels each side of the optimum:
   the same seeds at every level of the new block (common random numbers). Their number is
   what the half-width's ``1/sqrt(seeds)`` scaling asks for, at least 2 and at most as many
   as the block holds (the estimate is rough with few seeds, so a round at most doubles
   them).

The widening and the window use the wider interval, so that the block always holds the
bootstrap replicates' optima with room to spare, and the interval is not cut short by the
block's ends. The interval an adaptive sweep stops on and reports is the *sequential*
one: the bootstrap interval widened about the optimum by :data:`SEQUENTIAL_WIDENING`. A
point **meets** the target when it has at least :data:`MIN_SEEDS` seeds, its sequential
half-width is at most :data:`STOP_SHARE` of the target, and the first half of its seeds
gives one, scaled by 1/sqrt(2), within the target: these guard against the stops on lucky
narrow intervals that would make a sequentially stopped interval cover less than it says. A point whose optimum lies at the end of the spec's friction range, or whose
interval cannot be formed, stops there with its reason. The sweep stops when every point has
stopped, when the next round would pass ``budget_runs``, or after ``max_rounds`` rounds.

Every decision is a function of the runs of the rounds before, which are functions of
their inputs and seeds only: a killed sweep resumed takes the same rounds and reaches the
same answer, bit for bit. :func:`run_rounds` is the loop; the folder's sweep
(:func:`frictionride.sweep.run_sweep`) and the in-memory one give it their own way of
running a round's blocks.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from . import aggregate
from .errors import ParameterError
from .planning import MAX_RUNS, GroupTask, part_of, plan
from .spec import (
    FRICTION_KEY,
    SEED_KEY,
    Adaptive,
    Block,
    Round,
    SweepSpec,
    clean_number,
    column_name,
)

FRICTION = aggregate.FRICTION_AXIS
SEED = aggregate.SEED_AXIS
#: levels added beyond a block's end when the interval reaches it
WIDEN_LEVELS = 2
#: spacings of margin about the window interval that a new seed's levels keep
MARGIN_STEPS = 2.0
#: the confidence of the wider bootstrap interval that a block must hold, with its margin:
#: a block narrower than the replicates' spread would cut their tails off, and the interval
#: reported would be too narrow
WINDOW_CONFIDENCE = 0.99
#: the fewest seeds a round adds at a point
MIN_NEW_SEEDS = 2
#: the fewest seeds whose interval may stop a point. A sample whose optimum lies low by
#: chance sits where the curve is sharper, so its interval is narrow too: a sweep stopping
#: on the interval alone stops early on exactly the samples that are off. On the calibrated
#: synthetic curves (tests/synthetic_curves.py) the sweeps that stopped in their first
#: quarter of seeds covered the true optimum 50-60 % of the time at a 32-seed minimum (all
#: of them 80-84 %); with 64, 90 and 86 % (docs/guide/adaptive.md)
MIN_SEEDS = 64
#: the sequential interval: the bootstrap interval widened about the optimum by this factor.
#: Stopped where it is narrow enough, a bootstrap interval covers less than it says, whatever
#: the stopping rule (on the calibrated synthetic curves every rule tried covered 80-85 % for
#: a nominal 90 %, against 88-90 % at a fixed number of seeds): a sample whose optimum is off
#: is often one whose interval is narrow. Widened by 1.15, the intervals at the same stops
#: covered 89 and 87 % (80 and 120 km/h, 400 sweeps); docs/guide/adaptive.md has the study.
SEQUENTIAL_WIDENING = 1.15
#: a point stops when its half-width is at most this share of the target, and the first
#: half of its seeds, scaled by 1/sqrt(2), agrees: a stop taken at the first look that
#: dips under the target picks the looks whose interval is narrow by chance, and those
#: cover less (measured coverage in docs/guide/adaptive.md)
STOP_SHARE = 0.9


class AdaptiveError(ParameterError):
    """An adaptive sweep cannot go on as recorded."""


@dataclass(frozen=True)
class PointStatus:
    """Where one point stands after a round."""

    point: tuple[tuple[str, object], ...]
    optimum_kn: float
    ci_lo_kn: float  # the sequential interval: the bootstrap one widened by SEQUENTIAL_WIDENING
    ci_hi_kn: float
    bootstrap_lo_kn: float  # optimum.parquet's interval
    bootstrap_hi_kn: float
    window_lo_kn: float  # the WINDOW_CONFIDENCE interval
    window_hi_kn: float
    n_seeds: int
    n_levels: int
    runs: int
    spacing_kn: float  # of the block's levels about the optimum
    state: str  # "met", "at range edge", "too flat: ...", "no interval", or the next action

    @property
    def half_width_kn(self) -> float:
        return 0.5 * (self.ci_hi_kn - self.ci_lo_kn)

    def to_dict(self) -> dict:
        return {
            **{column_name(k): v for k, v in self.point},
            "static_friction_opt_kn": self.optimum_kn,
            "static_friction_opt_ci_lo_kn": self.ci_lo_kn,
            "static_friction_opt_ci_hi_kn": self.ci_hi_kn,
            "half_width_kn": self.half_width_kn,
            "bootstrap_ci_lo_kn": self.bootstrap_lo_kn,
            "bootstrap_ci_hi_kn": self.bootstrap_hi_kn,
            "window_lo_kn": self.window_lo_kn,
            "window_hi_kn": self.window_hi_kn,
            "n_seeds": self.n_seeds,
            "n_friction_levels": self.n_levels,
            "runs": self.runs,
            "friction_spacing_kn": self.spacing_kn,
            "state": self.state,
        }


@dataclass(frozen=True)
class Outcome:
    """An adaptive sweep's rounds, why it stopped, and each point's last status."""

    rounds: tuple[Round, ...]
    statuses: tuple[PointStatus, ...]
    reason: str
    runs: int

    def to_dict(self) -> dict:
        return {
            "rounds": len(self.rounds),
            "runs_total": self.runs,
            "stopped": self.reason,
            "points": [s.to_dict() for s in self.statuses],
        }


def point_keys(spec: SweepSpec) -> list[str]:
    """The axes a point is made of: all but friction and seed."""
    return [k for k in spec.axes if k not in (FRICTION_KEY, SEED_KEY)]


def points(spec: SweepSpec) -> list[tuple[tuple[str, object], ...]]:
    """Every point of the spec's grid, in grid order."""
    keys = point_keys(spec)
    out = [()]
    for k in keys:
        out = [p + ((k, v),) for p in out for v in spec.axes[k]]
    return out


def _runs_at(runs: pd.DataFrame, point) -> pd.DataFrame:
    mask = np.ones(len(runs), dtype=bool)
    for k, v in point:
        mask &= (runs[column_name(k)] == v).to_numpy()
    return runs[mask]


def _status(sub: pd.DataFrame, point, settings: Adaptive) -> tuple[PointStatus, pd.DataFrame]:
    block = aggregate.full_block(sub)
    row = aggregate.optimum(
        block, [FRICTION, SEED], settings.measure, confidence=settings.confidence
    ).iloc[0]
    wide = aggregate.optimum(
        block, [FRICTION, SEED], settings.measure, confidence=WINDOW_CONFIDENCE
    ).iloc[0]
    names = aggregate.optimum_columns(settings.measure)
    x = float(row[names["opt"]])
    lo, hi = float(row[names["ci_lo"]]), float(row[names["ci_hi"]])
    levels = np.sort(block[FRICTION].unique().astype(float))
    status = PointStatus(
        point,
        x,
        x - SEQUENTIAL_WIDENING * (x - lo),
        x + SEQUENTIAL_WIDENING * (hi - x),
        lo,
        hi,
        float(wide[names["ci_lo"]]),
        float(wide[names["ci_hi"]]),
        int(block[SEED].nunique()),
        len(levels),
        len(sub),
        _spacing(levels, x) if math.isfinite(x) else math.nan,
        "",
    )
    return status, block


def _half_sample_width(block: pd.DataFrame, seeds: list, settings: Adaptive) -> float:
    """The half-width the block's first half of seeds gives, scaled by sqrt(1/2) to all."""
    m = len(seeds) // 2
    part = block[block[SEED].isin(seeds[:m])]
    row = aggregate.optimum(
        part, [FRICTION, SEED], settings.measure, confidence=settings.confidence
    ).iloc[0]
    names = aggregate.optimum_columns(settings.measure)
    width = 0.5 * SEQUENTIAL_WIDENING * (row[names["ci_hi"]] - row[names["ci_lo"]])
    return float(width) * math.sqrt(m / len(seeds))


def _spacing(levels: np.ndarray, x: float) -> float:
    """The spacing of ``levels`` about ``x``: the larger gap beside the level nearest it."""
    i = int(np.argmin(np.abs(levels - x)))
    gaps = [levels[j + 1] - levels[j] for j in (i - 1, i) if 0 <= j < len(levels) - 1]
    return float(max(gaps))


def _decide(sub: pd.DataFrame, point, settings: Adaptive, lo_kn: float, hi_kn: float):
    """One point's status and the cells (friction, seed) of its next action, if any."""
    status, block = _status(sub, point, settings)
    levels = np.sort(block[FRICTION].unique().astype(float))
    seeds = sorted(int(s) for s in block[SEED].unique())
    x, lo, hi = status.optimum_kn, status.window_lo_kn, status.window_hi_kn

    def done(state):
        return replace(status, state=state), None, set()

    def act(action, cells):
        return replace(status, state=action), action, cells

    if not (math.isfinite(x) and math.isfinite(lo) and math.isfinite(hi)):
        return done("no interval")
    low_end = min(lo, x) <= levels[min(1, len(levels) - 1)]
    high_end = max(hi, x) >= levels[max(len(levels) - 2, 0)]
    s = status.spacing_kn
    present = set(zip(sub[FRICTION].astype(float), sub[SEED].astype(int)))
    added = []
    if low_end and levels[0] > lo_kn:
        added += _beyond(sub, levels, -1, lo_kn)
    if high_end and levels[-1] < hi_kn:
        added += _beyond(sub, levels, +1, hi_kn)
    cells = {(f, k) for f in added for k in seeds} - present
    if cells:
        return act("widen", cells)
    at_edge = (x <= levels[0] and levels[0] <= lo_kn) or (x >= levels[-1] and levels[-1] >= hi_kn)
    if at_edge:
        return done("at range edge")
    if s > settings.step_kn * (1.0 + 1e-9):
        mids = [
            clean_number(0.5 * (a + b))
            for a, b in zip(levels[:-1], levels[1:])
            if b - a > settings.step_kn * (1.0 + 1e-9)
        ]
        cells = {(f, k) for f in mids for k in seeds} - present
        if cells:
            return act("refine", cells)
    n = len(seeds)
    aim = STOP_SHARE * settings.target_ci_kn
    stop = (
        n >= MIN_SEEDS
        and status.half_width_kn <= aim
        and _half_sample_width(block, seeds, settings) <= settings.target_ci_kn
    )
    if stop:
        return done("met")
    wanted = max(math.ceil(n * (status.half_width_kn / aim) ** 2 - 1e-9), MIN_SEEDS)
    if n >= MIN_SEEDS and wanted > settings.max_seeds:
        # a flat curve: its optimum is noise on a plateau, which seeds do not resolve
        return done(f"too flat: about {wanted} seeds needed, max_seeds = {settings.max_seeds}")
    n_new = min(max(wanted - n, MIN_NEW_SEEDS), n)
    i = int(np.argmin(np.abs(levels - x)))
    near = set(levels[max(i - 2, 0) : i + 3].tolist())
    window = [f for f in levels if lo - MARGIN_STEPS * s <= f <= hi + MARGIN_STEPS * s or f in near]
    first = int(sub[SEED].max()) + 1
    return act("seeds", {(float(f), first + j) for f in window for j in range(n_new)})


def _beyond(sub: pd.DataFrame, levels: np.ndarray, side: int, limit: float) -> list[float]:
    """Up to :data:`WIDEN_LEVELS` levels beyond the block's end on ``side``: levels run
    before with fewer seeds first, then new ones at the end's spacing, none past ``limit``."""
    end = levels[0] if side < 0 else levels[-1]
    step = (levels[1] - levels[0]) if side < 0 else (levels[-1] - levels[-2])
    old = sorted(
        (float(f) for f in sub[FRICTION].unique() if (f - end) * side > 0),
        key=lambda f: abs(f - end),
    )
    out = []
    f = end
    for _ in range(WIDEN_LEVELS):
        if old:
            f = old.pop(0)
        elif (f - limit) * side < -1e-9:  # short of the range's end: a step, or to the end
            f = clean_number(f + side * step)
            f = limit if (f - limit) * side > 0 else f
        else:
            break
        out.append(f)
    return out


def _blocks(point, action: str, cells: set) -> list[Block]:
    """``cells`` as rectangular blocks: the seeds that share a set of friction levels."""
    by_seed: dict[int, list[float]] = {}
    for f, k in sorted(cells):
        by_seed.setdefault(k, []).append(f)
    by_levels: dict[tuple, list[int]] = {}
    for k, fs in sorted(by_seed.items()):
        by_levels.setdefault(tuple(fs), []).append(k)
    return [Block(point, fs, tuple(ks), action) for fs, ks in by_levels.items()]


def next_round(
    spec: SweepSpec, runs: pd.DataFrame, number: int
) -> tuple[Round | None, tuple[PointStatus, ...]]:
    """The round after the runs so far (None when every point has stopped), and every
    point's status."""
    settings = spec.adaptive
    friction = [float(f) for f in spec.axes[FRICTION_KEY]]
    lo_kn, hi_kn = min(friction), max(friction)
    statuses, blocks = [], []
    for point in points(spec):
        sub = _runs_at(runs, point)
        status, action, cells = _decide(sub, point, settings, lo_kn, hi_kn)
        statuses.append(status)
        if action is not None and cells:
            blocks += _blocks(point, action, cells)
    return (Round(number, tuple(blocks)) if blocks else None), tuple(statuses)


def run_rounds(
    spec: SweepSpec,
    evaluate: Callable[[Round | None], pd.DataFrame],
    say: Callable[[str], None] = lambda text: None,
) -> Outcome:
    """The adaptive loop. ``evaluate(None)`` runs the spec's grid, ``evaluate(round)`` a
    round's blocks; each returns every run so far (a runs table). The rounds the spec
    records (a resumed sweep's folder) are checked against those decided again from the
    runs: a folder whose record differs was made by other arithmetic or other rules, and is
    refused."""
    settings = spec.adaptive
    runs = evaluate(None)
    rounds: list[Round] = []
    while True:
        number = len(rounds) + 1
        new, statuses = next_round(spec, runs, number)
        total = len(runs)
        _say_statuses(say, number - 1, statuses)
        if new is None:
            return Outcome(tuple(rounds), statuses, "every point met the target or stopped", total)
        if number <= len(spec.rounds) and spec.rounds[number - 1] != new:
            raise AdaptiveError(
                "adaptive.round",
                number,
                "the folder records another round than its runs decide (made by another "
                "frictionride or other arithmetic); pass --overwrite to start it again",
            )
        reason = _stop_reason(settings, new, total)
        if reason:
            return Outcome(tuple(rounds), statuses, reason, total)
        say(f"round {number}: {new.n_runs} runs ({_actions(new)})")
        rounds.append(new)
        runs = evaluate(new)


def _stop_reason(settings: Adaptive, new: Round, total: int) -> str | None:
    """Why round ``new`` is not started, after ``total`` runs (None: it is)."""
    if new.number > settings.max_rounds:
        return f"max_rounds = {settings.max_rounds} reached"
    if settings.budget_runs is not None and total + new.n_runs > settings.budget_runs:
        return (
            f"budget: round {new.number} would take {new.n_runs} runs and "
            f"{settings.budget_runs - total} of budget_runs = {settings.budget_runs} remain"
        )
    return None


def summary(spec: SweepSpec, runs: pd.DataFrame) -> dict:
    """What an adaptive sweep folder holds, for its report: its rounds, each point's status
    now, the runs a uniform grid would take for the same half-width, and why it stopped
    (decided again from the runs, as the sweep decided)."""
    number = len(spec.rounds) + 1
    new, statuses = next_round(spec, runs, number)
    if new is None:
        reason = "every point met the target or stopped"
    else:
        reason = _stop_reason(spec.adaptive, new, len(runs)) or (
            f"not finished: round {number} is still to run (the sweep was interrupted; run "
            "it again to go on)"
        )
    rounds = [{"round": 0, "runs": spec.n_runs, "actions": "the spec's grid"}]
    rounds += [{"round": r.number, "runs": r.n_runs, "actions": _actions(r)} for r in spec.rounds]
    return {
        "settings": spec.adaptive.to_dict(),
        "min_seeds": MIN_SEEDS,
        "stop_share": STOP_SHARE,
        "sequential_widening": SEQUENTIAL_WIDENING,
        "rounds": rounds,
        "runs_total": int(len(runs)),
        "stopped": reason,
        "points": [
            {
                "point": {column_name(k): v for k, v in s.point},
                **s.to_dict(),
                "uniform_grid_runs": uniform_runs(spec, s),
            }
            for s in statuses
        ],
    }


def _actions(r: Round) -> str:
    counts: dict[str, int] = {}
    for b in r.blocks:
        counts[b.action] = counts.get(b.action, 0) + b.n_runs
    return ", ".join(f"{a} {n}" for a, n in sorted(counts.items()))


def _say_statuses(say, number: int, statuses: Sequence[PointStatus]) -> None:
    for s in statuses:
        where = ", ".join(f"{column_name(k)} {v}" for k, v in s.point) or "the grid"
        say(
            f"after round {number}, {where}: optimum {s.optimum_kn:.3f} kN, half-width "
            f"{s.half_width_kn:.3f} kN, {s.n_seeds} seeds on {s.n_levels} levels: {s.state}"
        )


def block_spec(spec: SweepSpec, block: Block) -> SweepSpec:
    """An ordinary spec of one block's runs: the point's axes as one-value axes (so the
    runs table has the spec's columns), its friction levels and its seeds."""
    point = dict(block.point)
    axes = {}
    for k in spec.axes:
        if k == FRICTION_KEY:
            axes[k] = list(block.friction_kn)
        elif k == SEED_KEY:
            axes[k] = list(block.seeds)
        else:
            axes[k] = [point[k]]
    return SweepSpec(spec.name, spec.preset, spec.fixed, axes)


def uniform_runs(spec: SweepSpec, status: PointStatus) -> int:
    """The runs a uniform grid would take for ``status``'s point at its half-width: its
    seeds at every level of the spec's friction range at the spacing its block has about
    the optimum."""
    friction = [float(f) for f in spec.axes[FRICTION_KEY]]
    if not math.isfinite(status.spacing_kn):
        return len(friction) * status.n_seeds
    levels = int(math.floor((max(friction) - min(friction)) / status.spacing_kn + 1e-9)) + 1
    return levels * status.n_seeds


def round_tasks(spec: SweepSpec, new_round: Round, max_runs: int = MAX_RUNS) -> list[GroupTask]:
    """The groups of a round's blocks, each a part of its group (:func:`part_of`)."""
    return [part_of(t) for b in new_round.blocks for t in plan(block_spec(spec, b), max_runs)]
