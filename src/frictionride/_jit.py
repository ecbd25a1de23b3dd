"""The one place that owns the numba compilation flags.

Every compiled function in frictionride is made with :func:`kernel`, so caching, the error
model and the floating-point contract can be changed here alone.

**Floating point: a run's numbers do not depend on the CPU's vector width.** ``fastmath``
allows contraction only (``contract``: a multiply and an add may become one fused
multiply-add), not re-association, so LLVM keeps every sum in the order the code writes it,
whether it vectorises a loop 4 doubles wide (AVX2), 8 wide (AVX-512) or not at all. The
kernels are written for that: the lanes kernel's loops run across lanes, whose arithmetic is
independent, and the section sums use partial sums in a fixed order. NaN and infinity keep
their IEEE meaning.

What holds: on x86-64 CPUs with FMA (Intel since Haswell, AMD since Piledriver) the same
inputs give the same bits, with the same versions of frictionride, numba/llvmlite, numpy and
the C math library (whose sin, cos and exp the Green's function calls).
``tests/test_determinism.py`` checks it: a stick-slip sweep group compiled for Haswell (AVX2)
and for the host's AVX-512 with 512-bit vectors agrees bit for bit. A CPU without FMA, or
another architecture, may differ in the last bits, which stick-slip amplifies. Code outside
numba is not covered: the recursive convolution's fit (numpy.linalg through OpenBLAS)
depends on the kernels OpenBLAS picks for the CPU and on its thread count (the README's
Performance section says when that matters).

``FRICTIONRIDE_FASTMATH=reassoc``, read once when this module is imported, puts
re-association back (results then depend on the CPU), for the benchmark's side-by-side
comparison and to see how far a result hinges on rounding; it is not faster. Unset, or
``deterministic``, is the default; any other value is refused.

numba's disk cache keys compiled code on the signature, the CPU's name and features and the
function's bytecode, not on the compilation flags: :class:`_FlagKeyedCache` adds the flags
to the key, so switching ``FRICTIONRIDE_FASTMATH`` (or editing the flags here) compiles
afresh instead of loading code compiled under the other contract.

``inline=True`` inlines a function into its callers in numba's own IR, before LLVM sees it:
LLVM's inliner gives up on callees called from large functions, and a call left in a loop
keeps the loop from vectorising.
"""

from __future__ import annotations

import os

import numba
from numba import prange  # re-exported: kernels take prange from here with their flags
from numba.core.caching import FunctionCache

#: ``FRICTIONRIDE_FASTMATH`` values and the fastmath flags each compiles with.
FASTMATH_MODES = {
    "deterministic": frozenset({"contract"}),
    "reassoc": frozenset({"reassoc", "contract"}),
}


def _mode_from_environment() -> str:
    mode = os.environ.get("FRICTIONRIDE_FASTMATH", "").strip().lower() or "deterministic"
    if mode not in FASTMATH_MODES:
        raise ValueError(f"FRICTIONRIDE_FASTMATH={mode!r}: use one of "
                         f"{', '.join(sorted(FASTMATH_MODES))} (or leave it unset for "
                         f"deterministic)")
    return mode


#: The contract this process compiles with, from ``FRICTIONRIDE_FASTMATH`` at import.
FASTMATH_MODE = _mode_from_environment()

_FLAGS = dict(
    cache=True,
    nogil=True,
    error_model="numpy",
    fastmath=set(FASTMATH_MODES[FASTMATH_MODE]),
)


class _FlagKeyedCache(FunctionCache):
    """numba's per-function disk cache with the compilation flags in its index key (it
    extends numba's ``Cache._index_key``, an internal; tests/test_determinism.py checks that
    switching the contract misses the cache)."""

    _flags_key = ("frictionride-flags", repr(sorted(
        (k, sorted(v) if isinstance(v, set) else v) for k, v in _FLAGS.items())))

    def _index_key(self, sig, codegen):
        return super()._index_key(sig, codegen) + (self._flags_key,)


def kernel(fn=None, *, parallel: bool = False, inline: bool = False):
    """``numba.njit`` with the project's flags; ``parallel=True`` enables ``prange``,
    ``inline=True`` inlines the function where it is called."""

    def wrap(f):
        dispatcher = numba.njit(parallel=parallel, inline="always" if inline else "never",
                                **_FLAGS)(f)
        dispatcher._cache = _FlagKeyedCache(dispatcher.py_func)
        return dispatcher

    return wrap if fn is None else wrap(fn)


__all__ = ["FASTMATH_MODE", "FASTMATH_MODES", "kernel", "prange"]
