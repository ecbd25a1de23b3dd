"""The validated, immutable parameter set of one run.

Every quantity has one key, and the same key is used by the Python API
(``simulate(overrides={...})``), the command line (``--set KEY=VALUE``) and sweep files. Keys
carry their unit in their name; values are SI apart from the keys that say otherwise
(``run.speed_kmh``, ``irregularity.rms_mm``, ``static_friction_kn``).

The derived key ``static_friction_kn`` sets ``vehicle.normal_force_n`` so that
``mu_static * N`` equals it with the friction coefficients fixed (the axis of the paper's
Fig. 12); giving both is an error.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Callable, Mapping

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

#: Keys whose value is derived into other keys, not stored.
DERIVED_KEYS = ("static_friction_kn",)


def _finite(key: str, value: Any) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise ParameterError(key, value, "must be a number, not a boolean")
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise ParameterError(key, value, "must be a number") from None
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(key, value, "must be a number") from None
    if not math.isfinite(x):
        raise ParameterError(key, value, "must be a finite number (not NaN or infinity)")
    return x


def _positive(key, value):
    x = _finite(key, value)
    if x <= 0:
        raise ParameterError(key, value, "must be > 0")
    return x


def _non_negative(key, value):
    x = _finite(key, value)
    if x < 0:
        raise ParameterError(key, value, "must be >= 0")
    return x


def _optional(check):
    def parse(key, value):
        if value is None or (isinstance(value, str) and value.strip().lower() in ("", "none", "null")):
            return None
        return check(key, value)

    return parse


def _or_auto(check):
    def parse(key, value):
        if isinstance(value, str) and value.strip().lower() == "auto":
            return "auto"
        return check(key, value)

    return parse


def _seed(key, value):
    if isinstance(value, bool):
        raise ParameterError(key, value, "must be an integer >= 0")
    if isinstance(value, str):
        try:
            value = int(value.strip())
        except ValueError:
            raise ParameterError(key, value, "must be an integer >= 0") from None
    if isinstance(value, float):
        if not value.is_integer():
            raise ParameterError(key, value, "must be an integer >= 0")
        value = int(value)
    if isinstance(value, numbers.Integral):  # numpy integers, e.g. from np.arange
        value = int(value)
    if not isinstance(value, int) or not 0 <= value <= MAX_SEED:
        raise ParameterError(key, value, "must be an integer >= 0 and <= 2^63 - 1 (seeds are stored as 64-bit integers)")
    return int(value)


def _choice(*choices):
    def parse(key, value):
        v = str(value).strip().lower()
        if v not in choices:
            raise ParameterError(key, value, f"must be one of {', '.join(choices)}")
        return v

    return parse


def _boolean(key, value):
    if isinstance(value, bool):
        return value
    v = str(value).strip().lower()
    if v in ("1", "true", "yes", "on"):
        return True
    if v in ("0", "false", "no", "off"):
        return False
    raise ParameterError(key, value, "must be true or false")


def _path(key, value):
    if value is None:
        return None
    v = str(value)
    if not v.strip() or v.strip().lower() in ("none", "null"):
        return None
    return v


@dataclass(frozen=True)
class Key:
    name: str
    unit: str
    parse: Callable[[str, Any], Any]
    doc: str


_KEYS = [
    Key("vehicle.carbody_mass_kg", "kg", _positive, "car body (upper body) mass Mc"),
    Key("vehicle.wheel_mass_kg", "kg", _positive, "wheel (lower body) mass Mw"),
    Key("vehicle.suspension_stiffness_n_per_m", "N/m", _positive, "suspension spring ko"),
    Key("vehicle.suspension_damping_ns_per_m", "N s/m", _non_negative,
        "viscous damper co in parallel with the spring (beyond the paper)"),
    Key("vehicle.normal_force_n", "N", _non_negative, "normal force N on the friction element"),
    Key("vehicle.mu_static", "-", _non_negative, "static friction coefficient mu_s"),
    Key("vehicle.mu_kinetic", "-", _non_negative, "kinetic friction coefficient mu_k"),
    Key("vehicle.friction", "-", _boolean, "false: Ff = 0, the paper's no-damping reference"),
    Key("vehicle.contact_stiffness_n_per_m", "N/m", _positive, "linear contact stiffness kH"),
    Key("vehicle.static_load_n", "N", _optional(_positive),
        "static wheel load Qo; derived as (Mc + Mw) g + preload when unset, and a given value "
        "must equal that"),
    Key("vehicle.preload_n", "N", _non_negative,
        "static force pressing the wheel on the rail beyond the weight of Mc and Mw"),
    Key("track.model", "-", _choice("beam", "rigid"),
        "beam: the rail on its viscoelastic foundation (the model); rigid: the rail does not "
        "deflect (w = 0), for checks and comparisons"),
    Key("track.bending_stiffness_nm2", "N m^2", _positive, "beam bending stiffness EI"),
    Key("track.mass_per_length_kg_per_m", "kg/m", _positive, "beam mass per length m"),
    Key("track.foundation_stiffness_n_per_m2", "N/m^2", _positive, "foundation stiffness k"),
    Key("track.foundation_damping_ns_per_m2", "N s/m^2", _non_negative, "foundation damping c"),
    Key("track.green_tolerance", "-", _positive,
        "Green's function cut where its envelope exp(-c t/2m) falls to this value"),
    Key("irregularity.level", "-", _choice("low", "high"), "ORE B176 vertical level"),
    Key("irregularity.amplitude_m_rad", "m rad", _optional(_positive),
        "ORE B176 coefficient A; overrides the level"),
    Key("irregularity.wavelength_min_m", "m", _positive, "shortest synthesised wavelength"),
    Key("irregularity.wavelength_max_m", "m", _positive, "longest synthesised wavelength"),
    Key("irregularity.rms_mm", "mm", _optional(_positive),
        "rescale the profile to this RMS over the evaluated section"),
    Key("irregularity.seed", "-", _seed, "random phases' seed"),
    Key("irregularity.profile_path", "-", _path,
        "measured profile (CSV or Parquet with columns x_m, r_m) instead of the spectrum"),
    Key("run.speed_kmh", "km/h", _positive, "constant speed V"),
    Key("run.distance_m", "m", _positive, "evaluated section"),
    Key("run.lead_in_m", "m", _or_auto(_non_negative),
        "distance run before the evaluated section, on which the start transient and the Wb "
        "filter settle; auto: the Wb filter's settling time at the run's speed"),
    Key("run.dt_s", "s", _positive, "time step"),
    Key("run.convolution", "-", _choice("recursive", "direct", "full"),
        "history sum: recursive (exact head + fitted exponentials), direct (sum cut at the "
        "Green's function's length) or full (every step since the start: O(n^2), for checks)"),
    Key("run.convolution_tolerance", "-", _positive,
        "largest error of the recursive tail's fit, relative to the largest weight"),
    Key("run.convolution_quadrature", "-", _choice("trapezoid", "sqrt"),
        "convolution weights: the paper's product trapezoid, or exact for the sqrt(t) start"),
    Key("comfort.wb_weighting", "-", _choice("en12299", "iso2631"),
        "Wb frequency weighting: en12299 (the railway comfort standard, as railway comfort "
        "codes implement it) or iso2631 (ISO 2631-4 / ISO 8041)"),
]

KEYS: Mapping[str, Key] = MappingProxyType({k.name: k for k in _KEYS})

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
    """The error text for an unknown key: the closest known keys, or all of them."""
    import difflib

    names = list(KEYS) + list(DERIVED_KEYS)
    close = difflib.get_close_matches(key, names, n=3, cutoff=0.6)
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
    """Split ``KEY=VALUE`` (the CLI's ``--set``)."""
    if "=" not in text:
        raise ParameterError("--set", text, "must be KEY=VALUE")
    key, value = text.split("=", 1)
    return key.strip(), value.strip()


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
        raise ParameterError(
            "static_friction_kn", overrides["static_friction_kn"],
            "cannot be given together with vehicle.normal_force_n (it sets the normal force)")

    values = {}
    for name, key in KEYS.items():
        raw = overrides.get(name, base.get(name))
        values[name] = key.parse(name, raw)

    if "static_friction_kn" in overrides:
        fs_kn = _non_negative("static_friction_kn", overrides["static_friction_kn"])
        mu_s = values["vehicle.mu_static"]
        if mu_s <= 0:
            raise ParameterError("static_friction_kn", overrides["static_friction_kn"],
                                 "needs vehicle.mu_static > 0 to set the normal force")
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
    c_crit = 2.0 * math.sqrt(k * m)
    if not 0.0 < c < c_crit:
        raise ParameterError(
            "track.foundation_damping_ns_per_m2", c,
            f"must be > 0 and below critical damping 2 sqrt(k m) = {c_crit:.6g} N s/m^2 on a "
            "beam track (without damping the Green's function never decays and cannot be cut; "
            "an overdamped foundation is not supported); track.model = rigid takes no track")
    try:
        v = float(speed_ms)
    except (TypeError, ValueError):
        raise ParameterError("run.speed_kmh", speed_ms, "must be a number") from None
    v_cr = critical_speed_ms(ei, m, k)
    if not 0.0 <= v < v_cr:
        raise ParameterError("run.speed_kmh", v * 3.6,
                             f"must be >= 0 and below the track's critical speed "
                             f"{v_cr * 3.6:.1f} km/h")
    return ei, m, k, c, v


def green_samples(c: float, m: float, dt_s: float, tolerance: float) -> int:
    """Samples of the Green's function cut where its envelope exp(-c t/2m) falls to
    ``tolerance``, at step ``dt_s``; refuses a tolerance outside (0, 1e-2] and more samples
    than the track module can hold."""
    from .track import MAX_GREEN_SAMPLES, truncation_time_s

    _positive("run.dt_s", dt_s)
    tol = _finite("track.green_tolerance", tolerance)
    if not 0.0 < tol <= MAX_GREEN_TOLERANCE:
        raise ParameterError("track.green_tolerance", tolerance,
                             "must be in (0, 1e-2]")
    t_cut = truncation_time_s(c / (2.0 * m), tol)
    n = math.ceil(t_cut / dt_s) + 2
    if n > MAX_GREEN_SAMPLES:
        raise ParameterError("run.dt_s", dt_s,
                             f"gives {n} samples of the Green's function (cut at {t_cut:.4g} s); "
                             f"at most {MAX_GREEN_SAMPLES} are allowed: use a larger run.dt_s "
                             "or track.green_tolerance")
    return n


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
                             f"must not exceed the synthesis period {period_m:g} m")
    n_samples = round(period_m / step_m)
    if n_samples > MAX_SYNTHESIS_SAMPLES:
        raise ParameterError(
            "irregularity.wavelength_min_m", wmin,
            f"with a run of {length:g} m the synthesis grid (period {period_m:g} m, step "
            f"{step_m:g} m) would need {n_samples} > {MAX_SYNTHESIS_SAMPLES} samples; use a "
            "longer shortest wavelength or a shorter run")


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
            f"must equal (Mc + Mw) g + vehicle.preload_n = {static_load_of(v):.12g} N "
            f"(g = {GRAVITY_MS2} m/s^2); leave it unset to derive it from the masses, or set "
            "vehicle.preload_n for a static load beyond their weight")

    if v["vehicle.mu_kinetic"] > v["vehicle.mu_static"]:
        raise ParameterError("vehicle.mu_kinetic", v["vehicle.mu_kinetic"],
                             f"must be <= vehicle.mu_static = {v['vehicle.mu_static']}")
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
                    f"needs the Green's function over the whole run, {steps:.0f} steps; at "
                    f"most {MAX_GREEN_SAMPLES} are allowed: use recursive or direct")
    tol = v["run.convolution_tolerance"]
    if not MIN_CONVOLUTION_TOLERANCE <= tol <= MAX_CONVOLUTION_TOLERANCE:
        raise ParameterError("run.convolution_tolerance", tol,
                             f"must be in [{MIN_CONVOLUTION_TOLERANCE:g}, "
                             f"{MAX_CONVOLUTION_TOLERANCE:g}]")
    if v["irregularity.profile_path"] is None:
        check_band(v["irregularity.wavelength_min_m"], v["irregularity.wavelength_max_m"],
                   _total_length_m(v))
    omega_max = math.sqrt((v["vehicle.contact_stiffness_n_per_m"]
                           + v["vehicle.suspension_stiffness_n_per_m"]) / v["vehicle.wheel_mass_kg"])
    dt_max = STABILITY_LIMIT / omega_max
    if v["run.dt_s"] > dt_max:
        raise ParameterError("run.dt_s", v["run.dt_s"],
                             f"must be <= {dt_max:.3g} s for the explicit step to be stable "
                             f"(dt * sqrt((kH + ko)/Mw) <= {STABILITY_LIMIT})")


def describe_keys() -> str:
    """A table of every key, its unit and meaning (for ``frictionride keys``)."""
    lines = []
    paper = PRESETS["paper"]
    for name, key in KEYS.items():
        lines.append(f"{name:42s} [{key.unit:8s}] paper={paper[name]!r}: {key.doc}")
    lines.append(f"{'static_friction_kn':42s} [{'kN':8s}] derived: sets vehicle.normal_force_n "
                 "so that mu_static * N equals it")
    return "\n".join(lines)
