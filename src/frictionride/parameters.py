"""The validated, immutable parameter set of one run.

Every quantity has one key, and the same key is used by the Python API
(``simulate(overrides={...})``), the command line (``--set KEY=VALUE``) and sweep files. Keys
carry their unit in their name; values are SI apart from the keys that say otherwise
(``run.speed_kmh``, ``irregularity.rms_mm``, ``static_friction_kn``).

The derived key ``static_friction_kn`` sets ``vehicle.normal_force_n`` so that
``mu_static * N`` equals it with the friction coefficients fixed (the axis of the paper's
Fig. 12); giving both is an error.

Keys are matched exactly (a stray space makes an unknown key). Each key's rule carries the
text of what it allows, and that text is both what ``frictionride keys`` shows and what the
rule's error says; a rule that needs other keys is stated on the key (``Key.limit``) in the
words its error uses.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .errors import ParameterError

#: Largest allowed ``dt * omega_max`` (the explicit step is stable below 2; the margin keeps
#: the stiffest mode, the wheel on its contact spring, resolved by several steps a period).
STABILITY_LIMIT = 1.0

#: Standard gravity (m/s^2) for the static wheel load (Mc + Mw) g.
GRAVITY_MS2 = 9.81

#: Largest seed: seeds are stored as 64-bit integers in the runs tables.
MAX_SEED = 2**63 - 1

#: Largest ``track.green_tolerance``: beyond it the cut Green's function misses more than
#: 1 % of its envelope.
MAX_GREEN_TOLERANCE = 1e-2

#: Range of ``run.convolution_tolerance`` that the recursive tail's fit is built and tested
#: to meet. Below 1e-10 the fit would be finer than the history it fits: the Green's
#: function is cut where its envelope is 1e-10 (``track.green_tolerance``), and what the
#: fitted terms add past that cut is part of the fit's error.
MIN_CONVOLUTION_TOLERANCE = 1e-10
MAX_CONVOLUTION_TOLERANCE = 1e-4

def _number_text(x: float) -> str:
    """A bound as the rules state it: exact (it reads back as the same float), and 1e-4
    rather than 0.0001."""
    if x != 0 and math.isfinite(x) and (abs(x) <= 1e-2 or abs(x) >= 1e6):
        for digits in range(17):
            text = f"{x:.{digits}e}"
            if float(text) == x:
                mantissa, exponent = text.split("e")
                return f"{mantissa}e{int(exponent)}"
    return repr(float(x)).removesuffix(".0")


# The rules that judge one key on its value alone. Each carries ``allowed``, the text that
# ``frictionride keys`` shows and that its errors say: the stated range is the applied one.


@dataclass(frozen=True)
class Number:
    """A finite number in [low, high], either end open or unbounded (+-inf)."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False

    @property
    def allowed(self) -> str:
        lo, hi = _number_text(self.low), _number_text(self.high)
        if math.isinf(self.high) and math.isinf(self.low):
            return ""
        if math.isinf(self.high):
            return f"{'>' if self.low_open else '>='} {lo}"
        if math.isinf(self.low):
            return f"{'<' if self.high_open else '<='} {hi}"
        return f"{'(' if self.low_open else '['}{lo}, {hi}{')' if self.high_open else ']'}"

    @property
    def _phrase(self) -> str:
        text = self.allowed
        return f"in {text}" if text[:1] in "[(" else text

    def contains(self, x: float) -> bool:
        above = x > self.low if self.low_open else x >= self.low
        below = x < self.high if self.high_open else x <= self.high
        return above and below

    def _refuse(self, key: str, value: Any, how: str) -> ParameterError:
        return ParameterError(key, value, how.format(f"number {self._phrase}".rstrip()))

    def __call__(self, key: str, value: Any) -> float:
        if isinstance(value, (bool, np.bool_)):
            raise self._refuse(key, value, "must be a {}, not a boolean")
        try:
            x = float(value.strip() if isinstance(value, str) else value)
        except (TypeError, ValueError):
            raise self._refuse(key, value, "must be a {}") from None
        if not math.isfinite(x):
            raise self._refuse(key, value, "must be a finite {} (not NaN or infinity)")
        if not self.contains(x):
            raise ParameterError(key, value, f"must be {self._phrase}")
        return x + 0.0  # -0.0 becomes 0.0: no negative zero reaches a run or its tables


_finite = Number()
_positive = Number(0.0, low_open=True)
_non_negative = Number(0.0)


@dataclass(frozen=True)
class Integer:
    """An integer in [low, high] (integral floats and numpy integers too)."""

    low: int
    high: int
    high_text: str
    why: str

    @property
    def allowed(self) -> str:
        return f"an integer >= {self.low} and <= {self.high_text}"

    def __call__(self, key: str, value: Any) -> int:
        raw = value
        if isinstance(value, str):
            try:
                value = int(value.strip())
            except ValueError:
                pass
        elif isinstance(value, float) and value.is_integer():
            value = int(value)
        elif isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_)):
            value = int(value)  # numpy integers, e.g. from np.arange
        if type(value) is not int or not self.low <= value <= self.high:
            raise ParameterError(key, raw, f"must be {self.allowed} ({self.why})")
        return value


_seed = Integer(0, MAX_SEED, "2^63 - 1", "seeds are stored as 64-bit integers")


@dataclass(frozen=True)
class Choice:
    """One of a few words (case and surrounding spaces ignored)."""

    choices: tuple[str, ...]

    @property
    def allowed(self) -> str:
        return " | ".join(self.choices)

    def __call__(self, key: str, value: Any) -> str:
        v = str(value).strip().lower()
        if v not in self.choices:
            raise ParameterError(key, value, f"must be one of {self.allowed}")
        return v


def _choice(*choices: str) -> Choice:
    return Choice(choices)


@dataclass(frozen=True)
class Boolean:
    allowed = "true or false (also 1/0, yes/no, on/off)"

    def __call__(self, key: str, value: Any) -> bool:
        if isinstance(value, bool):
            return value
        v = str(value).strip().lower()
        if v in ("1", "true", "yes", "on"):
            return True
        if v in ("0", "false", "no", "off"):
            return False
        raise ParameterError(key, value, f"must be {self.allowed}")


_boolean = Boolean()


def _is_none(value) -> bool:
    return value is None or (isinstance(value, str)
                             and value.strip().lower() in ("", "none", "null"))


@dataclass(frozen=True)
class OrWord:
    """A word (``none``: unset, read as None; ``auto``: kept as "auto"), or what ``rule``
    accepts."""

    word: str
    rule: Any

    @property
    def allowed(self) -> str:
        return f"{self.word}, or {self.rule.allowed}"

    def __call__(self, key: str, value: Any):
        if self.word == "none" and _is_none(value):
            return None
        if self.word == "auto" and isinstance(value, str) and value.strip().lower() == "auto":
            return "auto"
        return self.rule(key, value)


@dataclass(frozen=True)
class ProfilePath:
    """None, or the path of a measured profile (read, and judged, when a run is planned:
    :func:`frictionride.irregularity.read_profile`)."""

    allowed = ("none, or a .csv, .parquet or .pq file with columns x_m and r_m (m), x from "
               "the start of the run covering [0, lead-in + run.distance_m]")

    def __call__(self, key: str, value: Any):
        return None if _is_none(value) else str(value)


def _optional(rule) -> OrWord:
    return OrWord("none", rule)


def _or_auto(rule) -> OrWord:
    return OrWord("auto", rule)


_path = ProfilePath()


@dataclass(frozen=True)
class Key:
    """One parameter: ``parse`` is the rule on its value alone (with its ``allowed`` text);
    ``limit`` states the rule that needs other keys, checked once every key is parsed, in
    the words its error uses."""

    name: str
    unit: str
    parse: Callable[[str, Any], Any]
    doc: str
    limit: str = ""

    @property
    def allowed(self) -> str:
        """Everything the key accepts, as ``frictionride keys`` states it."""
        return "; ".join(t for t in (self.parse.allowed, self.limit) if t)


# The rules that need other keys, in the words their errors use (_check_consistency,
# check_track, green_samples, check_band and resolve raise them).
_LIMIT_MU_KINETIC = "<= vehicle.mu_static"
_LIMIT_STATIC_LOAD = f"equal to (Mc + Mw) g + vehicle.preload_n, g = {GRAVITY_MS2} m/s^2"
_LIMIT_DAMPING = "> 0 and < the critical damping 2 sqrt(k m) on a beam track"
_LIMIT_SPEED = "< the track's critical speed (4 k EI / m^2)^(1/4) on a beam track"
_LIMIT_DT_STABLE = (f"<= {STABILITY_LIMIT:g} / sqrt((kH + ko) / Mw) for the explicit step to be "
                    "stable")
_LIMIT_DT_GREEN = ("large enough for the Green's function to have at most 5e7 samples "
                   "(track.MAX_GREEN_SAMPLES) on a beam track")
_LIMIT_WAVELENGTH_MIN = ("< irregularity.wavelength_max_m, on a synthesis grid (step "
                         "wavelength_min/30 or finer, over the period) of at most 2^23 samples")
_LIMIT_WAVELENGTH_MAX = ("<= the synthesis period: 8192 m, or the next power of two >= the run's "
                         "length")
_LIMIT_FULL = "full: at most 5e7 steps in the run (track.MAX_GREEN_SAMPLES)"
_STATIC_FRICTION_MU = "needs vehicle.mu_static > 0 to set the normal force"
_STATIC_FRICTION_ALONE = "without vehicle.normal_force_n (it sets the normal force)"
_LIMIT_STATIC_FRICTION = f"{_STATIC_FRICTION_MU}; given {_STATIC_FRICTION_ALONE}"

#: Range of ``track.green_tolerance``, applied on every track (used on a beam track only).
_GREEN_TOLERANCE = Number(0.0, MAX_GREEN_TOLERANCE, low_open=True)

_KEYS = [
    Key("vehicle.carbody_mass_kg", "kg", _positive, "car body (upper body) mass Mc"),
    Key("vehicle.wheel_mass_kg", "kg", _positive, "wheel (lower body) mass Mw"),
    Key("vehicle.suspension_stiffness_n_per_m", "N/m", _positive, "suspension spring ko"),
    Key("vehicle.suspension_damping_ns_per_m", "N s/m", _non_negative,
        "viscous damper co in parallel with the spring (beyond the paper)"),
    Key("vehicle.normal_force_n", "N", _non_negative, "normal force N on the friction element"),
    Key("vehicle.mu_static", "-", _non_negative, "static friction coefficient mu_s"),
    Key("vehicle.mu_kinetic", "-", _non_negative, "kinetic friction coefficient mu_k",
        _LIMIT_MU_KINETIC),
    Key("vehicle.friction", "-", _boolean, "false: Ff = 0, the paper's no-damping reference"),
    Key("vehicle.contact_stiffness_n_per_m", "N/m", _positive, "linear contact stiffness kH"),
    Key("vehicle.static_load_n", "N", _optional(_positive),
        "static wheel load Qo; derived as (Mc + Mw) g + preload when unset, and a given value "
        "must equal that", _LIMIT_STATIC_LOAD),
    Key("vehicle.preload_n", "N", _non_negative,
        "static force pressing the wheel on the rail beyond the weight of Mc and Mw"),
    Key("track.model", "-", _choice("beam", "rigid"),
        "beam: the rail on its viscoelastic foundation (the model); rigid: the rail does not "
        "deflect (w = 0), for checks and comparisons"),
    Key("track.bending_stiffness_nm2", "N m^2", _positive, "beam bending stiffness EI"),
    Key("track.mass_per_length_kg_per_m", "kg/m", _positive, "beam mass per length m"),
    Key("track.foundation_stiffness_n_per_m2", "N/m^2", _positive, "foundation stiffness k"),
    Key("track.foundation_damping_ns_per_m2", "N s/m^2", _non_negative, "foundation damping c",
        _LIMIT_DAMPING),
    Key("track.green_tolerance", "-", _GREEN_TOLERANCE,
        "Green's function cut where its envelope exp(-c t/2m) falls to this value"),
    Key("irregularity.level", "-", _choice("low", "high"), "ORE B176 vertical level"),
    Key("irregularity.amplitude_m_rad", "m rad", _optional(_positive),
        "ORE B176 coefficient A; overrides the level"),
    Key("irregularity.wavelength_min_m", "m", _positive, "shortest synthesised wavelength",
        _LIMIT_WAVELENGTH_MIN),
    Key("irregularity.wavelength_max_m", "m", _positive, "longest synthesised wavelength",
        _LIMIT_WAVELENGTH_MAX),
    Key("irregularity.rms_mm", "mm", _optional(_positive),
        "rescale the profile to this RMS over the evaluated section"),
    Key("irregularity.seed", "-", _seed, "random phases' seed"),
    Key("irregularity.profile_path", "-", _path,
        "measured profile (CSV or Parquet with columns x_m, r_m) instead of the spectrum"),
    Key("run.speed_kmh", "km/h", _positive, "constant speed V", _LIMIT_SPEED),
    Key("run.distance_m", "m", _positive, "evaluated section"),
    Key("run.lead_in_m", "m", _or_auto(_non_negative),
        "distance run before the evaluated section, on which the start transient and the Wb "
        "filter settle; auto: the Wb filter's settling time at the run's speed"),
    Key("run.dt_s", "s", _positive, "time step", f"{_LIMIT_DT_STABLE}; {_LIMIT_DT_GREEN}"),
    Key("run.convolution", "-", _choice("recursive", "direct", "full"),
        "history sum: recursive (exact head + fitted exponentials), direct (sum cut at the "
        "Green's function's length) or full (every step since the start: O(n^2), for checks)",
        _LIMIT_FULL),
    Key("run.convolution_tolerance", "-",
        Number(MIN_CONVOLUTION_TOLERANCE, MAX_CONVOLUTION_TOLERANCE),
        "largest error of the recursive tail's fit, relative to the largest weight"),
    Key("run.convolution_quadrature", "-", _choice("trapezoid", "sqrt"),
        "convolution weights: the paper's product trapezoid, or exact for the sqrt(t) start"),
    Key("comfort.wb_weighting", "-", _choice("en12299", "iso2631"),
        "Wb frequency weighting: en12299 (the railway comfort standard, as railway comfort "
        "codes implement it) or iso2631 (ISO 2631-4 / ISO 8041)"),
]

KEYS: Mapping[str, Key] = MappingProxyType({k.name: k for k in _KEYS})

#: The derived keys (:data:`DERIVED_KEYS`), defined like the others.
DERIVED: Mapping[str, Key] = MappingProxyType({
    "static_friction_kn": Key(
        "static_friction_kn", "kN", _non_negative,
        "derived: sets vehicle.normal_force_n so that mu_static * N equals it",
        _LIMIT_STATIC_FRICTION),
})

#: Keys whose value is derived into other keys, not stored.
DERIVED_KEYS = tuple(DERIVED)

PRESETS: Mapping[str, Mapping[str, Any]] = MappingProxyType({
    "paper": MappingProxyType({
        "vehicle.carbody_mass_kg": 9350.0,
        "vehicle.wheel_mass_kg": 650.0,
        "vehicle.suspension_stiffness_n_per_m": 2.5e6,
        "vehicle.suspension_damping_ns_per_m": 0.0,
        "vehicle.normal_force_n": 36699.0,
        "vehicle.mu_static": 0.18,
        "vehicle.mu_kinetic": 0.15,
        "vehicle.friction": True,
        "vehicle.contact_stiffness_n_per_m": 1.68e9,
        "vehicle.static_load_n": None,
        "vehicle.preload_n": 0.0,
        "track.model": "beam",
        "track.bending_stiffness_nm2": 6.4e6,
        "track.mass_per_length_kg_per_m": 268.0,
        "track.foundation_stiffness_n_per_m2": 70e6,
        "track.foundation_damping_ns_per_m2": 54.821e3,
        "track.green_tolerance": 1e-10,
        "irregularity.level": "low",
        "irregularity.amplitude_m_rad": None,
        "irregularity.wavelength_min_m": 3.0,
        "irregularity.wavelength_max_m": 120.0,
        "irregularity.rms_mm": None,
        "irregularity.seed": 0,
        "irregularity.profile_path": None,
        "run.speed_kmh": 60.0,
        "run.distance_m": 500.0,
        "run.lead_in_m": "auto",
        "run.dt_s": 5e-5,
        "run.convolution": "recursive",
        "run.convolution_tolerance": 1e-10,
        "run.convolution_quadrature": "sqrt",
        "comfort.wb_weighting": "en12299",
    }),
})


def suggest_key(key: str) -> str:
    """The error text for an unknown key: the closest known keys, or all of them. Keys are
    matched exactly: a key with a stray space is unknown, and the error says so."""
    import difflib

    names = list(KEYS) + list(DERIVED_KEYS)
    typed = str(key)
    squeezed = "".join(typed.split())
    if squeezed in names:
        return f"unknown key (keys are matched exactly, spaces included); did you mean {squeezed}?"
    close = difflib.get_close_matches(typed, names, n=3, cutoff=0.6)
    if close:
        return "unknown key; did you mean " + " or ".join(close) + "?"
    return "unknown key; known keys are " + ", ".join(names)


class Parameters(Mapping[str, Any]):
    """An immutable, validated mapping of every key to its value.

    Build it with :func:`resolve`; read it like a dict (``p["run.speed_kmh"]``) or through
    the SI properties (``p.speed_ms``).
    """

    __slots__ = ("_values",)

    def __init__(self, values: Mapping[str, Any]):
        object.__setattr__(self, "_values", MappingProxyType(dict(values)))

    def __setattr__(self, name, value):
        raise AttributeError("Parameters are immutable; use resolve() or replace()")

    def __getitem__(self, key):
        return self._values[key]

    def __iter__(self):
        return iter(self._values)

    def __len__(self):
        return len(self._values)

    def __repr__(self):
        return f"Parameters({dict(self._values)!r})"

    def __eq__(self, other):
        return isinstance(other, Parameters) and dict(self._values) == dict(other._values)

    def __hash__(self):
        return hash(tuple(sorted((k, repr(v)) for k, v in self._values.items())))

    def to_dict(self) -> dict[str, Any]:
        return dict(self._values)

    def replace(self, overrides: Mapping[str, Any]) -> "Parameters":
        """A new, validated parameter set with ``overrides`` applied."""
        return resolve(self.to_dict(), overrides)

    # SI views used by the engine
    @property
    def speed_ms(self) -> float:
        return self["run.speed_kmh"] / 3.6

    @property
    def static_friction_n(self) -> float:
        if not self["vehicle.friction"]:
            return 0.0
        return self["vehicle.mu_static"] * self["vehicle.normal_force_n"]

    @property
    def kinetic_friction_n(self) -> float:
        if not self["vehicle.friction"]:
            return 0.0
        return self["vehicle.mu_kinetic"] * self["vehicle.normal_force_n"]

    @property
    def static_load_n(self) -> float:
        """Static wheel load Qo (N): the weight of car body and wheel plus the preload."""
        return static_load_of(self._values)

    @property
    def irregularity_amplitude_m_rad(self) -> float:
        from .irregularity import LEVEL_AMPLITUDES_M_RAD

        a = self["irregularity.amplitude_m_rad"]
        return a if a is not None else LEVEL_AMPLITUDES_M_RAD[self["irregularity.level"]]

    @property
    def lead_in_m(self) -> float:
        """The lead-in in m: ``run.lead_in_m``, or for ``auto`` the distance covered in the
        Wb filter's settling time (:func:`frictionride.comfort.wb_settling_s`, 3.89 s)."""
        lead = self["run.lead_in_m"]
        if lead == "auto":
            from .comfort import wb_settling_s

            return self.speed_ms * wb_settling_s(self["comfort.wb_weighting"])
        return lead

    @property
    def total_length_m(self) -> float:
        return self.lead_in_m + self["run.distance_m"]


def parse_assignment(text: str) -> tuple[str, str]:
    """Split ``KEY=VALUE`` (the CLI's ``--set``). The key is kept as typed, so that a stray
    space is an unknown key rather than silently dropped; the value's surrounding spaces go."""
    if "=" not in text:
        raise ParameterError("--set", text, "must be KEY=VALUE")
    key, value = text.split("=", 1)
    if not key.strip():
        raise ParameterError("--set", text, "must be KEY=VALUE; the key is empty")
    return key, value.strip()


def resolve(preset: str | Mapping[str, Any] = "paper",
            overrides: Mapping[str, Any] | None = None) -> Parameters:
    """Apply ``overrides`` to a preset (by name, or a full mapping) and validate the result.

    Raises :class:`~frictionride.errors.ParameterError` naming the key, its value and what
    is allowed for an unknown key, a value of the wrong type or range, or an inconsistent
    combination.
    """
    if isinstance(preset, str):
        if preset not in PRESETS:
            raise ParameterError("preset", preset, f"must be one of {', '.join(PRESETS)}")
        base = dict(PRESETS[preset])
    else:
        base = dict(preset)
        for key in base:
            if key not in KEYS:
                raise ParameterError(key, base[key], suggest_key(key))
    overrides = dict(overrides or {})
    for key in overrides:
        if key not in KEYS and key not in DERIVED_KEYS:
            raise ParameterError(key, overrides[key], suggest_key(key))
    if "static_friction_kn" in overrides and "vehicle.normal_force_n" in overrides:
        raise ParameterError("static_friction_kn", overrides["static_friction_kn"],
                             f"must be given {_STATIC_FRICTION_ALONE}")

    values = {}
    for name, key in KEYS.items():
        raw = overrides.get(name, base.get(name))
        values[name] = key.parse(name, raw)

    if "static_friction_kn" in overrides:
        fs_kn = DERIVED["static_friction_kn"].parse("static_friction_kn",
                                                    overrides["static_friction_kn"])
        mu_s = values["vehicle.mu_static"]
        if mu_s <= 0:
            raise ParameterError("static_friction_kn", overrides["static_friction_kn"],
                                 _STATIC_FRICTION_MU)
        values["vehicle.normal_force_n"] = fs_kn * 1e3 / mu_s

    _check_consistency(values)
    return Parameters(values)


# --------------------------------------------------------------------------------------------
# Rules that need more than one key. Each is written here once; the track and irregularity
# modules call these same functions for their own public entry points, so a value that
# passes resolve() passes them, and a grid point that passes planning runs.


def check_track(ei, m, k, c, speed_ms) -> tuple[float, float, float, float, float]:
    """The beam on its foundation, and a speed on it, that the Green's function can take:
    EI, m, k > 0; 0 < c < 2 sqrt(k m) (without damping g never decays and cannot be cut; an
    overdamped foundation's long waves decay slower than exp(-c t/2m), which the cut relies
    on); 0 <= V < the critical speed. Returns the values as floats (EI, m, k, c, V in m/s)."""
    from .track import critical_speed_ms

    ei, m, k = (_positive(key, value) for key, value in (
        ("track.bending_stiffness_nm2", ei), ("track.mass_per_length_kg_per_m", m),
        ("track.foundation_stiffness_n_per_m2", k)))
    c = _finite("track.foundation_damping_ns_per_m2", c)
    c_crit = critical_damping_ns_per_m2(k, m)
    if not 0.0 < c < c_crit:
        raise ParameterError(
            "track.foundation_damping_ns_per_m2", c,
            f"must be {_LIMIT_DAMPING}, here 2 sqrt(k m) = {c_crit:.6g} N s/m^2 (without "
            "damping the Green's function never decays and cannot be cut; an overdamped "
            "foundation is not supported); track.model = rigid takes no track")
    try:
        v = float(speed_ms)
    except (TypeError, ValueError):
        raise ParameterError("run.speed_kmh", speed_ms, "must be a number") from None
    v_cr = critical_speed_ms(ei, m, k)
    if not 0.0 <= v < v_cr:
        # V = 0 is the track's own (the fixed-point Green's function); a run needs V > 0
        raise ParameterError("run.speed_kmh", v * 3.6,
                             f"must be {'>= 0 and ' if v < 0 else ''}{_LIMIT_SPEED}, "
                             f"here {v_cr * 3.6:.2f} km/h")
    return ei, m, k, c, v


def critical_damping_ns_per_m2(k: float, m: float) -> float:
    """2 sqrt(k m) in N s/m^2: the foundation damping a beam track must stay below."""
    return 2.0 * math.sqrt(k * m)


def green_samples(c: float, m: float, dt_s: float, tolerance: float) -> int:
    """Samples of the Green's function cut where its envelope exp(-c t/2m) falls to
    ``tolerance``, at step ``dt_s``; refuses a tolerance outside (0, 1e-2] and more samples
    than the track module can hold."""
    from .track import MAX_GREEN_SAMPLES, truncation_time_s

    _positive("run.dt_s", dt_s)
    tol = _GREEN_TOLERANCE("track.green_tolerance", tolerance)
    t_cut = truncation_time_s(c / (2.0 * m), tol)
    steps = t_cut / dt_s  # inf for a subnormal dt: compared before it is made an integer
    if not steps + 2 <= MAX_GREEN_SAMPLES:
        raise ParameterError("run.dt_s", dt_s,
                             f"must be {_LIMIT_DT_GREEN}: it gives {steps + 2:.4g} samples "
                             f"(cut at {t_cut:.4g} s, {MAX_GREEN_SAMPLES} allowed); use a "
                             "larger run.dt_s or track.green_tolerance")
    return math.ceil(steps) + 2


def check_band(wavelength_min_m: float, wavelength_max_m: float, length_m: float) -> None:
    """A synthesis band the irregularity module can make over ``length_m``:
    0 < wavelength_min < wavelength_max <= the synthesis period, on a grid it can hold."""
    from .irregularity import MAX_SYNTHESIS_SAMPLES, synthesis_grid

    wmin = _positive("irregularity.wavelength_min_m", wavelength_min_m)
    wmax = _positive("irregularity.wavelength_max_m", wavelength_max_m)
    length = _positive("length_m", length_m)
    if wmin >= wmax:
        raise ParameterError("irregularity.wavelength_min_m", wmin,
                             f"must be < irregularity.wavelength_max_m = {wmax!r} m")
    period_m, step_m = synthesis_grid(length, wmin)
    if wmax > period_m:
        raise ParameterError("irregularity.wavelength_max_m", wmax,
                             f"must be {_LIMIT_WAVELENGTH_MAX}, here {period_m:g} m")
    # a subnormal wavelength halves the step to 0: compared as a float, an infinite grid
    samples = period_m / step_m if step_m > 0 else math.inf
    if not samples <= MAX_SYNTHESIS_SAMPLES + 0.5:  # round(samples) > MAX_SYNTHESIS_SAMPLES
        raise ParameterError(
            "irregularity.wavelength_min_m", wmin,
            f"must be {_LIMIT_WAVELENGTH_MIN}: with a run of {length:g} m the synthesis grid "
            f"(period {period_m:g} m, step {step_m:g} m) would need {samples:.0f} > "
            f"{MAX_SYNTHESIS_SAMPLES} samples; use a longer shortest wavelength or a shorter run")


def check_seed(value) -> int:
    """An irregularity seed: an integer from 0 to :data:`MAX_SEED`."""
    return _seed("irregularity.seed", value)


def check_amplitude(value) -> float:
    """An ORE B176 coefficient A (m rad): finite and > 0."""
    return _positive("irregularity.amplitude_m_rad", value)


def _total_length_m(v: Mapping[str, Any]) -> float:
    return Parameters(v).total_length_m


def static_load_of(v: Mapping[str, Any]) -> float:
    """(Mc + Mw) g + preload, in N."""
    return ((v["vehicle.carbody_mass_kg"] + v["vehicle.wheel_mass_kg"]) * GRAVITY_MS2
            + v["vehicle.preload_n"])


def _check_consistency(v: Mapping[str, Any]) -> None:
    from .track import MAX_GREEN_SAMPLES

    given = v["vehicle.static_load_n"]
    if given is not None and not math.isclose(given, static_load_of(v), rel_tol=1e-9):
        raise ParameterError(
            "vehicle.static_load_n", given,
            f"must be {_LIMIT_STATIC_LOAD}, here {static_load_of(v):.12g} N; leave it unset "
            "to derive it from the masses, or set vehicle.preload_n for a static load beyond "
            "their weight")

    if v["vehicle.mu_kinetic"] > v["vehicle.mu_static"]:
        raise ParameterError("vehicle.mu_kinetic", v["vehicle.mu_kinetic"],
                             f"must be {_LIMIT_MU_KINETIC} = {v['vehicle.mu_static']}")
    speed_ms = v["run.speed_kmh"] / 3.6
    if v["track.model"] == "beam":
        ei, m, k, c = (v["track.bending_stiffness_nm2"], v["track.mass_per_length_kg_per_m"],
                       v["track.foundation_stiffness_n_per_m2"],
                       v["track.foundation_damping_ns_per_m2"])
        check_track(ei, m, k, c, speed_ms)
        green_samples(c, m, v["run.dt_s"], v["track.green_tolerance"])
        if v["run.convolution"] == "full":
            # sampled over the whole run (simulation.green_for)
            steps = _total_length_m(v) / (speed_ms * v["run.dt_s"])
            if steps + 4 > MAX_GREEN_SAMPLES:
                raise ParameterError(
                    "run.convolution", "full",
                    f"needs the Green's function over the whole run, {steps:.0f} steps "
                    f"({_LIMIT_FULL}, {MAX_GREEN_SAMPLES} here): use recursive or direct")
    if v["irregularity.profile_path"] is None:
        check_band(v["irregularity.wavelength_min_m"], v["irregularity.wavelength_max_m"],
                   _total_length_m(v))
    dt_max = dt_limit_s(v)
    if v["run.dt_s"] > dt_max:
        raise ParameterError("run.dt_s", v["run.dt_s"],
                             f"must be {_LIMIT_DT_STABLE}, here {dt_max:.6g} s")


def _paper_limits() -> dict[str, str]:
    """The limits that need other keys, as numbers for the paper preset (the functions the
    rules call)."""
    from .track import critical_speed_ms

    v = resolve("paper")
    ei, m, k = (v["track.bending_stiffness_nm2"], v["track.mass_per_length_kg_per_m"],
                v["track.foundation_stiffness_n_per_m2"])
    return {
        "run.speed_kmh": f"{critical_speed_ms(ei, m, k) * 3.6:.2f} km/h",
        "track.foundation_damping_ns_per_m2": f"2 sqrt(k m) = "
                                              f"{critical_damping_ns_per_m2(k, m):.6g} N s/m^2",
        "run.dt_s": f"{dt_limit_s(v):.6g} s",
        "vehicle.static_load_n": f"{static_load_of(v):.12g} N",
    }


def keys_table() -> list[dict[str, Any]]:
    """Every key (the derived one last) with its unit, paper value, what it accepts and its
    meaning: the rows of ``frictionride keys`` and ``frictionride keys --json``. ``allowed``
    is the text the key's rules raise with; the paper preset's values of the limits that
    need other keys follow it in parentheses."""
    paper = PRESETS["paper"]
    limits = _paper_limits()
    rows = []
    for name, key in [*KEYS.items(), *DERIVED.items()]:
        if name in paper:
            value = paper[name]
        else:  # static_friction_kn: mu_s N of the paper, in kN (to 12 digits: 6.60582)
            fs_kn = paper["vehicle.mu_static"] * paper["vehicle.normal_force_n"] / 1e3
            value = float(f"{fs_kn:.12g}")
        allowed = key.allowed + (f" (paper preset: {limits[name]})" if name in limits else "")
        rows.append({"key": name, "unit": key.unit, "paper_value": value, "allowed": allowed,
                     "doc": key.doc})
    return rows


def _plain(value: Any) -> str:
    if value is None or isinstance(value, bool):
        return str(value).lower()
    return str(value)


def describe_keys() -> str:
    """A table of every key, one line each: unit, paper value, what it accepts, meaning
    (for ``frictionride keys``)."""
    return "\n".join(f"{row['key']:38s} [{row['unit']}] paper={_plain(row['paper_value'])}  "
                     f"allowed: {row['allowed']}  -- {row['doc']}" for row in keys_table())


# --------------------------------------------------------------------------------------------
# A sweep's points, validated by parts. A grid point is (group values, vehicle values): the
# keys of frictionride.spec.is_vehicle_key, and the rest. Every rule above reads one side only,
# but for the time step's stability limit, which reads run.dt_s and the vehicle's stiffnesses
# and wheel mass: a sweep resolves each group with one vehicle and each vehicle with one group,
# and checks this one coupling between every pair (tests/test_sweep.py compares the result with
# resolving every point).


def dt_limit_s(v: Mapping[str, Any]) -> float:
    """The largest stable time step of a vehicle, s: STABILITY_LIMIT / sqrt((kH + ko)/Mw)."""
    omega_max = math.sqrt((v["vehicle.contact_stiffness_n_per_m"]
                           + v["vehicle.suspension_stiffness_n_per_m"]) / v["vehicle.wheel_mass_kg"])
    return STABILITY_LIMIT / omega_max


class LaneError(Exception):
    """Group ``group`` and vehicle ``lane`` of :func:`check_lanes` do not go together."""

    def __init__(self, group: int, lane: int):
        super().__init__(group, lane)
        self.group = group
        self.lane = lane


def check_lanes(groups: Sequence[Mapping[str, Any]], lanes: Sequence[Mapping[str, Any]]) -> None:
    """The rules coupling a group's keys with a vehicle's, for every (group, vehicle) pair,
    in O(groups + vehicles): raises :class:`LaneError` with the indices of a failing pair."""
    dts = [g["run.dt_s"] for g in groups]
    limits = [dt_limit_s(v) for v in lanes]
    g = max(range(len(dts)), key=dts.__getitem__)
    lane = min(range(len(limits)), key=limits.__getitem__)
    if dts[g] > limits[lane]:
        raise LaneError(g, lane)
