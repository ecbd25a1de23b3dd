"""Weights of the discrete convolution Delta w_n = Sum_{m>=0} c_m dQ_{n-m} (eq. 13).

Both quadratures take dQ linear on each step (the paper's assumption) and integrate the
product with g exactly on each step; they differ in how g is taken between its samples:

``trapezoid``  (the paper's eq. 13) g linear on each step:
               c_0 = (dt/6) G[1],  c_m = (dt/6) (G[m-1] + 4 G[m] + G[m+1]).
               Near s = 0, g ~ sqrt(s) (PHYSICS.md), so the first steps are under-counted by
               about g(dt) dt / 6 in all: a bias of the track compliance that shrinks as
               dt^1.5 (0.08 % of the integral at dt = 5e-5 s on the paper's track).
``sqrt``       g = sqrt(s) h(s) with h linear on each step (h = g/sqrt(s) is smooth, see
               :mod:`frictionride.track`), h(0) extrapolated linearly from h(dt), h(2 dt).
               Exact for the free-beam start; the error is O(dt^2).

The weights are m/N (m per N s of g times the step in s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

QUADRATURES = ("trapezoid", "sqrt")

# exact moments of sqrt(x) against the hat functions on [0, 1]:
# Int x^(1/2) (1-x)^2 = 16/105, Int x^(1/2) x (1-x) = 4/35, Int x^(1/2) x^2 = 2/7
_FIRST_LL, _FIRST_LR, _FIRST_RR = 16.0 / 105.0, 4.0 / 35.0, 2.0 / 7.0


def _sqrt_moments(j: np.ndarray):
    """``Int_0^1 sqrt(j-1+x) * {(1-x)^2, x(1-x), x^2} dx`` for intervals j >= 1."""
    x, w = np.polynomial.legendre.leggauss(24)
    x = 0.5 * (x + 1.0)
    w = 0.5 * w
    root = np.sqrt(j[:, None] - 1.0 + x[None, :])
    ll = root @ (w * (1 - x) ** 2)
    lr = root @ (w * x * (1 - x))
    rr = root @ (w * x * x)
    first = j == 1  # sqrt(x) is not smooth at 0: use the exact Beta values
    ll[first], lr[first], rr[first] = _FIRST_LL, _FIRST_LR, _FIRST_RR
    return ll, lr, rr


def weights(g: np.ndarray, dt_s: float, history_steps: int, quadrature: str = "trapezoid"):
    """``(c_0, krev)``: the weight of dQ_n and the history weights c_L..c_1 (reversed).

    ``g`` holds g(j dt) for j = 0..history_steps + 1 at least (g[0] = 0).
    """
    g = np.asarray(g, dtype=np.float64)
    big_l = int(history_steps)
    if g.size < big_l + 2:
        raise ValueError(f"need {big_l + 2} Green's function samples, have {g.size}")
    if quadrature == "trapezoid":
        m = np.arange(1, big_l + 1)
        c = dt_s / 6.0 * (g[m - 1] + 4.0 * g[m] + g[m + 1])
        c0 = dt_s / 6.0 * g[1]
    elif quadrature == "sqrt":
        # sqrt(dt) h_k = G[k] / sqrt(k); hs[0] extrapolated
        k = np.arange(1, big_l + 2)
        hs = np.empty(big_l + 2)
        hs[1:] = g[1:big_l + 2] / np.sqrt(k)
        hs[0] = 2.0 * hs[1] - hs[2]
        j = np.arange(1, big_l + 2)  # intervals 1..L+1
        ll, lr, rr = _sqrt_moments(j.astype(np.float64))
        # interval j has h_{j-1} (left, s = (j-1) dt, dQ_{n-j+1}) and h_j (right, dQ_{n-j})
        # c_m collects interval m as its right end and interval m+1 as its left end
        m = np.arange(1, big_l + 1)
        c = dt_s * (hs[m - 1] * lr[m - 1] + hs[m] * rr[m - 1]
                    + hs[m] * ll[m] + hs[m + 1] * lr[m])
        c0 = dt_s * (hs[0] * ll[0] + hs[1] * lr[0])
    else:
        raise ValueError(f"quadrature must be one of {QUADRATURES}, not {quadrature!r}")
    return float(c0), np.ascontiguousarray(c[::-1])


# --------------------------------------------------------------------------------------------
# recursive convolution: exact head, tail as a sum of damped complex exponentials

METHODS = ("recursive", "direct", "full")
#: history weights c_1..c_EXACT_STEPS kept exact; the tail beyond is fitted. On the paper's
#: track, at 60-200 km/h, 4, 8 and 16 exact steps need 17, 15 and 15 terms for 1e-10; 8
#: ran the lanes kernel fastest of the three, side by side (13.4 against 14.6 and 16.4 ns a
#: step-run).
EXACT_STEPS = 8
#: largest number of complex exponentials tried for the tail
MAX_TERMS = 48
FIT_VERSION = "pencil-1"


@dataclass(frozen=True, eq=False)
class Convolution:
    """The discrete convolution of a run, ready for the kernel.

    ``c0`` weight of dQ_n (m/N); ``head`` the exact history weights c_H..c_1 (reversed);
    ``poles``/``residues`` the tail c_m ~ Re(Sum_k residues_k poles_k^(m-H-1)) for m > H
    (empty for the direct method, whose head is the whole truncated history);
    ``fit_error`` the largest error of the tail over the sampled weights, relative to the
    largest weight.
    """

    method: str
    c0: float
    head: np.ndarray
    poles: np.ndarray
    residues: np.ndarray
    history_steps: int
    fit_error: float = 0.0

    @property
    def n_terms(self) -> int:
        return int(self.poles.size)

    def summary(self) -> dict:
        return {"convolution": self.method, "history_steps": self.history_steps,
                "exact_steps": int(self.head.size), "exponential_terms": self.n_terms,
                "fit_error": self.fit_error}


def _pencil_poles(y: np.ndarray, n_terms_max: int):
    """Matrix-pencil singular vectors of the Hankel matrix of ``y``."""
    pencil = int(min(600, max(n_terms_max + 2, y.size // 3)))
    hankel = np.lib.stride_tricks.sliding_window_view(y, pencil + 1)
    _, sing, vt = np.linalg.svd(hankel, full_matrices=False)
    return sing, vt


def fit_exponentials(y: np.ndarray, rel_tol: float, max_terms: int = MAX_TERMS,
                     version: str = FIT_VERSION):
    """Fit y[j] ~ Re(Sum_k a_k z_k^j), j = 0..N-1, by the matrix pencil method, with the
    fewest terms (conjugate pairs counted once) whose largest error is <= rel_tol * max|y|.

    Returns ``(z, a, error)``: only poles with Im z >= 0 are kept, the conjugates folded into
    a factor 2 of the residue. Every pole lies inside the unit circle. ``version`` only keys
    the cache.
    """
    y = np.asarray(y, dtype=np.float64)
    scale = np.max(np.abs(y))
    sing, vt = _pencil_poles(y, max_terms)
    j = np.arange(y.size)
    best = None
    for p in range(2, min(max_terms, sing.size - 1) + 1, 2):
        v = vt[:p].T
        z = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
        if np.any(np.abs(z) >= 1.0):
            continue
        vander = z[None, :] ** j[:, None]
        a, *_ = np.linalg.lstsq(vander, y.astype(np.complex128), rcond=None)
        keep = z.imag >= -1e-14 * np.abs(z)
        upper = z.imag > 1e-14 * np.abs(z)
        zk = z[keep]
        ak = np.where(upper[keep], 2.0, 1.0) * a[keep]
        fit = (ak[None, :] * zk[None, :] ** j[:, None]).sum(axis=1).real
        err = float(np.max(np.abs(fit - y)) / scale)
        if best is None or err < best[2]:
            best = (zk, ak, err)
        if err <= rel_tol:
            break
    if best is None:
        raise ValueError("no stable exponential fit of the convolution tail")
    return best


def _fit_cached(tail: np.ndarray, rel_tol: float):
    from .track import cached_function

    fn = cached_function(fit_exponentials)
    if fn is not None:
        try:
            return fn(tail, rel_tol)
        except OSError:
            pass
    return fit_exponentials(tail, rel_tol)


def build(g: np.ndarray, dt_s: float, history_steps: int, quadrature: str, method: str,
          fit_tolerance: float = 1e-10) -> Convolution:
    """The run's convolution by ``method``: ``direct`` (and ``full``, whose caller passes a
    history as long as the run) sums the history (O(L) a step); ``recursive`` keeps :data:`EXACT_STEPS` weights exact and fits the rest by
    exponentials updated recursively (O(terms) a step), to ``fit_tolerance`` of the largest
    weight. Falls back to direct when the history is too short to be worth fitting."""
    c0, krev = weights(g, dt_s, history_steps, quadrature)
    empty = np.zeros(0, dtype=np.complex128)
    if method in ("direct", "full") or history_steps <= 4 * EXACT_STEPS + MAX_TERMS:
        return Convolution("direct" if method != "full" else "full", c0, krev, empty, empty,
                           history_steps)
    if method != "recursive":
        raise ValueError(f"method must be one of {METHODS}, not {method!r}")
    c = krev[::-1]  # c_1..c_L
    head = np.ascontiguousarray(c[:EXACT_STEPS][::-1])
    tail = np.ascontiguousarray(c[EXACT_STEPS:])
    z, a, err = _fit_cached(tail, fit_tolerance * np.max(np.abs(c)) / np.max(np.abs(tail)))
    err = err * np.max(np.abs(tail)) / np.max(np.abs(c))
    return Convolution("recursive", c0, head, np.ascontiguousarray(z),
                       np.ascontiguousarray(a), history_steps, float(err))
