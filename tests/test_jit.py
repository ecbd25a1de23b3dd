"""frictionride._jit's ``nrt=False``: a kernel compiled without numba's reference counting
cannot make an array (numba refuses it at compilation, so the vehicle kernel's steps are
checked to make none), works on arrays its caller made, and keeps a disk cache entry of its
own."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from frictionride import _jit, kernel


def _allocates(n):
    return np.zeros(n)[0]


def _row_sums(a, out):
    for i in range(a.shape[0]):
        row = a[i]  # a view: a reference counted, where counting is on
        acc = 0.0
        for j in range(row.shape[0]):
            acc += row[j]
        out[i] = acc


def test_a_kernel_without_reference_counts_cannot_make_an_array():
    with pytest.raises(numba.core.errors.TypingError):
        _jit.kernel(_allocates, nrt=False)(3)
    assert _jit.kernel(_allocates)(3) == 0.0


def test_a_kernel_without_reference_counts_works_on_its_callers_arrays():
    a = np.arange(12.0).reshape(3, 4) / 7.0
    counted, uncounted = np.empty(3), np.empty(3)
    _jit.kernel(_row_sums)(a, counted)
    _jit.kernel(_row_sums, nrt=False)(a, uncounted)
    expected = [sum(float(x) for x in row) for row in a]  # the same order, in Python
    assert counted.tolist() == expected
    assert uncounted.tolist() == expected


def test_the_flag_is_part_of_the_cache_key():
    counted = _jit._FlagKeyedCache(_row_sums)
    uncounted = _jit._FlagKeyedCache(_row_sums, nrt=False)
    sig = (numba.float64[:, :], numba.float64[:])
    codegen = numba.core.registry.cpu_target.target_context.codegen()
    assert counted._index_key(sig, codegen) != uncounted._index_key(sig, codegen)
    assert counted._index_key(sig, codegen) == _jit._FlagKeyedCache(_row_sums)._index_key(
        sig, codegen
    )


@pytest.mark.parametrize(
    "name",
    ["_vehicle_steps", "_vehicle_event", "_vehicle_sink", "_stribeck_pass", "_solve_small"],
)
def test_the_vehicle_kernels_steps_are_compiled_without_reference_counts(name):
    assert getattr(kernel, name).targetoptions.get("_nrt") is False
