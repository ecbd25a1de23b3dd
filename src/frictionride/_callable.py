"""Modules that are also their main function: ``frictionride.sweep(spec)`` and
``frictionride.report(directory)`` call the function, while ``frictionride.sweep.plan`` and
``frictionride.report.build_report`` stay the module's (a package attribute cannot be both a
submodule and a function of the same name; Python lets a module's class be a subclass of
ModuleType, which may define ``__call__``)."""

from __future__ import annotations

import sys
import types


def make_callable(module_name: str, function) -> None:
    """Calling module ``module_name`` calls ``function``."""

    class CallableModule(types.ModuleType):
        __doc__ = sys.modules[module_name].__doc__

        def __call__(self, *args, **kwargs):
            return function(*args, **kwargs)

    sys.modules[module_name].__class__ = CallableModule
