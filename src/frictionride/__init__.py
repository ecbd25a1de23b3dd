"""frictionride: ride quality of a friction-damped wagon on a Green's-function track.

A two-degree oscillator with a Coulomb friction element (stick and slip) runs at constant
speed along an infinite Euler-Bernoulli beam on a viscoelastic foundation, over a random
vertical irregularity synthesised from the ORE B176 spectrum (Mazilu & Dinu).

    >>> import frictionride
    >>> run = frictionride.simulate("paper", {"run.speed_kmh": 120})
    >>> run.summary["a_eff_ms2"]
    >>> runs = frictionride.sweep("examples/fig12.toml")        # the runs table, in memory

SI units inside; every key and column carries its unit in its name.
"""

from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("frictionride")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0+unknown"

from .errors import FrictionRideError, ParameterError, ProfileError  # noqa: E402

#: public names and the module that holds each, imported on first use: ``import frictionride``
#: stays light (a worker process or ``frictionride --help`` does not pay for numba and scipy)
_LAZY = {
    "KEYS": "parameters",
    "PRESETS": "parameters",
    "Parameters": "parameters",
    "resolve": "parameters",
    "RunResult": "simulation",
    "green_function": "simulation",
    "simulate": "simulation",
    "load_spec": "sweep",
}
#: submodules that are also callable (frictionride._callable)
_CALLABLE_MODULES = ("sweep", "report")


def __getattr__(name):
    from importlib import import_module

    if name in _CALLABLE_MODULES:  # frictionride.sweep(spec, out, jobs), frictionride.report(DIR)
        return import_module(f".{name}", __name__)
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'frictionride' has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(list(globals()) + list(_LAZY))


__all__ = [
    "FrictionRideError",
    "ParameterError",
    "ProfileError",
    "KEYS",
    "PRESETS",
    "Parameters",
    "resolve",
    "RunResult",
    "green_function",
    "simulate",
    "sweep",
    "load_spec",
    "report",
    "__version__",
]
