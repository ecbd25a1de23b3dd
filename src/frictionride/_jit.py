"""The one place that owns the numba compilation flags.

Every compiled function in frictionride is made with :func:`kernel`, so caching, the error
model and the floating-point contract can be changed here alone.

``fastmath`` is limited to re-association and contraction: that lets LLVM vectorise the
convolution's dot products and fuse multiply-adds, while NaN and infinity keep their IEEE
meaning (the kernels never test for them, but callers may).

``inline=True`` inlines a function into its callers in numba's own IR, before LLVM sees it:
LLVM's inliner gives up on callees called from large functions, and a call left in a loop
keeps the loop from vectorising.
"""

from __future__ import annotations

import numba
from numba import prange  # re-exported: kernels take prange from here with their flags

_FLAGS = dict(
    cache=True,
    nogil=True,
    error_model="numpy",
    fastmath={"reassoc", "contract"},
)


def kernel(fn=None, *, parallel: bool = False, inline: bool = False):
    """``numba.njit`` with the project's flags; ``parallel=True`` enables ``prange``,
    ``inline=True`` inlines the function where it is called."""

    def wrap(f):
        return numba.njit(parallel=parallel, inline="always" if inline else "never",
                          **_FLAGS)(f)

    return wrap if fn is None else wrap(fn)


__all__ = ["kernel", "prange"]
