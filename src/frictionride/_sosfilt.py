"""A compiled second-order-section filter (the Wb weighting's), so that a run's comfort
indices need no ``scipy.signal`` at run time (importing it takes about a second)."""

from __future__ import annotations

from ._jit import kernel


@kernel
def sosfilt(sos, x, zi, out):
    """Filter ``x`` by the cascade ``sos`` (rows b0 b1 b2 a0 a1 a2, a0 = 1) into ``out``,
    starting from the state ``zi`` (sections x 2), transposed direct form II, section by
    section for each sample: the recursion and the order of operations of
    ``scipy.signal.sosfilt``. ``zi`` is updated in place."""
    n_sections = sos.shape[0]
    for n in range(x.shape[0]):
        x_cur = x[n]
        for s in range(n_sections):
            x_new = sos[s, 0] * x_cur + zi[s, 0]
            zi[s, 0] = sos[s, 1] * x_cur - sos[s, 4] * x_new + zi[s, 1]
            zi[s, 1] = sos[s, 2] * x_cur - sos[s, 5] * x_new
            x_cur = x_new
        out[n] = x_cur
