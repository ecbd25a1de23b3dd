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
"""

from __future__ import annotations

import itertools
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping

from . import parameters as _parameters
from .errors import ParameterError
from .parameters import DERIVED_KEYS, KEYS, suggest_key

_TOP_LEVEL = ("name", "preset", "set", "axes")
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


def _clean(x: float) -> float:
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
            values = [_clean(start + i * step) for i in range(n)]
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
                values = [_clean(start)]
            else:
                values = [_clean(start + (stop - start) * i / (num - 1)) for i in range(num)]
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
class SweepSpec:
    """A validated sweep: ``fixed`` overrides and ordered ``axes`` (key -> values)."""

    name: str
    preset: str
    fixed: Mapping[str, Any]
    axes: Mapping[str, list]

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
        return {
            "name": self.name,
            "preset": self.preset,
            "set": dict(self.fixed),
            "axes": {k: list(v) for k, v in self.axes.items()},
        }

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
        return "\n".join(lines) + "\n"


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
    return SweepSpec(name.strip(), preset, dict(fixed), axes)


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
