"""frictionride._vector: the kernels' explicit vector arithmetic against the same sums taken
one lane at a time in plain Python (IEEE doubles, the documented order), bit for bit."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from numba.core.errors import TypingError

from frictionride._vector import WIDTH, head_block4, head_run8, tail_block4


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
