"""A sweep's plan: its spec resolved into groups of runs, and every refusal made before
anything is written or computed.

Runs that share every ``run.*``, ``track.*`` and ``irregularity.*`` value form a *group*: g
and r are computed once per group, and the group's vehicles (friction above all) run as
lanes of the kernel. :func:`plan` turns a :class:`~frictionride.spec.SweepSpec` into its
:class:`GroupTask` list, refusing a grid too large (:func:`check_size`), a point that does not
resolve, and lanes that cannot share a kernel call; :func:`preflight` builds and checks every
group's numerics (Green's function, fit, profile) before the first run.
"""

from __future__ import annotations

import hashlib
import itertools
from dataclasses import dataclass, replace
from typing import Any, Mapping

from . import storage
from .errors import ParameterError, shown
from .parameters import GEOMETRY_KEYS, LaneError, Parameters, auto_dt_s, check_lanes, resolve
from .simulation import (
    convolution_for,
    coupling_for,
    green_for,
    profile_for,
    time_grid,
)
from .spec import (
    PRESET_AXIS,
    SpecError,
    SweepSpec,
    check_kinds,
    column_name,
    is_lane_axis,
    is_vehicle_key,
)
from .vehicle import wheel_positions_m

#: the largest grid a sweep takes unless told otherwise (``max_runs``, ``--max-runs``)
MAX_RUNS = 1_000_000
#: what one run costs, for the refusal of a grid above the limit: ns per step and run on
#: one core (the benchmark harness measures 16-24 on the machine this was written on) and
#: bytes of its row in a runs file
_NS_PER_STEP = 20.0
_BYTES_PER_ROW = 1500


def _digest(obj: Any) -> str:
    return hashlib.sha256(storage.to_json(obj).encode()).hexdigest()[:16]


def point_preset(preset: str, point: Mapping[str, Any]) -> str:
    """The preset of a grid point: its value of the preset axis, else the spec's ``preset``."""
    return point.get(PRESET_AXIS, preset)


def resolve_point(preset: str, point: Mapping[str, Any]) -> Parameters:
    """A grid point's parameters: ``point`` (the spec's fixed values and the point's axis
    values) applied to the point's own preset (:func:`point_preset`). Every sweep resolves
    its points here."""
    overrides = {k: v for k, v in point.items() if k != PRESET_AXIS}
    return resolve(point_preset(preset, point), overrides)


def run_id(params: Parameters) -> str:
    """A stable id of a run: the hash of its resolved parameters."""
    return _digest(params.to_dict())


def group_id(params: Parameters) -> str:
    """The hash of everything the Green's function and the profile depend on."""
    return _digest({k: v for k, v in params.items() if not is_vehicle_key(k)})


@dataclass(frozen=True)
class GroupTask:
    """One group of a sweep: the runs that share a Green's function and a profile.

    ``overrides`` are the group's own (the spec's fixed values and the group's values of the
    non-vehicle axes); ``lanes`` the vehicle-axis values of each run, the same tuple for every
    group of a spec (so a plan's memory grows with its groups, not with its runs).
    """

    group_id: str
    preset: str  # the spec's; a run of a preset axis has its own in its lane
    overrides: Mapping[str, Any]
    lanes: tuple[Mapping[str, Any], ...]
    axis_keys: tuple[str, ...]  # the spec's axes, in order
    # the id of what its runs share (:func:`group_id`), where the task's own id differs: an
    # adaptive round's groups take some friction levels of a group whose others ran before
    numerics_id: str | None = None

    @property
    def shared_id(self) -> str:
        """:func:`group_id` of every run of the task."""
        return self.numerics_id or self.group_id

    @property
    def n_runs(self) -> int:
        return len(self.lanes)

    def point(self, lane: int) -> dict:
        """The overrides of run ``lane``."""
        return {**self.overrides, **self.lanes[lane]}

    def lane_preset(self, lane: int) -> str:
        """The preset of run ``lane``."""
        return point_preset(self.preset, self.point(lane))

    def axis_values(self, lane: int) -> dict:
        """The axis columns of run ``lane`` and their values."""
        point = self.point(lane)
        return {column_name(k): point[k] for k in self.axis_keys}

    def lane_parameters(self) -> list[Parameters]:
        """Every run's resolved parameters."""
        return [resolve_point(self.preset, self.point(i)) for i in range(len(self.lanes))]

    def subset(self, lanes: slice) -> "GroupTask":
        return replace(self, lanes=self.lanes[lanes])


def part_of(task: GroupTask) -> GroupTask:
    """``task`` as a part of its group: its id made of the group's and of its lanes, so
    that the parts of one group (an adaptive sweep's rounds) are files of their own."""
    return replace(
        task, group_id=_digest([task.group_id, list(task.lanes)]), numerics_id=task.group_id
    )


def check_size(spec: SweepSpec, max_runs: int = MAX_RUNS) -> None:
    """Refuse a grid of more than ``max_runs`` runs, from its axes' lengths alone, with what
    it would take."""
    if isinstance(max_runs, bool) or not isinstance(max_runs, int) or max_runs < 1:
        raise SpecError("--max-runs", max_runs, "must be an integer >= 1")
    n = spec.n_runs
    if n <= max_runs:
        return
    shape = " x ".join(f"{len(v)} ({k})" for k, v in spec.axes.items())
    disk_gb = n * _BYTES_PER_ROW / 1e9
    try:  # the time from the first point's steps, where that point is valid
        first = resolve_point(spec.preset, next(iter(spec.points())))
        steps = first.total_length_m / (first.speed_ms * first.dt_s)
        cost = (
            f" and take about {n * steps * _NS_PER_STEP * 1e-9 / 3600:.3g} CPU-hours (at "
            f"{steps:.3g} steps a run, its first point, and about {_NS_PER_STEP:g} ns per "
            "step)"
        )
    except (ParameterError, ZeroDivisionError):
        cost = ""
    raise SpecError(
        "axes",
        f"{n:.4g} runs",
        f"the grid {shape} has more runs than --max-runs = {max_runs}; it would "
        f"write about {disk_gb:.3g} GB of runs tables{cost}; shrink an axis, or "
        f"pass --max-runs {n} to run it",
    )


def plan(spec: SweepSpec, max_runs: int = MAX_RUNS) -> list[GroupTask]:
    """Validate every grid point and gather the points into groups (in grid order).

    Every point is validated without resolving each one: a point is (group values, vehicle
    values), and the rules split the same way (:func:`frictionride.parameters.check_lanes`):
    each group's values are resolved once with the first vehicle's, each vehicle's once with
    the first group's, and the one rule that couples them, the time step's stability limit,
    is checked between every group's time step and every vehicle's limit."""
    check_size(spec, max_runs)
    group_keys = [k for k in spec.axes if not is_lane_axis(k)]
    lane_keys = [k for k in spec.axes if is_lane_axis(k)]
    lanes = tuple(
        dict(zip(lane_keys, combo))
        for combo in itertools.product(*(spec.axes[k] for k in lane_keys))
    )
    combos = [
        dict(zip(group_keys, combo))
        for combo in itertools.product(*(spec.axes[k] for k in group_keys))
    ]

    def resolved(point: dict) -> Parameters:
        try:
            return resolve_point(spec.preset, point)
        except ParameterError as exc:
            axes = {k: point[k] for k in spec.axes}
            raise SpecError(exc.key, exc.value, f"{exc.allowed} (at grid point {axes})") from None

    first_group = {**spec.fixed, **combos[0]}
    lane_params = [resolved({**first_group, **lane}) for lane in lanes]
    if PRESET_AXIS in spec.axes:
        _check_presets_share_groups(spec, lanes, lane_params)
    ids: dict[str, dict] = {}
    for lane, params in zip(lanes, lane_params):
        rid = run_id(params)
        if rid in ids:
            raise SpecError(
                "axes", lane, f"gives the same runs as {ids[rid]}; axis values must differ"
            )
        ids[rid] = lane
    groups: dict[str, GroupTask] = {}
    group_params = []
    for combo in combos:
        overrides = {**spec.fixed, **combo}
        params = resolved({**overrides, **lanes[0]})
        group_params.append(params)
        gid = group_id(params)
        if gid in groups:  # two axis values that resolve alike (say 80 and 80.0)
            raise SpecError(
                "axes",
                combo,
                f"gives the same runs as {dict(groups[gid].overrides)}; axis values must differ",
            )
        groups[gid] = GroupTask(gid, spec.preset, overrides, lanes, tuple(spec.axes))
    _check_auto_steps(combos, lanes, group_params, lane_params)
    try:
        check_lanes(group_params, lane_params)
    except LaneError as exc:
        resolved({**spec.fixed, **combos[exc.group], **lanes[exc.lane]})
        raise  # resolve must refuse what check_lanes refused
    check_kinds(spec)
    return list(groups.values())


def _check_auto_steps(combos, lanes, group_params, lane_params) -> None:
    """:func:`refuse_split_auto_step` for every group under ``run.dt_s = auto``, from the
    groups' and the vehicles' resolved values joined (the automatic step reads both), so
    that a group the first one does not stand for is refused before anything runs."""
    if len(lanes) < 2 or not any(g["run.dt_s"] == "auto" for g in group_params):
        return
    lane_values = [p.to_dict() for p in lane_params]
    for combo, g in zip(combos, group_params):
        if g["run.dt_s"] == "auto":
            own = {k: v for k, v in g.items() if not is_vehicle_key(k)}
            refuse_split_auto_step(
                lanes, [auto_dt_s({**v, **own}) for v in lane_values], f" at grid point {combo}"
            )


def refuse_split_auto_step(lanes, steps, where: str = "") -> None:
    """Refuse the vehicles ``lanes`` of one group whose automatic steps ``steps`` differ
    (a vehicle axis changing the wheel mass, the contact stiffness, a Stribeck limit): a
    group's runs share one step."""
    for lane, step in zip(lanes, steps):
        if step != steps[0]:
            raise SpecError(
                "run.dt_s",
                "auto",
                f"chooses {steps[0]:g} s for the vehicle {lanes[0]} and {step:g} s "
                f"for {lane}{where}, but a group's runs share one time step: give "
                "run.dt_s a number in [set], or sweep these vehicles in separate "
                "specs",
            )


def _check_presets_share_groups(spec: SweepSpec, lanes, lane_params) -> None:
    """Refuse a preset axis whose presets differ in a key that is not a vehicle key (after
    the spec's fixed values and the group axes): its runs could not share a group."""
    first: dict[str, Parameters] = {}
    for lane, params in zip(lanes, lane_params):
        first.setdefault(lane[PRESET_AXIS], params)
    (name_a, a), *others = first.items()
    for name_b, b in others:
        if group_id(a) == group_id(b):
            continue
        key = next(
            k for k in a if not is_vehicle_key(k) and storage.to_json(a[k]) != storage.to_json(b[k])
        )
        raise SpecError(
            f"axes.{PRESET_AXIS}",
            spec.axes[PRESET_AXIS],
            "presets on one axis must agree on every key that is not a vehicle key "
            "(after [set] and the other axes), because the preset axis is a lane "
            f"axis (the runs of a group share one track and profile); {key} is "
            f"{shown(a[key])} in {name_a!r} and {shown(b[key])} in {name_b!r}: set "
            "it in [set], or sweep the presets in separate specs",
        )


def _numerics_key(params: Parameters) -> tuple:
    """What a group's Green's function and convolution depend on."""
    return tuple(
        (k, v)
        for k, v in params.items()
        if k.startswith("track.")
        or k
        in (
            "run.speed_kmh",
            "run.dt_s",
            "run.convolution",
            "run.convolution_tolerance",
            "run.coupling_tolerance",
            *GEOMETRY_KEYS,
            "run.convolution_quadrature",
            "run.distance_m",
            "run.lead_in_m",
        )
    )


def preflight(tasks: list[GroupTask], progress: bool = False) -> None:
    """Everything a worker could refuse, before any work is written: every distinct Green's
    function and convolution is built (and so cached on disk for the workers; a recursive
    tail that misses its tolerance is refused here) and every distinct profile is made or
    read (a measured profile that cannot be used is refused here)."""
    from tqdm import tqdm

    numerics: dict[tuple, Parameters] = {}
    profiles: dict[tuple, Parameters] = {}
    for task in tasks:
        p0 = resolve_point(task.preset, task.point(0))
        numerics.setdefault(_numerics_key(p0), p0)
        profiles.setdefault(
            tuple(
                (k, v)
                for k, v in p0.items()
                if k.startswith("irregularity.") or k.startswith("run.") or k in GEOMETRY_KEYS
            ),
            p0,
        )
    bar = tqdm(
        total=len(numerics) + len(profiles),
        disable=not progress,
        unit="item",
        desc="Green's functions, fits and profiles",
        dynamic_ncols=True,
        leave=False,
    )
    try:
        for p in numerics.values():
            grid = time_grid(p)
            green = green_for(p)
            conv = convolution_for(p, green, grid.n_steps)
            if p["vehicle.layout"] != "eighth":  # and the wheels' coupling
                coupling_for(p, grid.n_steps, wheel_positions_m(p), green, conv)
            bar.update()
        for p in profiles.values():
            profile_for(p)
            bar.update()
    finally:
        bar.close()
