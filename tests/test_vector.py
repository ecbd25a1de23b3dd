"""frictionride._vector: the kernels' explicit vector arithmetic against the same sums taken
one lane at a time in plain Python (IEEE doubles, the documented order), bit for bit."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from numba.core.errors import TypingError

from frictionride import _vector as vec
from frictionride._vector import ROW_LANES, WIDTH, head_block4, head_run8, tail_block4


@numba.njit(cache=False)
def _heads(h, window, rows, w):
    for row in range(rows):
        for lane in range(0, h.shape[0] - WIDTH + 1, WIDTH):
            head_block4(h, lane, window, row, w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7])


@numba.njit(cache=False)
def _head_run(h, lane, window, first, wts, n_blocks):
    head_run8(h, lane, window, first, wts, n_blocks)


@numba.njit(cache=False)
def _tails(h, t_re, t_im, p, poles, residues, n_terms, entry, lane):
    tail_block4(h, lane, t_re, t_im, p, poles, residues, n_terms, entry)


def _scaled(rng, shape):
    """Values over a few binades, so that any other order of the operations rounds
    differently somewhere."""
    return rng.standard_normal(shape) * 10.0 ** rng.integers(-2, 3, shape)


def test_eight_weights_against_their_rows_lane_by_lane():
    """Blocks of eight weights against the rows from each of 40 first rows, summed into
    eight lanes."""
    rng = np.random.default_rng(1)
    n_lanes, n_rows = 8, 40
    window = _scaled(rng, (n_rows + 8, n_lanes))
    w = [float(x) for x in _scaled(rng, 8)]
    h = _scaled(rng, n_lanes)
    expected = [float(x) for x in h]
    for row in range(n_rows):
        for lane in range(n_lanes):
            r = [float(window[row + k, lane]) for k in range(8)]
            first = ((w[0] * r[0] + w[1] * r[1]) + w[2] * r[2]) + w[3] * r[3]
            second = ((w[4] * r[4] + w[5] * r[5]) + w[6] * r[6]) + w[7] * r[7]
            expected[lane] += first + second
    _heads(h, window, n_rows, np.array(w))
    assert h.tobytes() == np.array(expected).tobytes()


@pytest.mark.parametrize("lane, first, n_blocks", [(0, 0, 5), (3, 2, 1), (8, 7, 0)])
def test_a_whole_head_eight_lanes_at_once_lane_by_lane(lane, first, n_blocks):
    """A head's blocks of eight weights from any first row, into eight lanes from any first
    lane (the other lanes untouched): each block summed as head_block4 sums it and added in
    turn, as one lane alone takes them."""
    rng = np.random.default_rng(10 + lane)
    n_lanes = 17
    window = _scaled(rng, (first + 8 * n_blocks + 3, n_lanes))
    wts = _scaled(rng, 8 * n_blocks + 5)  # weights past the blocks: not this call's
    h = _scaled(rng, n_lanes)
    expected = [float(x) for x in h]
    for ln in range(lane, lane + 8):
        for b in range(n_blocks):
            w = [float(x) for x in wts[8 * b : 8 * b + 8]]
            r = [float(window[first + 8 * b + k, ln]) for k in range(8)]
            one = ((w[0] * r[0] + w[1] * r[1]) + w[2] * r[2]) + w[3] * r[3]
            two = ((w[4] * r[4] + w[5] * r[5]) + w[6] * r[6]) + w[7] * r[7]
            expected[ln] += one + two
    _head_run(h, lane, window, first, wts, n_blocks)
    assert h.tobytes() == np.array(expected).tobytes()


@pytest.mark.parametrize("lane", [0, 4, 5])
def test_a_tail_lane_by_lane_and_its_terms_kept(lane):
    """The tail's terms of four lanes from any first lane (the others untouched), and the
    history they add, as the one-lane recursion gives them."""
    rng = np.random.default_rng(2 + lane)
    n_pairs, n_max, n_lanes, p, n_terms = 3, 7, 9, 1, 5
    t_re = _scaled(rng, (n_pairs, n_max, n_lanes))
    t_im = _scaled(rng, (n_pairs, n_max, n_lanes))
    poles = 0.9 * np.exp(1j * rng.uniform(0.0, 3.0, (n_pairs, n_max)))
    residues = _scaled(rng, (n_pairs, n_max)) + 1j * _scaled(rng, (n_pairs, n_max))
    entry = _scaled(rng, n_lanes)
    h = _scaled(rng, n_lanes)
    want_re, want_im, want_h = t_re.copy(), t_im.copy(), h.copy()
    for ln in range(lane, lane + WIDTH):
        hv = float(h[ln])
        for k in range(n_terms):
            z, c = complex(poles[p, k]), complex(residues[p, k])
            a_re, a_im = float(t_re[p, k, ln]), float(t_im[p, k, ln])
            tr = (z.real * a_re + float(entry[ln])) - z.imag * a_im
            ti = z.real * a_im + z.imag * a_re
            want_re[p, k, ln], want_im[p, k, ln] = tr, ti
            hv += c.real * tr - c.imag * ti
        want_h[ln] = hv
    _tails(h, t_re, t_im, p, poles, residues, n_terms, entry, lane)
    assert h.tobytes() == want_h.tobytes()
    assert t_re.tobytes() == want_re.tobytes() and t_im.tobytes() == want_im.tobytes()


def test_arrays_the_vectors_cannot_read_are_refused_when_compiled():
    """A strided view would be read as if contiguous: refused at typing, naming it."""
    window = np.zeros((20, 16))[:, ::2]
    with pytest.raises(TypingError, match="window: a C-contiguous 2-d float64 array"):
        _heads(np.zeros(8), window, 1, np.zeros(8))


@numba.njit(cache=False)
def _row_ops(wk, h):
    """Every row operation once, on rows 0-9 into rows 10-27 (the order of _ROW_CASES)."""
    vec.row_axpy(wk, 10, 0, 1, h)
    vec.row_verlet(wk, 11, 0, 1, 2, h, 0.5 * h * h)
    vec.row_trapezoid(wk, 12, 0, 1, 2, h)
    vec.row_sub2(wk, 13, 0, 1, 2)
    vec.row_mul(wk, 14, 0, 1)
    vec.row_mul3(wk, 15, 0, 1, 2)
    vec.row_dot2(wk, 16, 0, 1, 2, 3)
    vec.row_div(wk, 17, 0, 1)
    vec.row_one_minus(wk, 18, 0)
    vec.row_limit(wk, 19, 0, 1, 2)
    vec.row_select(wk, 20, 3, 0, 1)
    vec.row_madd(wk, 21, -1, 0, 2, 1, 2, 4)  # rows 0, 2, 4, 6 against 1, 3, 5, 7
    vec.row_madd(wk, 22, 9, 0, 1, 4, 1, 3)
    vec.row_msub(wk, 23, 9, 0, 2, 1, 2, 4)
    vec.row_msub(wk, 24, -1, 7, 1, 8, 1, 0)  # no terms: 0
    wk[25 * 8 : 26 * 8] = wk[9 * 8 : 10 * 8]
    vec.row_switch_flag(wk, 25, 25, 0, 1, 2, 3, 4, 5)


def _row_cases(r, h):
    """The row operations, one lane at a time in plain Python: each lane's value."""
    return [
        r[0] + h * r[1],
        (r[0] + h * r[1]) + (0.5 * h * h) * r[2],
        r[0] + h * (r[1] + r[2]),
        (r[0] - r[1]) - r[2],
        r[0] * r[1],
        (r[0] * r[1]) * r[2],
        r[0] * r[1] + r[2] * r[3],
        r[0] / r[1] if r[1] != 0.0 else np.float64(r[0]) / np.float64(r[1]),
        1.0 - r[0],
        max(0.0, r[0] + r[1] * r[2]),
        r[0] if r[3] != 0.0 else r[1],
        (((0.0 + r[0] * r[1]) + r[2] * r[3]) + r[4] * r[5]) + r[6] * r[7],
        ((r[9] + r[0] * r[4]) + r[1] * r[5]) + r[2] * r[6],
        (((r[9] - r[0] * r[1]) - r[2] * r[3]) - r[4] * r[5]) - r[6] * r[7],
        0.0,
        1.0 if ((abs(r[0]) > r[1]) if r[4] != 0.0 else (r[2] * r[3] <= 0.0)) and r[5] != 0.0
        else r[9],
    ]  # fmt: skip


def test_the_row_operations_lane_by_lane():
    """The vehicle step's row operations, eight lanes at once, against each lane's value in
    plain Python, bit for bit (a NaN where Python has one, of whatever sign): values over
    five binades, with zeros of both signs, NaN and infinities among them (Python's
    max(0.0, x) for the limits: 0 for NaN and -0)."""
    rng = np.random.default_rng(3)
    specials = np.array([0.0, -0.0, np.nan, np.inf, -np.inf, 1.0, -1.0])
    h = 1.0e-4
    for trial in range(40):
        wk = np.zeros(30 * ROW_LANES)
        vals = rng.standard_normal((10, ROW_LANES)) * 10.0 ** rng.integers(-2, 3, (10, 8))
        if trial % 2:
            mask = rng.random((10, ROW_LANES)) < 0.3
            vals[mask] = rng.choice(specials, mask.sum())
        wk[: 10 * ROW_LANES] = vals.ravel()
        with np.errstate(all="ignore"):
            _row_ops(wk, h)
            got = wk.reshape(30, ROW_LANES)[10:26]
            for lane in range(ROW_LANES):
                want = np.array(_row_cases([float(x) for x in vals[:, lane]], h))
                # bit for bit, NaN apart: IEEE leaves a NaN's sign and payload to the CPU
                nan = np.isnan(want)
                assert np.array_equal(np.isnan(got[:, lane]), nan), lane
                assert got[~nan, lane].tobytes() == want[~nan].tobytes(), lane
