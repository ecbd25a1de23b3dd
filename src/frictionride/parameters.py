"""The validated, immutable parameter set of one run.

Every quantity has one key, and the same key is used by the Python API
(``simulate(overrides={...})``), the command line (``--set KEY=VALUE``) and sweep files. Keys
carry their unit in their name; values are SI apart from the keys that say otherwise
(``run.speed_kmh``, ``irregularity.rms_mm``, ``static_friction_kn``).

The derived key ``static_friction_kn`` is the static friction force at the static load: it
sets ``vehicle.normal_force_n`` so that ``mu_static * N`` equals it with the friction
coefficients fixed (the axis of the paper's Fig. 12), and under the Lenoir law it sets the
link's ``vehicle.lenoir_factor`` instead, so that mu_s (N_0 + kappa F_spring) equals it at
the spring's static force; giving it with the key it sets is an error.

Keys are matched exactly (a stray space makes an unknown key). Each key's rule carries the
text of what it allows, and that text is both what ``frictionride keys`` shows and what the
rule's error says; a rule that needs other keys is stated on the key (``Key.limit``) in the
words its error uses.
"""

from __future__ import annotations

import functools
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
#: ``run.accuracy``'s range: finer than 1e-6 asks the step for more than the model's own
#: sensitivity (a 1e-12 change of input moves a stick-slip run's a_eff by about 1e-4 of it);
#: coarser than 0.1 leaves the asymptotic range of the error estimate
MIN_ACCURACY = 1e-6
MAX_ACCURACY = 0.1

#: Standard gravity (m/s^2) for the static wheel load (Mc + Mw) g.
GRAVITY_MS2 = 9.81

#: ``vehicle.friction_law`` values, in the order of the kernel's codes
#: (:data:`frictionride.kernel.CONSTANT`, ``LENOIR``, ``STRIBECK``).
FRICTION_LAWS = ("constant", "lenoir", "stribeck")

#: ``vehicle.layout`` values: the vehicles :mod:`frictionride.vehicle` assembles.
LAYOUTS = ("eighth", "bogie", "wagon")
#: Keys of a vehicle's geometry: where its contacts sit. They change the Green's functions
#: between the contacts and the profile under each, so a sweep groups runs by them, as by the
#: track's keys (:func:`frictionride.spec.is_vehicle_key`).
GEOMETRY_KEYS = ("vehicle.layout", "vehicle.wheelbase_m", "vehicle.bogie_spacing_m")
#: ``track.foundation`` values: the paper's Kelvin foundation, and the layered one
#: (railpads, sleepers, ballast; :mod:`frictionride.layered`).
FOUNDATIONS = ("kelvin", "layered")
#: The keys of the layered foundation, and the Kelvin foundation's, which it replaces.
LAYERED_KEYS = (
    "track.pad_stiffness_n_per_m2",
    "track.pad_damping_ns_per_m2",
    "track.sleeper_mass_kg_per_m",
    "track.ballast_stiffness_n_per_m2",
    "track.ballast_damping_ns_per_m2",
)
KELVIN_KEYS = ("track.foundation_stiffness_n_per_m2", "track.foundation_damping_ns_per_m2")
#: ``track.rail`` values: the paper's Euler-Bernoulli beam, and the Timoshenko beam (shear
#: and rotary inertia; :mod:`frictionride.layered`), which adds :data:`TIMOSHENKO_KEYS`.
RAILS = ("euler-bernoulli", "timoshenko")
TIMOSHENKO_KEYS = ("track.shear_stiffness_n", "track.rotary_inertia_kg_m")
#: ``track.construction`` values (:data:`CONSTRUCTIONS`).
CONSTRUCTION_NAMES = ("paper", "uic60-ballasted")
#: Largest ``run.coupling_tolerance``.
MAX_COUPLING_TOLERANCE = 1.0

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
    return value is None or (
        isinstance(value, str) and value.strip().lower() in ("", "none", "null")
    )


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
    :func:`frictionride.profile_file.read_profile`)."""

    allowed = (
        "none, or a .csv, .parquet or .pq file with columns x_m and r_m (m), x from "
        "the start of the run covering [0, lead-in + run.distance_m]"
    )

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
_LIMIT_STATIC_LOAD = (
    f"equal to (Mc + Mw) g + vehicle.preload_n, g = {GRAVITY_MS2} m/s^2 (on the "
    "bogie and wagon: the wheel's share of the sprung weight, plus Mw g and "
    "the preload)"
)
_LIMIT_DAMPING = "> 0 and < the critical damping 2 sqrt(k m) on a beam track"
_LIMIT_SPEED = "< the track's critical speed (4 k EI / m^2)^(1/4) on a beam track"
_LIMIT_SPEED_LAYERED = (
    "< the layered track's lowest critical speed (the least minimum over the wavenumber of a "
    "branch's phase velocity) on a beam track"
)
_LIMIT_SPEED_RECEPTANCE = (
    "< the track's lowest critical speed (the least over the wavenumber of a branch's "
    "phase velocity) on a beam track"
)
_LIMIT_TIMOSHENKO_KEYS = (
    "timoshenko: the rail's shear stiffness and rotary inertia (track.shear_stiffness_n, "
    "track.rotary_inertia_kg_m) are read; under euler-bernoulli they are not"
)
_LIMIT_LAYERED_KEYS = (
    "layered: the Kelvin keys (track.foundation_stiffness_n_per_m2, "
    "track.foundation_damping_ns_per_m2) are not given with it"
)
_LIMIT_DT_STABLE = (
    f"<= {STABILITY_LIMIT:g} / sqrt((kH + ko) / Mw) for the explicit step to be stable"
)
_LIMIT_DT_STRIBECK = (
    "with vehicle.friction_law = stribeck, <= mu v_s / ((Fs - Fk) max|de/dx|), "
    "mu = Mc Mw / (Mc + Mw), e = exp(-x^delta), for the falling friction to be "
    "resolved by the step"
)
_LIMIT_STRIBECK = "large enough for run.dt_s (see run.dt_s)"
_LIMIT_DT_GREEN = (
    "large enough for the Green's function to have at most 5e7 samples "
    "(track.MAX_GREEN_SAMPLES) on a beam track"
)
_LIMIT_WAVELENGTH_MIN = (
    "< irregularity.wavelength_max_m, on a synthesis grid (step "
    "wavelength_min/30 or finer, over the period) of at most 2^23 samples"
)
_LIMIT_WAVELENGTH_MAX = (
    "<= the synthesis period: 8192 m, or the next power of two >= the run's length"
)
_LIMIT_FULL = "full: at most 5e7 steps in the run (track.MAX_GREEN_SAMPLES)"
_STATIC_FRICTION_MU = "needs vehicle.mu_static > 0 to set the normal force"
_STATIC_FRICTION_ALONE = "without vehicle.normal_force_n (it sets the normal force)"
_STATIC_FRICTION_LENOIR = (
    "without vehicle.lenoir_factor under friction_law = lenoir (it sets "
    "the link's factor), and >= mu_s vehicle.lenoir_base_force_n"
)
_LIMIT_STATIC_FRICTION = (
    f"{_STATIC_FRICTION_MU}; given {_STATIC_FRICTION_ALONE}; {_STATIC_FRICTION_LENOIR}"
)

#: Range of ``track.green_tolerance``, applied on every track (used on a beam track only).
_GREEN_TOLERANCE = Number(0.0, MAX_GREEN_TOLERANCE, low_open=True)

_KEYS = [
    Key(
        "vehicle.carbody_mass_kg",
        "kg",
        _positive,
        "car body mass Mc on this vehicle's wheels: eighth, its share on the wheel (the upper "
        "body); bogie, its share on this side of the bogie; wagon, this side's half",
    ),
    Key("vehicle.wheel_mass_kg", "kg", _positive, "wheel (lower body) mass Mw"),
    Key("vehicle.suspension_stiffness_n_per_m", "N/m", _positive, "suspension spring ko"),
    Key(
        "vehicle.suspension_damping_ns_per_m",
        "N s/m",
        _non_negative,
        "viscous damper co in parallel with the spring (beyond the paper)",
    ),
    Key(
        "vehicle.normal_force_n",
        "N",
        _non_negative,
        "normal force N on the friction element (constant and stribeck laws)",
    ),
    Key("vehicle.mu_static", "-", _non_negative, "static friction coefficient mu_s"),
    Key(
        "vehicle.mu_kinetic",
        "-",
        _non_negative,
        "kinetic friction coefficient mu_k",
        _LIMIT_MU_KINETIC,
    ),
    Key("vehicle.friction", "-", _boolean, "false: Ff = 0, the paper's no-damping reference"),
    Key(
        "vehicle.friction_law",
        "-",
        _choice(*FRICTION_LAWS),
        "constant: Fs = mu_s N, Fk = mu_k N with N fixed (the paper's); lenoir: N follows the "
        "suspension spring's load, N = N_static + lenoir_factor * ko * (zc - zw); stribeck: "
        "Fk falls from Fs to mu_k N with the sliding speed, "
        "mu(v) = mu_k + (mu_s - mu_k) exp(-(|v|/stribeck_velocity_ms)^stribeck_exponent)",
    ),
    Key(
        "vehicle.lenoir_factor",
        "-",
        Number(0.0, 10.0),
        "kappa of the Lenoir law N = N_0 + kappa F_spring, F_spring the suspension spring's "
        "force (static Mc g + preload, plus ko (zc - zw)): a link at angle alpha to the "
        "vertical carrying a share s of the spring's load gives kappa = s tan(alpha)",
    ),
    Key(
        "vehicle.lenoir_base_force_n",
        "N",
        _non_negative,
        "N_0 of the Lenoir law: the normal force at zero spring load (0: a pure Lenoir link)",
    ),
    Key(
        "vehicle.stribeck_velocity_ms",
        "m/s",
        _positive,
        "v_s of the Stribeck law (friction_law = stribeck)",
        _LIMIT_STRIBECK,
    ),
    Key(
        "vehicle.stribeck_exponent",
        "-",
        Number(1.0, 10.0),
        "delta of the Stribeck law (friction_law = stribeck); >= 1 keeps the friction's "
        "slope finite at v = 0",
    ),
    Key(
        "vehicle.contact_stiffness_n_per_m",
        "N/m",
        _positive,
        "contact stiffness kH: of the linear law, and of the Hertz law at the static load",
    ),
    Key(
        "contact.law",
        "-",
        _choice("linear", "hertz"),
        "linear: dQ = kH delta, tension allowed (the paper's); hertz: Q = C_H delta^(3/2) for "
        "delta > 0 and 0 otherwise (the wheel lifts off), C_H = Q0 / (1.5 Q0/kH)^(3/2) so that "
        "its stiffness at the static load Q0 is kH",
    ),
    Key(
        "vehicle.static_load_n",
        "N",
        _optional(_positive),
        "static wheel load Qo; derived as (Mc + Mw) g + preload when unset, and a given value "
        "must equal that",
        _LIMIT_STATIC_LOAD,
    ),
    Key(
        "vehicle.preload_n",
        "N",
        _non_negative,
        "static force pressing the wheel on the rail beyond the weight of Mc and Mw",
    ),
    Key(
        "vehicle.layout",
        "-",
        _choice(*LAYOUTS),
        "eighth: one wheel under its share of the car body (the paper's model); bogie: one "
        "side of a bogie, its frame (bounce, pitch) carrying its share of the car body at the "
        "pivot, over two wheels vehicle.wheelbase_m apart; wagon: one side of a four-axle "
        "wagon, the car body (bounce, pitch) resting at the pivots, vehicle.bogie_spacing_m "
        "apart, on two bogie frames (each pitching about its pivot) over four wheels. Every "
        "wheel has the suspension spring, damper and friction element of the vehicle.* keys",
    ),
    Key(
        "vehicle.wheelbase_m",
        "m",
        _positive,
        "distance between a bogie's two wheels (bogie, wagon)",
        "< vehicle.bogie_spacing_m",
    ),
    Key(
        "vehicle.bogie_spacing_m",
        "m",
        _positive,
        "distance between the wagon's two bogie pivots (wagon)",
    ),
    Key(
        "vehicle.bogie_frame_mass_kg",
        "kg",
        _positive,
        "a bogie frame's mass on this side (bogie, wagon)",
    ),
    Key(
        "vehicle.bogie_pitch_inertia_kg_m2",
        "kg m^2",
        _positive,
        "a bogie frame's pitch inertia on this side, about its pivot (bogie, wagon)",
    ),
    Key(
        "vehicle.carbody_pitch_inertia_kg_m2",
        "kg m^2",
        _positive,
        "the car body's pitch inertia on this side, about its centre (wagon)",
    ),
    Key(
        "track.model",
        "-",
        _choice("beam", "rigid"),
        "beam: the rail on its viscoelastic foundation (the model); rigid: the rail does not "
        "deflect (w = 0), for checks and comparisons",
    ),
    Key("track.bending_stiffness_nm2", "N m^2", _positive, "beam bending stiffness EI"),
    Key(
        "track.mass_per_length_kg_per_m",
        "kg/m",
        _positive,
        "beam mass per length m (under foundation = layered, the rail's own)",
    ),
    Key(
        "track.construction",
        "-",
        _choice(*CONSTRUCTION_NAMES),
        "a whole track's values, set on top of the preset when given (single track keys "
        "given with it still override it): paper, the paper's beam on a Kelvin foundation; "
        "uic60-ballasted, a UIC60 rail (Timoshenko) on railpads, sleepers and ballast "
        "(docs/theory/layered.md)",
    ),
    Key(
        "track.rail",
        "-",
        _choice(*RAILS),
        "euler-bernoulli: the beam bends only (the paper's); timoshenko: the rail shears "
        "too and its sections turn with their own inertia (track.shear_stiffness_n, "
        "track.rotary_inertia_kg_m)",
        _LIMIT_TIMOSHENKO_KEYS,
    ),
    Key(
        "track.shear_stiffness_n",
        "N",
        _positive,
        "the rail's shear stiffness kappa G A (rail = timoshenko)",
    ),
    Key(
        "track.rotary_inertia_kg_m",
        "kg m",
        _positive,
        "the rail's rotary inertia per length rho I (rail = timoshenko)",
    ),
    Key(
        "track.foundation",
        "-",
        _choice(*FOUNDATIONS),
        "kelvin: the beam on one spring and dashpot per length (the paper's); layered: the "
        "rail on railpads, a continuous sleeper layer, then ballast (the track.pad_*, "
        "track.sleeper_* and track.ballast_* keys)",
        _LIMIT_LAYERED_KEYS,
    ),
    Key(
        "track.foundation_stiffness_n_per_m2",
        "N/m^2",
        _positive,
        "foundation stiffness k (foundation = kelvin)",
    ),
    Key(
        "track.foundation_damping_ns_per_m2",
        "N s/m^2",
        _non_negative,
        "foundation damping c (foundation = kelvin)",
        _LIMIT_DAMPING,
    ),
    Key(
        "track.pad_stiffness_n_per_m2",
        "N/m^2",
        _positive,
        "railpads' stiffness per length kp (foundation = layered)",
    ),
    Key(
        "track.pad_damping_ns_per_m2",
        "N s/m^2",
        _positive,
        "railpads' damping per length cp (foundation = layered)",
    ),
    Key(
        "track.sleeper_mass_kg_per_m",
        "kg/m",
        _positive,
        "sleepers' mass per length of rail ms (foundation = layered)",
    ),
    Key(
        "track.ballast_stiffness_n_per_m2",
        "N/m^2",
        _positive,
        "ballast's stiffness per length kb under the sleepers (foundation = layered)",
    ),
    Key(
        "track.ballast_damping_ns_per_m2",
        "N s/m^2",
        _positive,
        "ballast's damping per length cb (foundation = layered)",
    ),
    Key(
        "track.green_tolerance",
        "-",
        _GREEN_TOLERANCE,
        "Green's function cut where its envelope exp(-c t/2m) falls to this value",
    ),
    Key("irregularity.level", "-", _choice("low", "high"), "ORE B176 vertical level"),
    Key(
        "irregularity.amplitude_m_rad",
        "m rad",
        _optional(_positive),
        "ORE B176 coefficient A; overrides the level",
    ),
    Key(
        "irregularity.wavelength_min_m",
        "m",
        _positive,
        "shortest synthesised wavelength",
        _LIMIT_WAVELENGTH_MIN,
    ),
    Key(
        "irregularity.wavelength_max_m",
        "m",
        _positive,
        "longest synthesised wavelength",
        _LIMIT_WAVELENGTH_MAX,
    ),
    Key(
        "irregularity.rms_mm",
        "mm",
        _optional(_positive),
        "rescale the profile to this RMS over the evaluated section",
    ),
    Key("irregularity.seed", "-", _seed, "random phases' seed"),
    Key(
        "irregularity.profile_path",
        "-",
        _path,
        "measured profile (CSV or Parquet with columns x_m, r_m) instead of the spectrum",
    ),
    Key(
        "run.speed_kmh",
        "km/h",
        _positive,
        "constant speed V",
        f"{_LIMIT_SPEED}; {_LIMIT_SPEED_LAYERED} under track.foundation = layered; "
        f"{_LIMIT_SPEED_RECEPTANCE} under track.rail = timoshenko",
    ),
    Key("run.distance_m", "m", _positive, "evaluated section"),
    Key(
        "run.lead_in_m",
        "m",
        _or_auto(_non_negative),
        "distance run before the evaluated section, on which the start transient and the Wb "
        "filter settle; auto: the Wb filter's settling time at the run's speed",
    ),
    Key(
        "run.dt_s",
        "s",
        _or_auto(_positive),
        "time step; auto: the largest step whose error on the effective acceleration stays "
        "within run.accuracy (auto_dt_s)",
        f"{_LIMIT_DT_STABLE}; {_LIMIT_DT_STRIBECK}; {_LIMIT_DT_GREEN}",
    ),
    Key(
        "run.accuracy",
        "-",
        Number(MIN_ACCURACY, MAX_ACCURACY),
        "relative accuracy of the effective acceleration that run.dt_s = auto aims at",
    ),
    Key(
        "run.convolution",
        "-",
        _choice("recursive", "direct", "full"),
        "history sum: recursive (exact head + fitted exponentials), direct (sum cut at the "
        "Green's function's length) or full (every step since the start: O(n^2), for checks)",
        _LIMIT_FULL,
    ),
    Key(
        "run.coupling_tolerance",
        "-",
        Number(0.0, MAX_COUPLING_TOLERANCE),
        "a vehicle with several wheels: the beam's coupling between two of them is dropped "
        "where its weights' sum of magnitudes stays below this share of a wheel's own",
    ),
    Key(
        "run.convolution_tolerance",
        "-",
        Number(MIN_CONVOLUTION_TOLERANCE, MAX_CONVOLUTION_TOLERANCE),
        "largest error of the recursive tail's fit, relative to the largest weight",
    ),
    Key(
        "run.convolution_quadrature",
        "-",
        _choice("trapezoid", "sqrt"),
        "convolution weights: the paper's product trapezoid, or exact for the sqrt(t) start",
    ),
    Key(
        "comfort.wb_weighting",
        "-",
        _choice("en12299", "iso2631"),
        "Wb frequency weighting: en12299 (the railway comfort standard, as railway comfort "
        "codes implement it) or iso2631 (ISO 2631-4 / ISO 8041)",
    ),
]

KEYS: Mapping[str, Key] = MappingProxyType({k.name: k for k in _KEYS})

#: The derived keys (:data:`DERIVED_KEYS`), defined like the others.
DERIVED: Mapping[str, Key] = MappingProxyType(
    {
        "static_friction_kn": Key(
            "static_friction_kn",
            "kN",
            _non_negative,
            "derived: sets vehicle.normal_force_n so that mu_static * N equals it",
            _LIMIT_STATIC_FRICTION,
        ),
    }
)

#: Keys whose value is derived into other keys, not stored.
DERIVED_KEYS = tuple(DERIVED)

# A UIC60 track's railpad, B90 sleeper and ballast per rail seat (railFE's values: 200 MN/m,
# 28 kN s/m; 355 kg a sleeper, half of it a rail's; 40 MN/m, 47 kN s/m), per metre over the
# 0.6 m sleeper spacing; docs/theory/layered.md gives the sources.
_LAYERED_FOUNDATION: Mapping[str, float] = MappingProxyType(
    {
        "track.pad_stiffness_n_per_m2": 200e6 / 0.6,
        "track.pad_damping_ns_per_m2": 28e3 / 0.6,
        "track.sleeper_mass_kg_per_m": 355.0 / 2 / 0.6,
        "track.ballast_stiffness_n_per_m2": 40e6 / 0.6,
        "track.ballast_damping_ns_per_m2": 47e3 / 0.6,
    }
)
# A UIC60 rail's shear stiffness kappa G A = 0.4 x 81 GPa x 76.9 cm^2 (kappa = 0.4 an
# estimate for a rail section, published values 0.34-0.53; G = E/(2 (1 + 0.3))) and rotary
# inertia rho I = 7850 kg/m^3 x 3055 cm^4; docs/theory/layered.md gives the sources.
_TIMOSHENKO_RAIL: Mapping[str, float] = MappingProxyType(
    {
        "track.shear_stiffness_n": 0.4 * 81e9 * 76.9e-4,
        "track.rotary_inertia_kg_m": 7850.0 * 3055e-8,
    }
)
# The keys a track.construction sets: the rail's, the foundation's choice and both
# foundations' values (not track.model, nor the Green's function's tolerance).
_CONSTRUCTION_KEYS = (
    "track.rail",
    *TIMOSHENKO_KEYS,
    "track.bending_stiffness_nm2",
    "track.mass_per_length_kg_per_m",
    "track.foundation",
    *KELVIN_KEYS,
    *LAYERED_KEYS,
)

_PAPER: Mapping[str, Any] = MappingProxyType(
    {
        "vehicle.layout": "eighth",
        # the geometry and bodies of the bogie and wagon layouts (docs/guide/vehicles.md says where
        # each value comes from); the eighth does not use them
        "vehicle.wheelbase_m": 1.8,
        "vehicle.bogie_spacing_m": 9.0,
        "vehicle.bogie_frame_mass_kg": 800.0,
        "vehicle.bogie_pitch_inertia_kg_m2": 420.0,
        "vehicle.carbody_pitch_inertia_kg_m2": 4.8e5,
        "vehicle.carbody_mass_kg": 9350.0,
        "vehicle.wheel_mass_kg": 650.0,
        "vehicle.suspension_stiffness_n_per_m": 2.5e6,
        "vehicle.suspension_damping_ns_per_m": 0.0,
        "vehicle.normal_force_n": 36699.0,
        "vehicle.mu_static": 0.18,
        "vehicle.mu_kinetic": 0.15,
        "vehicle.friction": True,
        "vehicle.friction_law": "constant",
        "vehicle.lenoir_factor": 36699.0 / (9350.0 * GRAVITY_MS2),
        "vehicle.lenoir_base_force_n": 0.0,
        "vehicle.stribeck_velocity_ms": 0.01,
        "vehicle.stribeck_exponent": 2.0,
        "vehicle.contact_stiffness_n_per_m": 1.68e9,
        "contact.law": "linear",
        "vehicle.static_load_n": None,
        "vehicle.preload_n": 0.0,
        "track.model": "beam",
        "track.bending_stiffness_nm2": 6.4e6,
        "track.mass_per_length_kg_per_m": 268.0,
        "track.construction": "paper",
        "track.rail": "euler-bernoulli",
        # the Timoshenko rail's values, used under track.rail = timoshenko only
        **_TIMOSHENKO_RAIL,
        "track.foundation": "kelvin",
        "track.foundation_stiffness_n_per_m2": 70e6,
        "track.foundation_damping_ns_per_m2": 54.821e3,
        # the layered foundation's values, used under track.foundation = layered only
        **_LAYERED_FOUNDATION,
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
        "run.coupling_tolerance": 1e-6,
        "run.convolution_quadrature": "sqrt",
        "run.accuracy": 1e-3,
        "comfort.wb_weighting": "en12299",
    }
)


# The Y25 bogie's wagon, an eighth of it (one wheel), laden and empty, with the load-
# proportional (Lenoir) damper. Where each value comes from (docs/guide/presets.md):
# - laden: the paper's eighth of an 80 t wagon (Mc 9350 kg, Mw 650 kg, ko 2.5 MN/m, kH
#   1.68 GN/m, N 36.699 kN) with the paper's damper read as a pure Lenoir link (the paper
#   preset's lenoir_factor), kappa = N / (Mc g) = 0.400, N_0 = 0;
#   an Eaos on Y25 bogies is 22.4 t tare + 57.5 t payload = 79.9 t (DB Eaos-x 057 data).
# - empty: the same wagon at its tare, 22.4 t / 8 = 2800 kg a wheel, so Mc = 2800 - 650 =
#   2150 kg (Mw unchanged); the Y25's empty-to-laden spring rate ratio 1017/2280 kN/m
#   (Dusza, Golofit-Stawinska & Zboinski 2024, Appl. Sci. 14:4545, Table A1, as quoted;
#   not read at its source) applied to the paper's laden ko; the same link (kappa) and
#   wear plates (mu_s, mu_k), so N = kappa Mc g; kH the Hertz stiffness at the empty
#   load for the laden point's C_H, kH (Q_empty / Q_laden)^(1/3). The constant-force
#   damper (friction_law = constant) keeps the laden N: a fixed force does not know the
#   load.
_EMPTY_MC_KG = 22400.0 / 8 - 650.0


def _y25(
    carbody_mass_kg: float, stiffness_n_per_m: float, contact_stiffness_n_per_m: float
) -> Mapping[str, Any]:
    return MappingProxyType(
        {
            **_PAPER,
            "vehicle.carbody_mass_kg": carbody_mass_kg,
            "vehicle.suspension_stiffness_n_per_m": stiffness_n_per_m,
            "vehicle.contact_stiffness_n_per_m": contact_stiffness_n_per_m,
            "vehicle.friction_law": "lenoir",
        }
    )


# The paper's laden wagon, one side of it (one rail): 80 t on eight wheels, the paper's wheel
# (Mw 650 kg), spring (2.5 MN/m), contact (1.68 GN/m) and damper (constant law) at every
# wheel, on Y25 geometry: wheels 1.8 m apart in a bogie (Y25 wheelbase 1800 mm) and bogie
# pivots 9.0 m apart (DB Eaos-x 057, "Drehzapfenabstand 9.000 mm"). A Y25 frame of 1600 kg
# (as quoted by Dusza et al. 2024; not read at its source) gives 800 kg a side; its pitch
# inertia is an estimate, a 2.5 m bar of 800 kg, 800 * 2.5^2 / 12 = 420 kg m^2. The car body
# takes the rest of the 40 t a side: 40000 - 4 * 650 - 2 * 800 = 35800 kg, so that every
# wheel's spring carries 9350 kg as in the paper's eighth; its pitch inertia, 4.8e5 kg m^2 a
# side, is an estimate (a uniform 70.3 t load over 12.8 m, I = m L^2 / 12 = 9.6e5 kg m^2,
# halved). A Y25 has one suspension stage: the car body rests on the frames' pivots.
_HALF_CARBODY_KG = 40000.0 - 4 * 650.0 - 2 * 800.0
_BOGIE_SHARE_KG = _HALF_CARBODY_KG / 2


def _vehicle(layout: str, carbody_mass_kg: float) -> Mapping[str, Any]:
    return MappingProxyType(
        {**_PAPER, "vehicle.layout": layout, "vehicle.carbody_mass_kg": carbody_mass_kg}
    )


#: The track keys' values of each ``track.construction``: the paper's track, and a
#: ballasted UIC60 track, the rail alone as the beam (EI 210 GPa x 3055 cm^4 = 6.4155 MN m^2,
#: 60.4 kg/m; railFE's UIC60) on the layered foundation (docs/theory/layered.md).
CONSTRUCTIONS: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {
        "paper": MappingProxyType(
            {key: _PAPER[key] for key in _PAPER if key in _CONSTRUCTION_KEYS}
        ),
        "uic60-ballasted": MappingProxyType(
            {
                **{key: _PAPER[key] for key in _PAPER if key in _CONSTRUCTION_KEYS},
                "track.rail": "timoshenko",
                "track.foundation": "layered",
                "track.bending_stiffness_nm2": 210e9 * 3055e-8,
                "track.mass_per_length_kg_per_m": 60.4,
                **_LAYERED_FOUNDATION,
            }
        ),
    }
)


PRESETS: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {
        "paper": _PAPER,
        "y25-laden": _y25(9350.0, 2.5e6, 1.68e9),
        "y25-empty": _y25(
            _EMPTY_MC_KG,
            2.5e6 * 1017.0 / 2280.0,
            1.68e9 * ((_EMPTY_MC_KG + 650.0) / (9350.0 + 650.0)) ** (1.0 / 3.0),
        ),
        "bogie": _vehicle("bogie", _BOGIE_SHARE_KG),
        "wagon": _vehicle("wagon", _HALF_CARBODY_KG),
    }
)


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
    def static_normal_force_n(self) -> float:
        """The friction element's normal force at the static load (N):
        ``vehicle.normal_force_n``, or under the Lenoir law N_0 + kappa (Mc g + preload)."""
        if self["vehicle.friction_law"] == "lenoir":
            return (
                self["vehicle.lenoir_base_force_n"]
                + self["vehicle.lenoir_factor"] * self.spring_static_force_n
            )
        return self["vehicle.normal_force_n"]

    @property
    def static_friction_n(self) -> float:
        """Static friction force at the static load, mu_s N (N); 0 without friction."""
        if not self["vehicle.friction"]:
            return 0.0
        return self["vehicle.mu_static"] * self.static_normal_force_n

    @property
    def kinetic_friction_n(self) -> float:
        """Kinetic friction force at the static load, mu_k N (N); 0 without friction."""
        if not self["vehicle.friction"]:
            return 0.0
        return self["vehicle.mu_kinetic"] * self.static_normal_force_n

    @property
    def static_load_n(self) -> float:
        """Static wheel load Qo (N): the weight of car body and wheel plus the preload."""
        return static_load_of(self._values)

    @property
    def spring_static_force_n(self) -> float:
        """A suspension spring's static force (N): the weight it carries plus the preload
        (:func:`spring_static_force_of`)."""
        return spring_static_force_of(self._values)

    @property
    def lenoir_slopes_n_per_m(self) -> tuple[float, float]:
        """(dFs/dzr, dFk/dzr) in N/m: mu_s kappa ko and mu_k kappa ko under the Lenoir law
        (N = N_static + kappa ko zr, zr = zc - zw), zeros otherwise."""
        if not self["vehicle.friction"] or self["vehicle.friction_law"] != "lenoir":
            return 0.0, 0.0
        dn = self["vehicle.lenoir_factor"] * self["vehicle.suspension_stiffness_n_per_m"]
        return self["vehicle.mu_static"] * dn, self["vehicle.mu_kinetic"] * dn

    @property
    def irregularity_amplitude_m_rad(self) -> float:
        from .standards import LEVEL_AMPLITUDES_M_RAD

        a = self["irregularity.amplitude_m_rad"]
        return a if a is not None else LEVEL_AMPLITUDES_M_RAD[self["irregularity.level"]]

    @property
    def lead_in_m(self) -> float:
        """The lead-in in m: ``run.lead_in_m``, or for ``auto`` the distance covered in the
        Wb filter's settling time (:func:`frictionride.standards.wb_settling_s`, 3.89 s)."""
        lead = self["run.lead_in_m"]
        if lead == "auto":
            from .standards import wb_settling_s

            return self.speed_ms * wb_settling_s(self["comfort.wb_weighting"])
        return lead

    @property
    def total_length_m(self) -> float:
        return self.lead_in_m + self["run.distance_m"]

    @property
    def dt_s(self) -> float:
        """The time step in s: ``run.dt_s``, or for ``auto`` the step
        :func:`auto_dt_s` chooses for ``run.accuracy``."""
        return time_step_s(self._values)


def parse_assignment(text: str) -> tuple[str, str]:
    """Split ``KEY=VALUE`` (the CLI's ``--set``). The key is kept as typed, so that a stray
    space is an unknown key rather than silently dropped; the value's surrounding spaces go."""
    if "=" not in text:
        raise ParameterError("--set", text, "must be KEY=VALUE")
    key, value = text.split("=", 1)
    if not key.strip():
        raise ParameterError("--set", text, "must be KEY=VALUE; the key is empty")
    return key, value.strip()


def resolve(
    preset: str | Mapping[str, Any] = "paper", overrides: Mapping[str, Any] | None = None
) -> Parameters:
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
    if "track.construction" in overrides:
        # the construction's track values over the preset's; single keys still override
        raw = overrides["track.construction"]
        name = KEYS["track.construction"].parse("track.construction", raw)
        base.update(CONSTRUCTIONS[name])
        base["track.construction"] = name
    foundation = overrides.get("track.foundation", base.get("track.foundation", "kelvin"))
    if str(foundation).strip().lower() == "layered":
        for key in KELVIN_KEYS:
            if key in overrides:
                raise ParameterError(
                    key,
                    overrides[key],
                    "is the Kelvin foundation's, not given with track.foundation = layered: "
                    f"set the layered foundation's keys ({', '.join(LAYERED_KEYS)})",
                )
    if "static_friction_kn" in overrides and "vehicle.normal_force_n" in overrides:
        raise ParameterError(
            "static_friction_kn",
            overrides["static_friction_kn"],
            f"must be given {_STATIC_FRICTION_ALONE}",
        )

    values = {}
    for name, key in KEYS.items():
        raw = overrides.get(name, base.get(name))
        values[name] = key.parse(name, raw)

    if "static_friction_kn" in overrides:
        raw = overrides["static_friction_kn"]
        fs_kn = DERIVED["static_friction_kn"].parse("static_friction_kn", raw)
        mu_s = values["vehicle.mu_static"]
        if mu_s <= 0:
            raise ParameterError("static_friction_kn", raw, _STATIC_FRICTION_MU)
        if values["vehicle.friction_law"] == "lenoir":
            if "vehicle.lenoir_factor" in overrides:
                raise ParameterError(
                    "static_friction_kn", raw, f"must be given {_STATIC_FRICTION_LENOIR}"
                )
            spring_n = Parameters(values).spring_static_force_n
            excess_n = fs_kn * 1e3 / mu_s - values["vehicle.lenoir_base_force_n"]
            if excess_n < 0:
                raise ParameterError(
                    "static_friction_kn",
                    raw,
                    f"must be >= mu_s vehicle.lenoir_base_force_n = "
                    f"{mu_s * values['vehicle.lenoir_base_force_n'] / 1e3:.6g} kN under "
                    "friction_law = lenoir (the link cannot lower the normal force below N_0)",
                )
            values["vehicle.lenoir_factor"] = KEYS["vehicle.lenoir_factor"].parse(
                "vehicle.lenoir_factor", excess_n / spring_n
            )
        else:
            values["vehicle.normal_force_n"] = fs_kn * 1e3 / mu_s

    _check_consistency(values)
    return Parameters(values)


# --------------------------------------------------------------------------------------------
# Rules that need more than one key. Each is written here once; the track and irregularity
# modules call these same functions for their own public entry points, so a value that
# passes resolve() passes them, and a grid point that passes planning runs.


# More samples than this is a dt far below anything the model needs (and gigabytes of memory).
MAX_GREEN_SAMPLES = 50_000_000


def critical_speed_ms(
    bending_stiffness_nm2: float,
    mass_per_length_kg_per_m: float,
    foundation_stiffness_n_per_m2: float,
) -> float:
    """Critical speed of the undamped beam on its foundation, (4 k EI / m^2)^(1/4), in m/s."""
    return float(
        (4.0 * foundation_stiffness_n_per_m2 * bending_stiffness_nm2 / mass_per_length_kg_per_m**2)
        ** 0.25
    )


def chirp_end_s(
    bending_stiffness_nm2: float,
    mass_per_length_kg_per_m: float,
    foundation_stiffness_n_per_m2: float,
    foundation_damping_ns_per_m2: float,
    offset_m: float,
) -> float:
    """When the beam's response at ``offset_m`` from an impulse has passed its chirp, s: the
    bending waves arrive fastest first, a wave of angular frequency omega at the group
    velocity 2 sqrt(a omega) (a = sqrt(EI/m)), down to the foundation's cut-on frequency
    omega_0 = sqrt(k/m - sigma^2), below which they no longer propagate; the slowest arrives
    at |d| / (2 sqrt(a omega_0)). Before it the response chirps (phase d^2 / (4 a t)) and
    after it rings down at about omega_0, which a few exponentials follow."""
    ei, m = bending_stiffness_nm2, mass_per_length_kg_per_m
    sigma = foundation_damping_ns_per_m2 / (2.0 * m)
    omega0 = math.sqrt(max(foundation_stiffness_n_per_m2 / m - sigma * sigma, 0.0))
    if omega0 == 0.0:
        return math.inf
    return abs(offset_m) / (2.0 * math.sqrt(math.sqrt(ei / m) * omega0))


def decay_rate_per_s(mass_per_length_kg_per_m: float, foundation_damping_ns_per_m2: float) -> float:
    """Decay rate sigma = c/(2m), in 1/s, shared by every wavenumber of the beam."""
    return float(foundation_damping_ns_per_m2 / (2.0 * mass_per_length_kg_per_m))


def truncation_time_s(sigma: float, tolerance: float) -> float:
    """Where the envelope exp(-sigma t) of the Green's function falls to ``tolerance`` (s)."""
    return math.log(1.0 / tolerance) / sigma


def check_track(ei, m, k, c, speed_ms) -> tuple[float, float, float, float, float]:
    """The beam on its foundation, and a speed on it, that the Green's function can take:
    EI, m, k > 0; 0 < c < 2 sqrt(k m) (without damping g never decays and cannot be cut; an
    overdamped foundation's long waves decay slower than exp(-c t/2m), which the cut relies
    on); 0 <= V < the critical speed. Returns the values as floats (EI, m, k, c, V in m/s)."""
    ei, m, k = (
        _positive(key, value)
        for key, value in (
            ("track.bending_stiffness_nm2", ei),
            ("track.mass_per_length_kg_per_m", m),
            ("track.foundation_stiffness_n_per_m2", k),
        )
    )
    c = _finite("track.foundation_damping_ns_per_m2", c)
    c_crit = critical_damping_ns_per_m2(k, m)
    if not 0.0 < c < c_crit:
        raise ParameterError(
            "track.foundation_damping_ns_per_m2",
            c,
            f"must be {_LIMIT_DAMPING}, here 2 sqrt(k m) = {c_crit:.6g} N s/m^2 (without "
            "damping the Green's function never decays and cannot be cut; an overdamped "
            "foundation is not supported); track.model = rigid takes no track",
        )
    try:
        v = float(speed_ms)
    except (TypeError, ValueError):
        raise ParameterError("run.speed_kmh", speed_ms, "must be a number") from None
    v_cr = critical_speed_ms(ei, m, k)
    if not 0.0 <= v < v_cr:
        # V = 0 is the track's own (the fixed-point Green's function); a run needs V > 0
        raise ParameterError(
            "run.speed_kmh",
            v * 3.6,
            f"must be {'>= 0 and ' if v < 0 else ''}{_LIMIT_SPEED}, here {v_cr * 3.6:.2f} km/h",
        )
    return ei, m, k, c, v


# The layered foundation (frictionride.layered): the rail (EI, m) on the pads (kp, cp), a
# sleeper layer (ms), the ballast (kb, cb). Its rules rest on the per-wavenumber system
# M q'' + C q' + K(b) q = 0 of the rail's and the sleepers' deflection (docs/theory/layered.md).

#: Wavenumbers (1/m) over which the layered track's modes are searched, log-spaced; the
#: extremes are far beyond any wave the model excites (63 km and 0.6 mm).
_WAVENUMBERS = (1e-4, 1e4, 4001)


def _wavenumbers() -> np.ndarray:
    lo, hi, n = _WAVENUMBERS
    return np.geomspace(lo, hi, n)


def layered_branches_rad_s(ei, m, kp, ms, kb, b):
    """The undamped layered track's two angular frequencies (rad/s) at wavenumbers ``b``:
    the roots w^2 of m ms w^4 - ((EI b^4 + kp) ms + (kp + kb) m) w^2 + (EI b^4 + kp)(kp + kb)
    - kp^2 = 0, the lower one in the stable form 2C / (-B + sqrt(B^2 - 4AC))."""
    b = np.asarray(b, dtype=np.float64)
    k00 = ei * b**4 + kp
    qa = m * ms
    qb = -(k00 * ms + (kp + kb) * m)
    qc = k00 * (kp + kb) - kp * kp
    disc = np.sqrt(np.maximum(qb * qb - 4.0 * qa * qc, 0.0))
    return np.sqrt(2.0 * qc / (-qb + disc)), np.sqrt((-qb + disc) / (2.0 * qa))


def _phase_velocity_minima(branches) -> list[float]:
    """Each local minimum over the wavenumber of each branch's phase velocity w(b)/b, m/s:
    ``branches(b)`` gives the angular frequencies, one row per branch; found on the search
    grid, then refined by golden section within its bracket."""
    b = _wavenumbers()

    def velocity(branch, x):
        return float(np.asarray(branches(np.array([x])))[branch, 0]) / x

    speeds = []
    for branch, w in enumerate(np.asarray(branches(b))):
        vel = w / b
        for i in np.nonzero((vel[1:-1] < vel[:-2]) & (vel[1:-1] < vel[2:]))[0] + 1:
            lo, hi = float(b[i - 1]), float(b[i + 1])
            for _ in range(60):
                x1, x2 = hi - 0.6180339887 * (hi - lo), lo + 0.6180339887 * (hi - lo)
                if velocity(branch, x1) < velocity(branch, x2):
                    hi = x2
                else:
                    lo = x1
            speeds.append(velocity(branch, 0.5 * (lo + hi)))
    return speeds


# Both searches below are pure functions of the track's values, each some milliseconds: a
# sweep resolves every grid point (the same track), so they are remembered.
@functools.lru_cache(maxsize=256)
def layered_critical_speeds_ms(ei, m, kp, ms, kb) -> tuple[float, ...]:
    """The layered track's critical speeds, m/s, ascending: each local minimum over b of a
    branch's undamped phase velocity w(b)/b, where a load moving at that speed meets the
    wave it excites at its own group velocity. The lower branch's phase velocity falls with
    no minimum towards 0 at short waves (they tend to the sleepers' own frequency
    sqrt((kp + kb)/ms), in which the rail barely moves); it gives none."""
    speeds = _phase_velocity_minima(lambda b: layered_branches_rad_s(ei, m, kp, ms, kb, b))
    return tuple(sorted(speeds))


@functools.lru_cache(maxsize=256)
def layered_decay_rate_per_s(ei, m, kp, cp, ms, kb, cb) -> float:
    """The slowest decay rate over the wavenumbers of the layered track's modes, 1/s: the
    least -Re(lambda) of the eigenvalues of its state matrix at b = 0 and over the search
    range, refined about the grid's minimum. The Green's function is cut where exp(-rate t)
    falls to ``track.green_tolerance``, as the Kelvin track's at its one rate c/(2m)."""
    from . import arithmetic

    def rates(b):
        n = b.size
        a = np.zeros((n, 4, 4))
        a[:, 0, 2] = a[:, 1, 3] = 1.0
        a[:, 2, 0] = -(ei * b**4 + kp) / m
        a[:, 2, 1] = kp / m
        a[:, 2, 2] = -cp / m
        a[:, 2, 3] = cp / m
        a[:, 3, 0] = kp / ms
        a[:, 3, 1] = -(kp + kb) / ms
        a[:, 3, 2] = cp / ms
        a[:, 3, 3] = -(cp + cb) / ms
        return -np.max(arithmetic.eigvals(a).real, axis=1)

    return _slowest_over_wavenumbers(rates)


def _slowest_over_wavenumbers(rates) -> float:
    """The least of ``rates(b)`` (1/s, one per wavenumber) over b = 0 and the search grid,
    refined on 401 points between the grid's neighbours of its least."""
    b = np.concatenate([[0.0], _wavenumbers()])
    r = rates(b)
    i = int(np.argmin(r))
    fine = np.linspace(b[max(i - 1, 0)], b[min(i + 1, b.size - 1)], 401)
    return float(min(r[i], np.min(rates(fine))))


def layered_long_wave_kelvin(ei, m, kp, cp, ms, kb, cb) -> tuple[float, float, float, float]:
    """(EI, m, k, c) of the Kelvin track the layered one is at long waves and low
    frequency: rail and sleepers moving together (mass m + ms) on the pads and ballast in
    series, k = kp kb/(kp + kb), with their low-frequency series damping
    c = (cp kb^2 + cb kp^2)/(kp + kb)^2."""
    total = kp + kb
    return ei, m + ms, kp * kb / total, (cp * kb**2 + cb * kp**2) / total**2


def layered_values(v: Mapping[str, Any]) -> tuple[float, ...]:
    """(EI, m, kp, cp, ms, kb, cb) of a parameter set's layered track, SI."""
    return (
        v["track.bending_stiffness_nm2"],
        v["track.mass_per_length_kg_per_m"],
        v["track.pad_stiffness_n_per_m2"],
        v["track.pad_damping_ns_per_m2"],
        v["track.sleeper_mass_kg_per_m"],
        v["track.ballast_stiffness_n_per_m2"],
        v["track.ballast_damping_ns_per_m2"],
    )


def check_layered(values, speed_ms) -> None:
    """A speed the layered track's Green's function can take: 0 <= V < its lowest critical
    speed (:func:`layered_critical_speeds_ms`). Its dampings are > 0 by their keys' rules:
    then every mode decays and no pole of the receptance lies on the real wavenumber axis."""
    ei, m, kp, _, ms, kb, _ = values
    speeds = layered_critical_speeds_ms(ei, m, kp, ms, kb)
    _below_critical(speed_ms, speeds, _LIMIT_SPEED_LAYERED, "the layered track's critical speeds")


def _below_critical(speed_ms, speeds, limit: str, what: str) -> None:
    """Refuses a speed outside 0 <= V < the least of ``speeds`` (m/s), naming them all."""
    v = float(speed_ms)
    if not 0.0 <= v < (speeds[0] if speeds else math.inf):
        raise ParameterError(
            "run.speed_kmh",
            v * 3.6,
            f"must be {'>= 0 and ' if v < 0 else ''}{limit}, here "
            + ", ".join(f"{s * 3.6:.2f}" for s in speeds)
            + f" km/h ({what})",
        )


# The Timoshenko rail (frictionride.layered): per wavenumber b the rail's deflection W, its
# sections' rotation as Phi = i Psi and (layered) the sleepers' U obey the real symmetric
# M q'' + C q' + K(b) q = 0 (docs/theory/layered.md). A track is given to these rules as
# the 9 values (EI, m, kp, cp, ms, kb, cb, kGA, rho I) of frictionride.layered.LayeredTrack:
# kb = inf for the Kelvin foundation (k, c) = (kp, cp), kGA = inf for the Euler-Bernoulli
# rail.


def uses_receptance(v: Mapping[str, Any]) -> bool:
    """Whether a parameter set's Green's function comes from its moving receptance
    (:mod:`frictionride.layered`): a beam track on the layered foundation or with the
    Timoshenko rail; the paper's Euler-Bernoulli beam on a Kelvin foundation has its own
    closed form (:mod:`frictionride.track`)."""
    return v["track.model"] == "beam" and (
        v.get("track.foundation", "kelvin") == "layered"
        or v.get("track.rail", "euler-bernoulli") == "timoshenko"
    )


def track_values(v: Mapping[str, Any]) -> tuple[float, ...]:
    """The 9 values (EI, m, kp, cp, ms, kb, cb, kGA, rho I) of a parameter set's track, SI,
    as :class:`frictionride.layered.LayeredTrack` takes them."""
    if v.get("track.foundation", "kelvin") == "layered":
        base = layered_values(v)
    else:
        base = (
            v["track.bending_stiffness_nm2"],
            v["track.mass_per_length_kg_per_m"],
            v["track.foundation_stiffness_n_per_m2"],
            v["track.foundation_damping_ns_per_m2"],
            0.0,
            math.inf,
            0.0,
        )
    if v.get("track.rail", "euler-bernoulli") == "timoshenko":
        return (*base, v["track.shear_stiffness_n"], v["track.rotary_inertia_kg_m"])
    return (*base, math.inf, 0.0)


def _timoshenko_matrices(values, b):
    """(M, C, K(b)) of the Timoshenko rail's system, one K per wavenumber."""
    ei, m, kp, cp, ms, kb, cb, kga, rho_i = values
    b = np.asarray(b, dtype=np.float64)
    sleepers = math.isfinite(kb)
    n = 3 if sleepers else 2
    mass = np.diag([m, rho_i, ms][:n])
    damp = np.zeros((n, n))
    damp[0, 0] = cp
    stiff = np.zeros((b.size, n, n))
    stiff[:, 0, 0] = kga * b * b + kp
    stiff[:, 0, 1] = stiff[:, 1, 0] = kga * b
    stiff[:, 1, 1] = ei * b * b + kga
    if sleepers:
        damp[0, 2] = damp[2, 0] = -cp
        damp[2, 2] = cp + cb
        stiff[:, 0, 2] = stiff[:, 2, 0] = -kp
        stiff[:, 2, 2] = kp + kb
    return mass, damp, stiff


def timoshenko_branches_rad_s(values, b) -> np.ndarray:
    """The undamped Timoshenko track's angular frequencies (rad/s) at wavenumbers ``b``,
    shape (branches, b.size), ascending: the square roots of the eigenvalues of M^-1 K(b)."""
    from . import arithmetic

    mass, _, stiff = _timoshenko_matrices(values, b)
    lam = arithmetic.eigvals(stiff / np.diag(mass)[None, :, None]).real
    return np.sqrt(np.maximum(np.sort(lam, axis=1), 0.0)).T


@functools.lru_cache(maxsize=256)
def timoshenko_critical_speeds_ms(values) -> tuple[float, ...]:
    """The Timoshenko track's critical speeds, m/s, ascending: each local minimum over b
    of a branch's undamped phase velocity, refined by golden section, and the rail's two
    wave speeds, shear sqrt(kGA/m) and bending sqrt(EI/rho I), which the branches' phase
    velocities approach at short waves (a load that fast outruns the wave)."""
    ei, m, *_, kga, rho_i = values
    speeds = [math.sqrt(kga / m), math.sqrt(ei / rho_i)]
    speeds += _phase_velocity_minima(lambda b: timoshenko_branches_rad_s(values, b))
    return tuple(sorted(speeds))


@functools.lru_cache(maxsize=256)
def timoshenko_decay_rate_per_s(values) -> float:
    """The slowest decay rate over the wavenumbers of the Timoshenko track's modes, 1/s,
    leaving out at each wavenumber the rotation's pair: the one whose motion carries the
    largest share of its kinetic energy in the sections' rotation (rho I |Phi|^2 against
    m |W|^2 + rho I |Phi|^2 + ms |U|^2). No damping acts on the rotation, so at long waves,
    where its frequency tends to the shear cut-on sqrt(kGA/rho I), it rings undamped with a
    deflection that falls as b^2. Its share of the Green's function beyond the cut is
    measured in each one (:attr:`frictionride.layered.LayeredGreenFunction.ringing`), not
    bounded by this rate."""
    from . import arithmetic

    def rates(b):
        mass, damp, stiff = _timoshenko_matrices(values, b)
        n = mass.shape[0]
        inv = 1.0 / np.diag(mass)
        a = np.zeros((b.size, 2 * n, 2 * n))
        a[:, :n, n:] = np.eye(n)
        a[:, n:, :n] = -stiff * inv[None, :, None]
        a[:, n:, n:] = -damp * inv[:, None]
        lam, vec = arithmetic.eig(a)
        energy = np.abs(vec[:, :n, :]) ** 2 * np.diag(mass)[None, :, None]
        share = energy[:, 1, :] / np.sum(energy, axis=1)  # the rotation's, per mode
        order = np.argsort(share, axis=1, kind="stable")
        kept = np.take_along_axis(lam, order[:, :-2], axis=1)  # the rotation pair dropped
        return -np.max(kept.real, axis=1)

    return _slowest_over_wavenumbers(rates)


def receptance_critical_speeds_ms(values) -> tuple[float, ...]:
    """The critical speeds of a receptance track's 9 values, m/s, ascending."""
    ei, m, kp, _, ms, kb, _, kga, _ = values
    if math.isfinite(kga):
        return timoshenko_critical_speeds_ms(tuple(values))
    return layered_critical_speeds_ms(ei, m, kp, ms, kb)


def receptance_decay_rate_per_s(values) -> float:
    """The decay rate a receptance track's Green's function is cut by, 1/s."""
    if math.isfinite(values[7]):
        return timoshenko_decay_rate_per_s(tuple(values))
    return layered_decay_rate_per_s(*values[:7])


def check_receptance(values, speed_ms) -> None:
    """A speed a receptance track's Green's function can take: 0 <= V < its lowest
    critical speed (:func:`receptance_critical_speeds_ms`)."""
    if not math.isfinite(values[7]):
        check_layered(values[:7], speed_ms)
        return
    _below_critical(
        speed_ms,
        receptance_critical_speeds_ms(values),
        _LIMIT_SPEED_RECEPTANCE,
        "the Timoshenko track's critical speeds and wave speeds",
    )


def track_decay_rate_per_s(v: Mapping[str, Any]) -> float:
    """The decay rate the Green's function is cut by, 1/s: c/(2m) on the Kelvin
    foundation, the slowest mode's on the layered one or under the Timoshenko rail."""
    if uses_receptance(v):
        return receptance_decay_rate_per_s(track_values(v))
    return decay_rate_per_s(
        v["track.mass_per_length_kg_per_m"], v["track.foundation_damping_ns_per_m2"]
    )


def critical_damping_ns_per_m2(k: float, m: float) -> float:
    """2 sqrt(k m) in N s/m^2: the foundation damping a beam track must stay below."""
    return 2.0 * math.sqrt(k * m)


def green_samples(
    c: float, m: float, dt_s: float, tolerance: float, *, rate_per_s: float | None = None
) -> int:
    """Samples of the Green's function cut where its envelope exp(-c t/2m) (or
    exp(-rate_per_s t)) falls to ``tolerance``, at step ``dt_s``; refuses a tolerance outside
    (0, 1e-2] and more samples than the track module can hold."""
    _positive("run.dt_s", dt_s)
    tol = _GREEN_TOLERANCE("track.green_tolerance", tolerance)
    t_cut = truncation_time_s(c / (2.0 * m) if rate_per_s is None else rate_per_s, tol)
    steps = t_cut / dt_s  # inf for a subnormal dt: compared before it is made an integer
    if not steps + 2 <= MAX_GREEN_SAMPLES:
        raise ParameterError(
            "run.dt_s",
            dt_s,
            f"must be {_LIMIT_DT_GREEN}: it gives {steps + 2:.4g} samples "
            f"(cut at {t_cut:.4g} s, {MAX_GREEN_SAMPLES} allowed); use a "
            "larger run.dt_s or track.green_tolerance",
        )
    return math.ceil(steps) + 2


def check_band(wavelength_min_m: float, wavelength_max_m: float, length_m: float) -> None:
    """A synthesis band the irregularity module can make over ``length_m``:
    0 < wavelength_min < wavelength_max <= the synthesis period, on a grid it can hold."""
    from .standards import MAX_SYNTHESIS_SAMPLES, synthesis_grid

    wmin = _positive("irregularity.wavelength_min_m", wavelength_min_m)
    wmax = _positive("irregularity.wavelength_max_m", wavelength_max_m)
    length = _positive("length_m", length_m)
    if wmin >= wmax:
        raise ParameterError(
            "irregularity.wavelength_min_m",
            wmin,
            f"must be < irregularity.wavelength_max_m = {wmax!r} m",
        )
    period_m, step_m = synthesis_grid(length, wmin)
    if wmax > period_m:
        raise ParameterError(
            "irregularity.wavelength_max_m",
            wmax,
            f"must be {_LIMIT_WAVELENGTH_MAX}, here {period_m:g} m",
        )
    # a subnormal wavelength halves the step to 0: compared as a float, an infinite grid
    samples = period_m / step_m if step_m > 0 else math.inf
    if not samples <= MAX_SYNTHESIS_SAMPLES + 0.5:  # round(samples) > MAX_SYNTHESIS_SAMPLES
        raise ParameterError(
            "irregularity.wavelength_min_m",
            wmin,
            f"must be {_LIMIT_WAVELENGTH_MIN}: with a run of {length:g} m the synthesis grid "
            f"(period {period_m:g} m, step {step_m:g} m) would need {samples:.0f} > "
            f"{MAX_SYNTHESIS_SAMPLES} samples; use a longer shortest wavelength or a shorter run",
        )


def check_seed(value) -> int:
    """An irregularity seed: an integer from 0 to :data:`MAX_SEED`."""
    return _seed("irregularity.seed", value)


def check_amplitude(value) -> float:
    """An ORE B176 coefficient A (m rad): finite and > 0."""
    return _positive("irregularity.amplitude_m_rad", value)


def _total_length_m(v: Mapping[str, Any]) -> float:
    return Parameters(v).total_length_m


def sprung_mass_per_wheel_kg(v: Mapping[str, Any]) -> float:
    """The mass each wheel's spring carries, kg: Mc on the eighth; the car body's share and
    the frame over the bogie's two wheels; the car body's half and two frames over the
    wagon's four (the layouts are symmetric, so every wheel carries the same)."""
    layout = v.get("vehicle.layout", "eighth")
    mc = v["vehicle.carbody_mass_kg"]
    if layout == "eighth":
        return mc
    mf = v["vehicle.bogie_frame_mass_kg"]
    if layout == "bogie":
        return (mc + mf) / 2.0
    return (mc + 2.0 * mf) / 4.0


def spring_static_force_of(v: Mapping[str, Any]) -> float:
    """A suspension spring's static force, N: the sprung mass it carries times g, plus the
    preload (:func:`sprung_mass_per_wheel_kg`)."""
    return sprung_mass_per_wheel_kg(v) * GRAVITY_MS2 + v["vehicle.preload_n"]


def static_load_of(v: Mapping[str, Any]) -> float:
    """A wheel's static load, N: its spring's static force plus its own weight; (Mc + Mw) g +
    preload on the eighth."""
    if v.get("vehicle.layout", "eighth") == "eighth":
        return (v["vehicle.carbody_mass_kg"] + v["vehicle.wheel_mass_kg"]) * GRAVITY_MS2 + v[
            "vehicle.preload_n"
        ]
    return spring_static_force_of(v) + v["vehicle.wheel_mass_kg"] * GRAVITY_MS2


def _check_consistency(v: Mapping[str, Any]) -> None:
    given = v["vehicle.static_load_n"]
    if given is not None and not math.isclose(given, static_load_of(v), rel_tol=1e-9):
        raise ParameterError(
            "vehicle.static_load_n",
            given,
            f"must be {_LIMIT_STATIC_LOAD}, here {static_load_of(v):.12g} N; leave it unset "
            "to derive it from the masses, or set vehicle.preload_n for a static load beyond "
            "their weight",
        )

    if v["vehicle.layout"] == "wagon" and v["vehicle.wheelbase_m"] >= v["vehicle.bogie_spacing_m"]:
        raise ParameterError(
            "vehicle.wheelbase_m",
            v["vehicle.wheelbase_m"],
            f"must be < vehicle.bogie_spacing_m = {v['vehicle.bogie_spacing_m']}"
            " m on the wagon (the bogies' wheels would overlap)",
        )
    if v["vehicle.mu_kinetic"] > v["vehicle.mu_static"]:
        raise ParameterError(
            "vehicle.mu_kinetic",
            v["vehicle.mu_kinetic"],
            f"must be {_LIMIT_MU_KINETIC} = {v['vehicle.mu_static']}",
        )
    speed_ms = v["run.speed_kmh"] / 3.6
    receptance = uses_receptance(v)
    if v["track.model"] == "beam":
        ei, m, k, c = (
            v["track.bending_stiffness_nm2"],
            v["track.mass_per_length_kg_per_m"],
            v["track.foundation_stiffness_n_per_m2"],
            v["track.foundation_damping_ns_per_m2"],
        )
        if receptance:
            if v["track.foundation"] == "kelvin":  # the Timoshenko rail on it: its rules
                check_track(ei, m, k, c, 0.0)
            check_receptance(track_values(v), speed_ms)
        else:
            check_track(ei, m, k, c, speed_ms)
    dt = time_step_s(v)
    if v["track.model"] == "beam":
        rate = track_decay_rate_per_s(v) if receptance else None
        green_samples(c, m, dt, v["track.green_tolerance"], rate_per_s=rate)
        if v["run.convolution"] == "full":
            # sampled over the whole run (simulation.green_for)
            steps = _total_length_m(v) / (speed_ms * dt)
            if steps + 4 > MAX_GREEN_SAMPLES:
                raise ParameterError(
                    "run.convolution",
                    "full",
                    f"needs the Green's function over the whole run, {steps:.0f} steps "
                    f"({_LIMIT_FULL}, {MAX_GREEN_SAMPLES} here): use recursive or direct",
                )
    if v["irregularity.profile_path"] is None:
        check_band(
            v["irregularity.wavelength_min_m"],
            v["irregularity.wavelength_max_m"],
            _total_length_m(v),
        )
    stable, stribeck = dt_limits_s(v)
    if dt > stable:
        raise ParameterError(
            "run.dt_s", v["run.dt_s"], f"must be {_LIMIT_DT_STABLE}, here {stable:.6g} s"
        )
    if dt > stribeck:
        raise ParameterError(
            "run.dt_s",
            v["run.dt_s"],
            f"must be {_LIMIT_DT_STRIBECK}, here {stribeck:.6g} s (with "
            f"vehicle.stribeck_velocity_ms = {v['vehicle.stribeck_velocity_ms']!r}"
            "; a larger v_s or a smaller run.dt_s resolves it)",
        )


def _paper_limits() -> dict[str, str]:
    """The limits that need other keys, as numbers for the paper preset (the functions the
    rules call)."""
    v = resolve("paper")
    ei, m, k = (
        v["track.bending_stiffness_nm2"],
        v["track.mass_per_length_kg_per_m"],
        v["track.foundation_stiffness_n_per_m2"],
    )
    uic60 = resolve("paper", {"track.construction": "uic60-ballasted"})
    layered_kmh = ", ".join(
        f"{s * 3.6:.2f}" for s in receptance_critical_speeds_ms(track_values(uic60))
    )
    return {
        "run.speed_kmh": f"{critical_speed_ms(ei, m, k) * 3.6:.2f} km/h; on track.construction "
        f"= uic60-ballasted: {layered_kmh} km/h",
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
        rows.append(
            {
                "key": name,
                "unit": key.unit,
                "paper_value": value,
                "allowed": allowed,
                "doc": key.doc,
            }
        )
    return rows


def _plain(value: Any) -> str:
    if value is None or isinstance(value, bool):
        return str(value).lower()
    return str(value)


def describe_keys() -> str:
    """A table of every key, one line each: unit, paper value, what it accepts, meaning
    (for ``frictionride keys``)."""
    return "\n".join(
        f"{row['key']:38s} [{row['unit']}] paper={_plain(row['paper_value'])}  "
        f"allowed: {row['allowed']}  -- {row['doc']}"
        for row in keys_table()
    )


# --------------------------------------------------------------------------------------------
# A sweep's points, validated by parts. A grid point is (group values, vehicle values): the
# keys of frictionride.spec.is_vehicle_key, and the rest. Every rule above reads one side only,
# but for the time step's stability limit, which reads run.dt_s and the vehicle's stiffnesses
# and wheel mass: a sweep resolves each group with one vehicle and each vehicle with one group,
# and checks this one coupling between every pair (tests/test_sweep.py compares the result with
# resolving every point).


def stribeck_slope_factor(exponent: float) -> float:
    """max over x >= 0 of |d/dx exp(-x^delta)| = delta x^(delta-1) exp(-x^delta), delta >= 1
    (1 at x = 0 for delta = 1; at x^delta = (delta - 1)/delta otherwise)."""
    if exponent == 1.0:
        return 1.0
    y = (exponent - 1.0) / exponent
    return exponent * y ** ((exponent - 1.0) / exponent) * math.exp(-y)


def dt_limit_s(v: Mapping[str, Any]) -> float:
    """The largest time step of a vehicle, s: the smaller of :func:`dt_limits_s`."""
    return min(dt_limits_s(v))


def dt_limits_s(v: Mapping[str, Any]) -> tuple[float, float]:
    """(stable, stribeck): the largest time steps of a vehicle, s, for the explicit step's
    stability, STABILITY_LIMIT / sqrt((kH + ko)/Mw), and under the Stribeck law for the
    falling friction's resolution, mu v_s / ((Fs - Fk) max|e'|) (inf otherwise): the slip
    step's equation for v_rel then stays monotone (its derivative >= 1/2), so that it has
    one solution, which Newton finds."""
    omega_max = math.sqrt(
        (v["vehicle.contact_stiffness_n_per_m"] + v["vehicle.suspension_stiffness_n_per_m"])
        / v["vehicle.wheel_mass_kg"]
    )
    stable = STABILITY_LIMIT / omega_max
    limit = math.inf
    if v["vehicle.friction"] and v["vehicle.friction_law"] == "stribeck":
        drop_n = (v["vehicle.mu_static"] - v["vehicle.mu_kinetic"]) * v["vehicle.normal_force_n"]
        # (the Stribeck law takes vehicle.normal_force_n, Parameters.static_normal_force_n)
        if drop_n > 0.0:
            mc, mw = v["vehicle.carbody_mass_kg"], v["vehicle.wheel_mass_kg"]
            mu = mc * mw / (mc + mw)
            slope = drop_n * stribeck_slope_factor(v["vehicle.stribeck_exponent"])
            limit = mu * v["vehicle.stribeck_velocity_ms"] / slope
    return stable, limit


def wheel_track_frequency_rad_s(v: Mapping[str, Any]) -> float:
    """The wheel-track resonance's angular frequency, rad/s, as a bound: the wheel mass on
    the contact stiffness in series with the beam's static point stiffness 2 k / beta
    (beta = (k / 4 EI)^(1/4)); no track mass moves with the wheel, which can only lower the
    frequency. On a rigid track, sqrt(kH / Mw)."""
    kh = v["vehicle.contact_stiffness_n_per_m"]
    if v["track.model"] == "beam":
        k = v["track.foundation_stiffness_n_per_m2"]
        if v.get("track.foundation", "kelvin") == "layered":
            # the pads and ballast in series: the layered track's static point stiffness
            k = layered_long_wave_kelvin(*layered_values(v))[2]
        beta = (k / (4.0 * v["track.bending_stiffness_nm2"])) ** 0.25
        kh = 1.0 / (1.0 / kh + beta / (2.0 * k))
    return math.sqrt(kh / v["vehicle.wheel_mass_kg"])


def track_frequencies_rad_s(v: Mapping[str, Any]) -> tuple[float, ...]:
    """The layered track's own fastest motions, rad/s: the rail on its pads over blocked
    sleepers, sqrt(kp/m), and the sleepers between pads and ballast, sqrt((kp + kb)/ms);
    none on the Kelvin foundation (its cut-on sqrt(k/m) is below the wheel-track
    resonance) or a rigid track."""
    if v["track.model"] != "beam" or v.get("track.foundation", "kelvin") != "layered":
        return ()
    kp, kb = v["track.pad_stiffness_n_per_m2"], v["track.ballast_stiffness_n_per_m2"]
    return (
        math.sqrt(kp / v["track.mass_per_length_kg_per_m"]),
        math.sqrt((kp + kb) / v["track.sleeper_mass_kg_per_m"]),
    )


def auto_dt_s(v: Mapping[str, Any]) -> float:
    """``run.dt_s = auto``: the largest time step whose error on the effective acceleration
    stays within ``run.accuracy`` (eps), s.

    The step is second order: on a motion of angular frequency omega its relative error is
    (omega dt)^2 / 12 to leading order (the trapezoid rule's error on a sine; velocity
    Verlet's frequency error is half of it). The fastest motion a run excites is the larger
    of the irregularity's shortest wave, 2 pi V / wavelength_min, and the wheel-track
    resonance (:func:`wheel_track_frequency_rad_s`), which the contact force and every
    stick-slip switch excite; the car body's own modes are far slower. So
    dt = sqrt(12 eps) / omega, within the stability and Stribeck limits
    (:func:`dt_limits_s`), rounded down to two significant digits so that the chosen step
    reads as a number. docs/theory/oscillator.md, "Time step", gives the measurements it was checked
    against; tests/test_auto_dt.py runs cases it was not derived from."""
    omega = max(
        2.0 * math.pi * (v["run.speed_kmh"] / 3.6) / v["irregularity.wavelength_min_m"],
        wheel_track_frequency_rad_s(v),
        *track_frequencies_rad_s(v),
    )
    dt = min(math.sqrt(12.0 * v["run.accuracy"]) / omega, *dt_limits_s(v))
    exponent = math.floor(math.log10(dt)) - 1
    mantissa = math.floor(dt / 10.0**exponent * (1.0 + 1e-12))
    return float(f"{mantissa}e{exponent}")


def time_step_s(v: Mapping[str, Any]) -> float:
    """The run's time step, s: ``run.dt_s``, or :func:`auto_dt_s` for ``auto``."""
    dt = v["run.dt_s"]
    return auto_dt_s(v) if dt == "auto" else dt


class LaneError(Exception):
    """Group ``group`` and vehicle ``lane`` of :func:`check_lanes` do not go together."""

    def __init__(self, group: int, lane: int):
        super().__init__(group, lane)
        self.group = group
        self.lane = lane


def check_lanes(groups: Sequence[Mapping[str, Any]], lanes: Sequence[Mapping[str, Any]]) -> None:
    """The rules coupling a group's keys with a vehicle's, for every (group, vehicle) pair,
    in O(groups + vehicles): raises :class:`LaneError` with the indices of a failing pair."""
    dts = [time_step_s(g) for g in groups]
    limits = [dt_limit_s(v) for v in lanes]
    g = max(range(len(dts)), key=dts.__getitem__)
    lane = min(range(len(limits)), key=limits.__getitem__)
    if dts[g] > limits[lane]:
        raise LaneError(g, lane)
