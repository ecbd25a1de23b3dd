"""The one place that owns the numba compilation flags.

Every compiled function in frictionride is made with :func:`kernel`, so caching, the error
model and the floating-point contract can be changed here alone.

**Floating point: a run's numbers depend on the code and its inputs only.** By default no
``fastmath`` flag is set: every operation rounds as IEEE 754 says, in the order the code
writes it. LLVM may then neither re-associate a sum (so a loop's vector width, 4 doubles
with AVX2 or 8 with AVX-512, or none, changes no bit) nor contract a multiply and an add
into a fused multiply-add (which it would do or not depending on how it optimised the code
around: with ``contract`` the lanes kernel gave other bits once loaded from numba's cache
than when just compiled, and a CPU without FMA would differ again). The kernels are written
for that: the lanes kernel's loops run across lanes, whose arithmetic is independent, and
the section sums use partial sums in a fixed order. NaN and infinity keep their meaning.

What holds: the same inputs give the same bits on any CPU numba compiles for, with the same
C math library (whose sin, cos and exp the Green's function calls) and the same numpy.
``tests/test_determinism.py`` checks it: a stick-slip sweep group compiled for Haswell
(AVX2) and for the host's AVX-512 with 512-bit vectors, and the host's build loaded back
from the cache, agree bit for bit. Code outside numba is not covered: the recursive
convolution's fit (numpy.linalg through OpenBLAS) depends on the kernels OpenBLAS picks for
the CPU and on its thread count (docs/reproducibility.md says when that matters).

``FRICTIONRIDE_FASTMATH=reassoc``, read once when this module is imported, compiles the
former contract instead, re-association and contraction, with the lanes kernel's former
per-lane history sums (:data:`frictionride.kernel.PER_LANE_SUMS`): faster for a single run,
slower for a sweep, and its last bits depend on the CPU. Unset, or ``deterministic``, is
the default; any other value is refused.

numba's disk cache keys compiled code on the signature, the CPU's name and features and the
function's bytecode, not on the compilation flags: :class:`_FlagKeyedCache` adds the flags
to the key, so switching ``FRICTIONRIDE_FASTMATH`` (or editing the flags here) compiles
afresh instead of loading code compiled under the other contract.

``inline=True`` inlines a function into its callers in numba's own IR, before LLVM sees it:
LLVM's inliner gives up on callees called from large functions, and a call left in a loop
keeps the loop from vectorising.

``nrt=False`` compiles a function without numba's runtime (NRT), whose reference counts
keep an array alive while code holds it: every view taken of an array, and every array
passed to a function inlined there, counts a reference when made and when dropped, with an
atomic instruction each time, and LLVM removes only some of them. In a loop run at every step
of every lane they cost more than the arithmetic (the vehicle kernel's step, measured
2026-12-24). A function compiled so cannot make an array (numba refuses at compilation,
so the rule is checked, not trusted): the arrays are made by its caller, which holds
them for the call. The key of its disk cache carries the flag.
"""

from __future__ import annotations

import os

import numba
from numba import prange  # re-exported: kernels take prange from here with their flags
from numba.core.caching import FunctionCache

#: ``FRICTIONRIDE_FASTMATH`` values and the fastmath flags each compiles with.
FASTMATH_MODES = {
    "deterministic": frozenset(),
    "reassoc": frozenset({"reassoc", "contract"}),
}


def _mode_from_environment() -> str:
    mode = os.environ.get("FRICTIONRIDE_FASTMATH", "").strip().lower() or "deterministic"
    if mode not in FASTMATH_MODES:
        raise ValueError(
            f"FRICTIONRIDE_FASTMATH={mode!r}: use one of "
            f"{', '.join(sorted(FASTMATH_MODES))} (or leave it unset for "
            f"deterministic)"
        )
    return mode


#: The contract this process compiles with, from ``FRICTIONRIDE_FASTMATH`` at import.
FASTMATH_MODE = _mode_from_environment()

_FLAGS = dict(
    cache=True,
    nogil=True,
    error_model="numpy",
    fastmath=set(FASTMATH_MODES[FASTMATH_MODE]) or False,
)


class _FlagKeyedCache(FunctionCache):
    """numba's per-function disk cache with the compilation flags in its index key (it
    extends numba's ``Cache._index_key``, an internal; tests/test_determinism.py checks that
    switching the contract misses the cache)."""

    _flags_key = (
        "frictionride-flags",
        repr(sorted((k, sorted(v) if isinstance(v, set) else v) for k, v in _FLAGS.items())),
    )

    def __init__(self, py_func, nrt=True):
        super().__init__(py_func)
        self._nrt_key = ("nrt", bool(nrt))

    def _index_key(self, sig, codegen):
        return super()._index_key(sig, codegen) + (self._flags_key, self._nrt_key)


def kernel(fn=None, *, parallel: bool = False, inline: bool = False, nrt: bool = True):
    """``numba.njit`` with the project's flags; ``parallel=True`` enables ``prange``,
    ``inline=True`` inlines the function where it is called; ``nrt=False`` compiles it
    without numba's reference counting (below)."""

    def wrap(f):
        options = dict(parallel=parallel, inline="always" if inline else "never", **_FLAGS)
        if not nrt:
            options["_nrt"] = False
        dispatcher = numba.njit(**options)(f)
        dispatcher._cache = _FlagKeyedCache(dispatcher.py_func, nrt)
        return dispatcher

    return wrap if fn is None else wrap(fn)


__all__ = ["FASTMATH_MODE", "FASTMATH_MODES", "kernel", "prange"]
