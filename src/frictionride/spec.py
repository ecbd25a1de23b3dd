"""Sweep specifications (TOML): a preset, fixed overrides and the axes of a grid.

```toml
name = "fig12"
preset = "paper"

[set]                               # fixed overrides: any parameter key
"irregularity.rms_mm" = 2.19

[axes]                              # the grid: every combination is one run
"run.speed_kmh" = [80, 120]
static_friction_kn = { start = 0.25, stop = 10.0, step = 0.25 }
"irregularity.seed" = { start = 0, count = 8 }
```

An axis is a list, ``{start, stop, step}`` (stop included when it falls on the grid),
``{start, stop, num}``, or for seeds ``{start, count}``. Every point of the grid is validated
before anything runs.

``preset`` may be an axis too, a list of preset names (the top-level ``preset`` may then be
left out, and must be one of them where given)::

    [axes]
    preset = ["y25-laden", "y25-empty"]
    static_friction_kn = { start = 0.5, stop = 6.0, step = 0.5 }

It is a lane axis, like the vehicle keys: the presets must agree on every other key (after
``[set]`` and the other axes), which :func:`frictionride.sweep.plan` checks.

An ``[adaptive]`` table makes the sweep adaptive (:mod:`frictionride.adaptive`): the axes are
its first round, and rounds are added until every point's optimum is known to
``target_ci_kn``::

    [adaptive]
    target_ci_kn = 0.1        # half-width of the optimum's interval, kN (required)
    measure = "a_eff_ms2"     # a_eff_ms2, a_wb_rms_ms2 or sperling_wz
    confidence = 0.9          # of the bootstrap interval
    budget_runs = 2000        # runs in all, never passed (optional)
    max_step_kn = 0.25        # friction spacing near the optimum (default 2.5 x target)
    max_rounds = 30
    max_seeds = 1024          # a point that would need more is too flat to resolve

A sweep folder's ``spec.toml`` records each round it added, as ``[[adaptive.round]]`` tables.
"""

from __future__ import annotations

import itertools
import json
import math
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Iterator, Mapping

from . import parameters as _parameters
from .errors import ParameterError
from .parameters import DERIVED_KEYS, KEYS, suggest_key

_TOP_LEVEL = ("name", "preset", "set", "axes", "adaptive")
FRICTION_KEY = "static_friction_kn"
SEED_KEY = "irregularity.seed"
#: the ride measures whose optimum a sweep finds (frictionride.aggregate.OPTIMUM_METRICS)
OPTIMUM_MEASURES = ("a_eff_ms2", "a_wb_rms_ms2", "sperling_wz")
#: the axis over parameter presets (its column in the runs table has the same name)
PRESET_AXIS = "preset"


class SpecError(ParameterError):
    """A sweep specification cannot be run."""


def column_name(key: str) -> str:
    """The table column of a parameter key: its last part (``run.speed_kmh`` -> ``speed_kmh``),
    prefixed by ``contact_`` for a contact key (``contact.law`` -> ``contact_law``)."""
    last = key.rsplit(".", 1)[-1]
    return f"contact_{last}" if key.startswith("contact.") else last


def is_vehicle_key(key: str) -> bool:
    """Keys that change neither the Green's functions nor the profile: lanes of one group
    (a vehicle's geometry, where its wheels sit, changes both)."""
    if key in _parameters.GEOMETRY_KEYS:
        return False
    return key.startswith(("vehicle.", "contact.")) or key == "static_friction_kn"


def is_lane_axis(key: str) -> bool:
    """Axes whose values become lanes of one group: the vehicle keys and the preset axis."""
    return key == PRESET_AXIS or is_vehicle_key(key)


def _presets() -> Mapping[str, Mapping[str, Any]]:
    # looked up when called, so that a preset registered after import is known
    return _parameters.PRESETS


def _preset_axis(raw: Any) -> list[str]:
    """The values of ``axes.preset``: distinct names of :data:`frictionride.parameters.PRESETS`."""
    key = f"axes.{PRESET_AXIS}"
    if not isinstance(raw, list):
        raise SpecError(key, raw, "must be a list of preset names")
    presets = _presets()
    for value in raw:
        if not isinstance(value, str) or value not in presets:
            raise SpecError(key, value, f"must be one of {', '.join(presets)}")
    return _axis_values(PRESET_AXIS, raw)


def clean_number(x: float) -> float:
    # grid arithmetic leaves 0.30000000000000004; 12 significant digits is far below any
    # parameter's meaning and keeps the axis values as a user would type them
    return float(f"{x:.12g}")


def _number(key, field, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpecError(f"axes.{key}.{field}", value, "must be a finite number")
    return value


#: the most values one axis may have, whatever its form (checked before they are made)
MAX_AXIS_VALUES = 1_000_000


def _capped(key: str, raw: Any, n: int) -> int:
    if n > MAX_AXIS_VALUES:
        raise SpecError(
            f"axes.{key}",
            raw,
            f"has {n:.4g} values; an axis may have at most "
            f"{MAX_AXIS_VALUES:.0e} (and the grid at most --max-runs runs)",
        )
    return n


def _axis_values(key: str, raw: Any) -> list:
    if isinstance(raw, list):
        _capped(key, f"a list of {len(raw)} values", len(raw))
        values = list(raw)
    elif isinstance(raw, dict):
        fields = set(raw)
        if fields == {"start", "count"}:
            start = raw["start"]
            count = raw["count"]
            if isinstance(start, bool) or not isinstance(start, int):
                raise SpecError(f"axes.{key}.start", start, "must be an integer with count")
            if isinstance(count, bool) or not isinstance(count, int) or count < 1:
                raise SpecError(f"axes.{key}.count", count, "must be an integer >= 1")
            _capped(key, raw, count)
            values = [start + i for i in range(count)]
        elif fields == {"start", "stop", "step"}:
            start = _number(key, "start", raw["start"])
            stop = _number(key, "stop", raw["stop"])
            step = _number(key, "step", raw["step"])
            if step <= 0 or stop < start:
                raise SpecError(f"axes.{key}", raw, "needs step > 0 and stop >= start")
            n = _capped(key, raw, int(math.floor((stop - start) / step * (1 + 1e-12) + 1e-9)) + 1)
            values = [clean_number(start + i * step) for i in range(n)]
            if all(isinstance(v, int) for v in (raw["start"], raw["step"])):
                values = [int(v) for v in values]
        elif fields == {"start", "stop", "num"}:
            start = _number(key, "start", raw["start"])
            stop = _number(key, "stop", raw["stop"])
            num = raw["num"]
            if isinstance(num, bool) or not isinstance(num, int) or num < 1:
                raise SpecError(f"axes.{key}.num", num, "must be an integer >= 1")
            _capped(key, raw, num)
            if num == 1:
                values = [clean_number(start)]
            else:
                values = [clean_number(start + (stop - start) * i / (num - 1)) for i in range(num)]
        else:
            raise SpecError(
                f"axes.{key}",
                raw,
                "must be a list, {start, stop, step}, {start, stop, num} or {start, count}",
            )
    else:
        raise SpecError(f"axes.{key}", raw, "must be a list or a table")
    if not values:
        raise SpecError(f"axes.{key}", raw, "is empty; an axis needs at least one value")
    # -0.0 is 0.0 (so that [0.0, -0.0] is one value twice, and no -0.0 reaches a table)
    values = [v + 0.0 if isinstance(v, float) else v for v in values]
    seen = set()
    for v in values:
        marker = json.dumps(v, sort_keys=True)
        if marker in seen:
            raise SpecError(f"axes.{key}", v, "appears twice; axis values must be distinct")
        seen.add(marker)
    return values


def _kind(value) -> str | None:
    """What a runs table's column holds for an axis value (the value as written): None for
    None (from Python: a null in any column), else word, boolean or number ("none" is a
    word there)."""
    if value is None:
        return None
    if isinstance(value, str):
        return "word"
    if isinstance(value, bool):
        return "boolean"
    return "number"


def check_kinds(spec: "SweepSpec") -> None:
    """Refuse an axis whose values are of more than one kind (:func:`_kind`): each group
    writes its own file, and files whose column types differ cannot be read back as one
    table, so such a sweep would leave an unreadable folder. Checked by
    :func:`frictionride.sweep.plan` once every point has passed the keys' own rules, whose
    errors say more about a bad value."""
    for key, values in spec.axes.items():
        kinds = {_kind(v) for v in values} - {None}
        if len(kinds) > 1:
            raise SpecError(
                f"axes.{key}",
                values,
                f"mixes {' and '.join(sorted(kinds))} values; a runs table's "
                "column holds one type: give one kind (numbers only, say, for "
                "run.lead_in_m instead of auto) or sweep the other in a spec of "
                "its own",
            )


def null_column_types(spec: "SweepSpec") -> dict[str, str]:
    """The column type of every axis that holds None beside other values (``float64``,
    ``int64``, ``string`` or ``bool``): a group whose value is None has an all-null column,
    which its file must store with the type the other groups' files give it, or the folder
    would not read back as one dataset when that file comes first."""
    out = {}
    for key, values in spec.axes.items():
        given = [v for v in values if v is not None]
        if len(given) == len(values) or not given:
            continue
        kind = _kind(given[0])
        out[column_name(key)] = {"word": "string", "boolean": "bool"}.get(
            kind, "int64" if all(isinstance(v, int) for v in given) else "float64"
        )
    return out


def _check_key(where: str, key: str, value) -> None:
    if key not in KEYS and key not in DERIVED_KEYS:
        raise SpecError(f"{where}.{key}", value, suggest_key(key))


@dataclass(frozen=True)
class Adaptive:
    """An adaptive sweep's settings (the spec's ``[adaptive]`` table)."""

    target_ci_kn: float
    measure: str = "a_eff_ms2"
    confidence: float = 0.90
    budget_runs: int | None = None
    max_step_kn: float | None = None
    max_rounds: int = 30
    max_seeds: int = 1024

    @property
    def step_kn(self) -> float:
        """The friction spacing the curve is resolved to near the optimum."""
        return self.max_step_kn if self.max_step_kn is not None else 2.5 * self.target_ci_kn

    def to_dict(self) -> dict:
        out = {
            "target_ci_kn": self.target_ci_kn,
            "measure": self.measure,
            "confidence": self.confidence,
            "max_rounds": self.max_rounds,
            "max_seeds": self.max_seeds,
        }
        if self.budget_runs is not None:
            out["budget_runs"] = self.budget_runs
        if self.max_step_kn is not None:
            out["max_step_kn"] = self.max_step_kn
        return out


@dataclass(frozen=True)
class Block:
    """Runs of one round at one point: every friction level with every seed."""

    point: tuple[tuple[str, Any], ...]  # (axis key, value) of the axes but friction and seed
    friction_kn: tuple[float, ...]
    seeds: tuple[int, ...]
    action: str  # why: "seeds", "refine" or "widen"

    @property
    def n_runs(self) -> int:
        return len(self.friction_kn) * len(self.seeds)

    def to_dict(self) -> dict:
        return {
            "point": dict(self.point),
            FRICTION_KEY: list(self.friction_kn),
            "seeds": list(self.seeds),
            "action": self.action,
        }


@dataclass(frozen=True)
class Round:
    """One round an adaptive sweep added (round 0, the axes' grid, is not recorded)."""

    number: int
    blocks: tuple[Block, ...]

    @property
    def n_runs(self) -> int:
        return sum(b.n_runs for b in self.blocks)


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: ``fixed`` overrides and ordered ``axes`` (key -> values); an
    adaptive one has its settings and the rounds it added so far."""

    name: str
    preset: str
    fixed: Mapping[str, Any]
    axes: Mapping[str, list]
    adaptive: Adaptive | None = None
    rounds: tuple[Round, ...] = ()

    @property
    def axis_columns(self) -> list[str]:
        return [column_name(k) for k in self.axes]

    @property
    def n_runs(self) -> int:
        return math.prod(len(v) for v in self.axes.values())

    def points(self) -> Iterator[dict]:
        """Every grid point's overrides (fixed ones included), in grid order; with a preset
        axis, the point's preset under ``"preset"`` (:func:`frictionride.sweep.resolve_point`
        resolves a point)."""
        keys = list(self.axes)
        for combo in itertools.product(*(self.axes[k] for k in keys)):
            yield {**self.fixed, **dict(zip(keys, combo))}

    def to_dict(self) -> dict:
        out = {
            "name": self.name,
            "preset": self.preset,
            "set": dict(self.fixed),
            "axes": {k: list(v) for k, v in self.axes.items()},
        }
        if self.adaptive is not None:
            out["adaptive"] = self.adaptive.to_dict()
            if self.rounds:
                out["adaptive"]["round"] = [
                    {"number": r.number, "blocks": [b.to_dict() for b in r.blocks]}
                    for r in self.rounds
                ]
        return out

    def to_toml(self) -> str:
        """The resolved spec (every axis as its explicit list of values)."""

        def fmt(v):
            return json.dumps(
                v
            )  # TOML basic strings, numbers and booleans read as JSON writes them

        lines = [f"name = {fmt(self.name)}", f"preset = {fmt(self.preset)}", "", "[set]"]
        lines += [f"{fmt(k)} = {fmt(v)}" for k, v in self.fixed.items()]
        lines += ["", "[axes]"]
        lines += [f"{fmt(k)} = [{', '.join(fmt(x) for x in v)}]" for k, v in self.axes.items()]
        if self.adaptive is not None:
            lines += ["", "[adaptive]"]
            lines += [f"{k} = {fmt(v)}" for k, v in self.adaptive.to_dict().items()]
        for r in self.rounds:
            lines += ["", "[[adaptive.round]]", f"number = {r.number}", "blocks = ["]
            lines += [f"  {_inline(b.to_dict())}," for b in r.blocks]
            lines += ["]"]
        return "\n".join(lines) + "\n"

    def without_rounds(self) -> "SweepSpec":
        return replace(self, rounds=())


def parse(doc: Mapping[str, Any], *, source: str = "spec") -> SweepSpec:
    """Validate a spec document (the parsed TOML) into a :class:`SweepSpec`."""
    for key in doc:
        if key not in _TOP_LEVEL:
            raise SpecError(
                key,
                doc[key],
                f"unknown top-level key in {source}; allowed: " + ", ".join(_TOP_LEVEL),
            )
    name = doc.get("name", Path(source).stem)
    if not isinstance(name, str) or not name.strip():
        raise SpecError("name", name, "must be a non-empty string")
    presets = _presets()
    preset = doc.get("preset", "paper")
    if preset not in presets:
        raise SpecError("preset", preset, f"must be one of {', '.join(presets)}")
    fixed = doc.get("set", {})
    axes_raw = doc.get("axes", {})
    if not isinstance(fixed, dict):
        raise SpecError("set", fixed, "must be a table of KEY = VALUE")
    if not isinstance(axes_raw, dict) or not axes_raw:
        raise SpecError("axes", axes_raw, "must be a table with at least one axis")
    for key, value in fixed.items():
        _check_key("set", key, value)
    axes = {}
    for key, raw in axes_raw.items():
        if key == PRESET_AXIS:
            axes[key] = _preset_axis(raw)
            continue
        _check_key("axes", key, raw)
        if key in fixed:
            raise SpecError(f"axes.{key}", raw, "is also fixed in [set]; a key is fixed or swept")
        axes[key] = _axis_values(key, raw)
    if PRESET_AXIS in axes:
        if "preset" not in doc:
            preset = axes[PRESET_AXIS][0]
        elif preset not in axes[PRESET_AXIS]:
            raise SpecError(
                "preset",
                preset,
                f"is not on axes.{PRESET_AXIS} "
                f"({', '.join(axes[PRESET_AXIS])}): each run takes its preset from "
                "the axis; leave the top-level preset out or put it on the axis",
            )
    if "static_friction_kn" in axes or "static_friction_kn" in fixed:
        if "vehicle.normal_force_n" in axes or "vehicle.normal_force_n" in fixed:
            raise SpecError(
                "static_friction_kn",
                "",
                "cannot be given together with vehicle.normal_force_n (it sets the normal force)",
            )
    adaptive, rounds = None, ()
    if "adaptive" in doc:
        adaptive, rounds = _adaptive(doc["adaptive"], axes)
    return SweepSpec(name.strip(), preset, dict(fixed), axes, adaptive, rounds)


def _inline(value) -> str:
    """``value`` as TOML: a dict as an inline table, a list as an array."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_inline(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_inline(v) for v in value) + "]"
    return json.dumps(value)


_ADAPTIVE_KEYS = (
    "target_ci_kn",
    "measure",
    "confidence",
    "budget_runs",
    "max_step_kn",
    "max_rounds",
    "max_seeds",
    "round",
)


def _positive(key: str, value, integer: bool = False):
    kinds = (int,) if integer else (int, float)
    if (
        isinstance(value, bool)
        or not isinstance(value, kinds)
        or not math.isfinite(value)
        or value <= 0
    ):
        raise SpecError(key, value, "must be an integer >= 1" if integer else "must be > 0")
    return value


def _adaptive(raw, axes: Mapping[str, list]) -> tuple[Adaptive, tuple[Round, ...]]:
    """The ``[adaptive]`` table's settings and recorded rounds, with what they need of the
    axes: a friction axis of three levels or more, two seeds or more, and no other lane
    axis (the preset or a vehicle key: sweep those as separate adaptive sweeps)."""
    if not isinstance(raw, dict):
        raise SpecError("adaptive", raw, "must be a table of settings")
    for key in raw:
        if key not in _ADAPTIVE_KEYS:
            raise SpecError(f"adaptive.{key}", raw[key], "allowed: " + ", ".join(_ADAPTIVE_KEYS))
    if "target_ci_kn" not in raw:
        raise SpecError("adaptive.target_ci_kn", "", "is needed: the half-width asked, in kN")
    target = float(_positive("adaptive.target_ci_kn", raw["target_ci_kn"]))
    measure = raw.get("measure", "a_eff_ms2")
    if measure not in OPTIMUM_MEASURES:
        raise SpecError(
            "adaptive.measure", measure, f"must be one of {', '.join(OPTIMUM_MEASURES)}"
        )
    confidence = raw.get("confidence", 0.90)
    if (
        isinstance(confidence, bool)
        or not isinstance(confidence, (int, float))
        or not 0.5 <= confidence < 1.0
    ):
        raise SpecError("adaptive.confidence", confidence, "must be a number in [0.5, 1)")
    budget = raw.get("budget_runs")
    if budget is not None:
        _positive("adaptive.budget_runs", budget, integer=True)
    step = raw.get("max_step_kn")
    if step is not None:
        step = float(_positive("adaptive.max_step_kn", step))
    max_rounds = _positive("adaptive.max_rounds", raw.get("max_rounds", 30), integer=True)
    max_seeds = _positive("adaptive.max_seeds", raw.get("max_seeds", 1024), integer=True)
    friction = axes.get(FRICTION_KEY)
    if friction is None or len(friction) < 3:
        raise SpecError(
            f"axes.{FRICTION_KEY}",
            friction,
            "an adaptive sweep needs a friction axis of at least 3 levels (its range is the "
            "search range)",
        )
    seeds = axes.get(SEED_KEY)
    if seeds is None or len(seeds) < 2:
        raise SpecError(
            f"axes.{SEED_KEY}", seeds, "an adaptive sweep needs at least 2 seeds to start from"
        )
    for key in axes:
        if key != FRICTION_KEY and is_lane_axis(key):
            raise SpecError(
                f"axes.{key}",
                axes[key],
                "an adaptive sweep takes one vehicle: static friction is its only lane axis "
                "(sweep each vehicle in its own adaptive sweep)",
            )
    settings = Adaptive(target, measure, float(confidence), budget, step, max_rounds, max_seeds)
    rounds = tuple(_round(i, r, axes) for i, r in enumerate(raw.get("round", []), start=1))
    return settings, rounds


def _round(number: int, raw, axes) -> Round:
    where = f"adaptive.round[{number}]"
    if not isinstance(raw, dict) or raw.get("number") != number or "blocks" not in raw:
        raise SpecError(where, raw, f"must be a table with number = {number} and blocks")
    point_keys = [k for k in axes if k not in (FRICTION_KEY, SEED_KEY)]
    blocks = []
    for b in raw["blocks"]:
        try:
            point = b["point"]
            block = Block(
                tuple((k, point[k]) for k in point_keys),
                tuple(float(f) for f in b[FRICTION_KEY]),
                tuple(int(s) for s in b["seeds"]),
                str(b["action"]),
            )
        except (KeyError, TypeError, ValueError):
            raise SpecError(
                where, b, "a block of point, static_friction_kn, seeds and action"
            ) from None
        blocks.append(block)
    return Round(number, tuple(blocks))


def load(path: str | Path) -> SweepSpec:
    """Read and validate a TOML spec file."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise SpecError("spec", str(path), f"cannot be read ({exc.strerror})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError("spec", str(path), f"is not valid TOML: {exc}") from None
    return parse(doc, source=str(path))
