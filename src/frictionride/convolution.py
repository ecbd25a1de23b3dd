"""Weights of the discrete convolution Delta w_n = Sum_{m>=0} c_m dQ_{n-m} (eq. 13).

Both quadratures take dQ linear on each step (the paper's assumption) and integrate the
product with g exactly on each step; they differ in how g is taken between its samples:

``trapezoid``  (the paper's eq. 13) g linear on each step:
               c_0 = (dt/6) G[1],  c_m = (dt/6) (G[m-1] + 4 G[m] + G[m+1]).
               Near s = 0, g ~ sqrt(s) (docs/theory/green.md, "The sqrt(s) start"), so the first
               steps are under-counted by about 0.2079 g(dt) dt in all: a bias of the track
               compliance that shrinks as dt^1.5 (0.1 % of the integral at dt = 5e-5 s on the
               paper's track).
``sqrt``       g = sqrt(s) h(s) with h linear on each step (h = g/sqrt(s) is smooth, see
               :mod:`frictionride.track`), h(0) extrapolated linearly from h(dt), h(2 dt).
               Exact for the free-beam start; the error is O(dt^2).

The weights are m/N (m per N s of g times the step in s).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from . import arithmetic

QUADRATURES = ("trapezoid", "sqrt")

# exact moments of sqrt(x) against the hat functions on [0, 1]:
# Int x^(1/2) (1-x)^2 = 16/105, Int x^(1/2) x (1-x) = 4/35, Int x^(1/2) x^2 = 2/7
_FIRST_LL, _FIRST_LR, _FIRST_RR = 16.0 / 105.0, 4.0 / 35.0, 2.0 / 7.0


def _sqrt_moments(j: np.ndarray):
    """``Int_0^1 sqrt(j-1+x) * {(1-x)^2, x(1-x), x^2} dx`` for intervals j >= 1."""
    x, w = arithmetic.leggauss(24)
    x = 0.5 * (x + 1.0)
    w = 0.5 * w
    root = np.sqrt(j[:, None] - 1.0 + x[None, :])
    ll = arithmetic.matmul(root, w * (1 - x) ** 2)
    lr = arithmetic.matmul(root, w * x * (1 - x))
    rr = arithmetic.matmul(root, w * x * x)
    first = j == 1  # sqrt(x) is not smooth at 0: use the exact Beta values
    ll[first], lr[first], rr[first] = _FIRST_LL, _FIRST_LR, _FIRST_RR
    return ll, lr, rr


#: the moments of the last few history lengths (every group of a sweep at one speed and step
#: has the same length, and a sweep of many small groups, an adaptive one, built them again
#: for each: three routed matrix products, about 27 ms a group)
_MOMENTS: dict[int, tuple] = {}
_MOMENTS_KEEP = 8
_MOMENTS_LOCK = threading.Lock()


def _moments_of(n: int):
    """:func:`_sqrt_moments` of the intervals 1..n, kept per n (read-only arrays). Not kept
    while :data:`frictionride.arithmetic.perturbation` is set: a test's perturbation must
    reach every routed call."""
    if arithmetic.perturbation is not None:
        return _sqrt_moments(np.arange(1, n + 1, dtype=np.float64))
    with _MOMENTS_LOCK:
        kept = _MOMENTS.get(n)
    if kept is None:
        kept = _sqrt_moments(np.arange(1, n + 1, dtype=np.float64))
        for part in kept:
            part.flags.writeable = False
        with _MOMENTS_LOCK:
            while len(_MOMENTS) >= _MOMENTS_KEEP:
                _MOMENTS.pop(next(iter(_MOMENTS)))
            _MOMENTS[n] = kept
    return kept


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
        hs[1:] = g[1 : big_l + 2] / np.sqrt(k)
        hs[0] = 2.0 * hs[1] - hs[2]
        ll, lr, rr = _moments_of(big_l + 1)  # intervals 1..L+1
        # interval j has h_{j-1} (left, s = (j-1) dt, dQ_{n-j+1}) and h_j (right, dQ_{n-j})
        # c_m collects interval m as its right end and interval m+1 as its left end
        m = np.arange(1, big_l + 1)
        c = dt_s * (hs[m - 1] * lr[m - 1] + hs[m] * rr[m - 1] + hs[m] * ll[m] + hs[m + 1] * lr[m])
        c0 = dt_s * (hs[0] * ll[0] + hs[1] * lr[0])
    else:
        raise ValueError(f"quadrature must be one of {QUADRATURES}, not {quadrature!r}")
    return float(c0), np.ascontiguousarray(c[::-1])


# --------------------------------------------------------------------------------------------
# recursive convolution: exact head, tail as a sum of damped complex exponentials

METHODS = ("recursive", "direct", "full")  # and "rigid", for track.model = rigid
#: history weights kept exact, counted in steps of the fit's grid (below); the tail beyond is
#: fitted. On the paper's track at its dt, 60-200 km/h, 4, 8 and 16 exact steps need 17, 15
#: and 15 terms for 1e-10; 8 ran the lanes kernel fastest of the three, side by side (13.4
#: against 14.6 and 16.4 ns a step-run).
EXACT_STEPS = 8
#: largest number of complex exponentials tried for the tail
MAX_TERMS = 48
#: the matrix pencil's window (its SVD costs samples x window^2)
PENCIL_WINDOW = 600
#: most tail samples the pencil is given: PENCIL_WINDOW times this. A window much shorter
#: than the tail sees the slowly decaying terms (poles near z = 1) over too little of their
#: period to separate them: at the paper's dt the 600-sample window spans 1/7.5 of the tail
#: and the fit reaches 5e-11; at dt/2, undecimated, it spans 1/15 and stops at 1.7e-9.
FIT_SAMPLES_PER_WINDOW = 8
FIT_VERSION = "pencil-3"


class ConvolutionFitError(ValueError):
    """The recursive tail cannot meet its tolerance (the caller names the parameters);
    ``error`` is the best fit's error (relative to the largest weight), NaN if none."""

    def __init__(self, message: str, error: float = math.nan):
        super().__init__(message)
        self.error = error


@dataclass(frozen=True, eq=False)
class Convolution:
    """The discrete convolution of a run, ready for the kernel.

    ``c0`` weight of dQ_n (m/N); ``head`` the exact history weights c_H..c_1 (reversed);
    ``poles``/``residues`` the tail c_m ~ Re(Sum_k residues_k poles_k^(m-H-1)) for m > H
    (empty for the direct method, whose head is the whole truncated history);
    ``fit_error`` the largest error of the tail over every sampled weight, relative to the
    largest weight; ``fit_decimation`` the step of the grid the tail was fitted on, in time
    steps (the poles are mapped back to the run's step).
    """

    method: str
    c0: float
    head: np.ndarray
    poles: np.ndarray
    residues: np.ndarray
    history_steps: int
    fit_error: float = 0.0
    fit_decimation: int = 1

    @property
    def n_terms(self) -> int:
        return int(self.poles.size)

    def summary(self) -> dict:
        """The numerics of the convolution, for every run's summary and row."""
        return {
            "convolution": self.method,
            "history_steps": self.history_steps,
            "exact_steps": int(self.head.size),
            "exponential_terms": self.n_terms,
            "fit_error": self.fit_error,
            "fit_decimation": self.fit_decimation,
        }


def rigid() -> Convolution:
    """The convolution of a rail that does not deflect: every weight zero, w = 0."""
    empty = np.zeros(0, dtype=np.complex128)
    return Convolution("rigid", 0.0, np.zeros(0), empty, empty, 0)


def _pencil_poles(y: np.ndarray, n_terms_max: int):
    """Matrix-pencil singular vectors of the Hankel matrix of ``y``."""
    pencil = int(min(PENCIL_WINDOW, max(n_terms_max + 2, y.size // 3)))
    hankel = np.lib.stride_tricks.sliding_window_view(y, pencil + 1)
    _, sing, vt = arithmetic.svd(hankel)
    return sing, vt


def _folded(z: np.ndarray, a: np.ndarray):
    """Keep the poles with Im z >= 0, each conjugate pair's residue doubled."""
    keep = z.imag >= -1e-14 * np.abs(z)
    upper = z.imag > 1e-14 * np.abs(z)
    return z[keep], np.where(upper[keep], 2.0, 1.0) * a[keep]


def _evaluate(z: np.ndarray, a: np.ndarray, n: int) -> np.ndarray:
    """Re(Sum_k a_k z_k^j), j = 0..n-1."""
    j = np.arange(n)
    return (a[None, :] * z[None, :] ** j[:, None]).sum(axis=1).real


def beyond_cut(z: np.ndarray, a: np.ndarray, n: int) -> float:
    """A bound on what the fitted terms add past the last of ``n`` fitted samples, summed to
    infinity: Sum_k |a_k| |z_k|^n / (1 - |z_k|) (each term falls monotonically). The true
    weights end at the Green's function's cut; the recursion never stops."""
    r = np.abs(z)
    return float(np.sum(np.abs(a) * r**n / (1.0 - r)))


def fit_exponentials(
    y: np.ndarray,
    rel_tol: float,
    max_terms: int = MAX_TERMS,
    version: str = FIT_VERSION,
    beyond_tol: float = 0.0,
):
    """Fit y[j] ~ Re(Sum_k a_k z_k^j), j = 0..N-1, by the matrix pencil method, with the
    fewest terms (conjugate pairs counted once) whose largest error is <= rel_tol * max|y|.

    Returns ``(z, a, error)``, the best fit found whatever its error: only poles with
    Im z >= 0 are kept, the conjugates folded into a factor 2 of the residue. Every pole lies
    inside the unit circle. ``error`` is the largest of the fit's error and, if
    ``beyond_tol`` > 0, what the terms add past the data (:func:`beyond_cut`, relative to
    Sum |y|) scaled by rel_tol / beyond_tol. ``version`` only keys the cache.
    """
    y = np.asarray(y, dtype=np.float64)
    scale = np.max(np.abs(y))
    sing, vt = _pencil_poles(y, max_terms)
    j = np.arange(y.size)
    best = None
    for p in range(2, min(max_terms, sing.size - 1) + 1, 2):
        v = vt[:p].T
        z = arithmetic.eigvals(arithmetic.matmul(arithmetic.pinv(v[:-1]), v[1:]))
        if np.any(np.abs(z) >= 1.0):
            continue
        vander = z[None, :] ** j[:, None]
        a = arithmetic.lstsq(vander, y.astype(np.complex128))
        zk, ak = _folded(z, a)
        err = float(np.max(np.abs(_evaluate(zk, ak, y.size) - y)) / scale)
        if beyond_tol > 0.0:
            err = max(
                err, beyond_cut(zk, ak, y.size) / float(np.sum(np.abs(y))) * rel_tol / beyond_tol
            )
        if best is None or err < best[2]:
            best = (zk, ak, err)
        if err <= rel_tol:
            break
    if best is None:
        raise ConvolutionFitError("no stable exponential fit of the convolution tail")
    return best


def _tail_fit(
    c: np.ndarray, head_steps: int, k: int, rel_tol: float, version: str, beyond_tol: float
):
    """One attempt of :func:`fit_tail`: ``(z, a, error)`` on the grid of every k-th step."""
    scale = float(np.max(np.abs(c)))
    tail = c[head_steps:]
    coarse = tail[::k]
    z, a, _ = fit_exponentials(
        coarse, rel_tol * scale / np.max(np.abs(coarse)), version=version, beyond_tol=beyond_tol
    )
    if k > 1:
        z = np.exp(np.log(z.astype(np.complex128)) / k)
        # residues against every weight, not just the coarse grid's
        zz = np.concatenate([z, np.conj(z[z.imag > 1e-14 * np.abs(z)])])
        vander = zz[None, :] ** np.arange(tail.size)[:, None]
        aa = arithmetic.lstsq(vander, tail.astype(np.complex128))
        z, a = _folded(zz, aa)
    err = float(np.max(np.abs(_evaluate(z, a, tail.size) - tail)) / scale)
    if beyond_tol > 0.0:
        err = max(
            err, beyond_cut(z, a, tail.size) / float(np.sum(np.abs(c))) * rel_tol / beyond_tol
        )
    return z, a, err


def fit_tail(
    c: np.ndarray,
    rel_tol: float,
    beyond_tol: float = 0.0,
    version: str = FIT_VERSION,
    min_head_steps: int = 0,
):
    """The recursive form of the history weights ``c`` = c_1..c_L: ``(head_steps, z, a,
    error, decimation)`` with c_m = Re(Sum_k a_k z_k^(m - head_steps - 1)) for m > head_steps
    and ``error`` the largest error over every weight, relative to max|c|.

    The tail is a smooth function of time sampled every dt; as dt shrinks its samples grow
    in number and its poles crowd towards z = 1, where the pencil cannot separate them. So
    the tail is fitted on a grid of every k-th step, k0 = ceil(N / (FIT_SAMPLES_PER_WINDOW *
    PENCIL_WINDOW)) for a tail of N weights (1 at the paper's dt), and the coarse grid's poles
    z' give the run's as z = z'^(1/k) (principal root: nothing in the tail lies near the
    coarse grid's Nyquist frequency once the head keeps the sharp sqrt(t) start exact, at
    least EXACT_STEPS coarse steps); the residues are then fitted again by least squares to
    every weight and the error is measured on every weight. Attempts, in order, until one
    meets ``rel_tol``: (k0, 8 k0 exact weights), a head twice as long, the grid twice as
    coarse, both, four times as coarse, a head eight times as long (EXACT_STEPS = 8).
    With ``beyond_tol`` > 0 (``c`` ends at the Green's function's cut) the fit must also keep
    what its terms add past the cut, where the true weights end and the recursion goes on
    (:func:`beyond_cut`, relative to Sum |c|), within ``beyond_tol``; ``error`` is the larger
    of the fit's error and that bound scaled by rel_tol / beyond_tol. With 0 (``c`` ends
    with the run, whose history is no longer) nothing lies past the end. ``version`` only
    keys the cache. Every attempt keeps at least ``min_head_steps`` exact weights (a cross
    Green's function's early chirp, which no few exponentials follow).
    """
    c = np.asarray(c, dtype=np.float64)
    n_tail = c.size - EXACT_STEPS
    k0 = max(1, math.ceil(n_tail / (FIT_SAMPLES_PER_WINDOW * PENCIL_WINDOW)))
    attempts = [(k0, 1), (k0, 2), (2 * k0, 2), (2 * k0, 4), (4 * k0, 4), (k0, 8)]
    best = None
    for k, head_factor in attempts:
        head_steps = max(EXACT_STEPS * k0 * head_factor, int(min_head_steps))
        if (c.size - head_steps) // k < 3 * MAX_TERMS:
            continue
        try:
            z, a, err = _tail_fit(c, head_steps, k, rel_tol, version, beyond_tol)
        except ConvolutionFitError:
            continue
        if best is None or err < best[3]:
            best = (head_steps, z, a, err, k)
        if err <= rel_tol:
            break
    if best is None:
        raise ConvolutionFitError("the convolution tail is too short to fit")
    return best


def _fit_cached(c: np.ndarray, rel_tol: float, beyond_tol: float, min_head_steps: int = 0):
    from .cache import cached_function

    # the head's floor is passed only where set, so that the cache keys of the fits without
    # it stay as they were
    extra = {"min_head_steps": int(min_head_steps)} if min_head_steps else {}
    fn = cached_function(fit_tail)
    # every BLAS call of the fit is routed (one thread each); one limit for all of them
    with arithmetic.one_thread():
        if fn is not None:
            try:
                return fn(c, rel_tol, beyond_tol, **extra)
            except OSError:
                pass
        return fit_tail(c, rel_tol, beyond_tol, **extra)


#: below this many history weights the direct sum is as cheap as a fitted tail
DIRECT_BELOW_STEPS = 4 * EXACT_STEPS + MAX_TERMS


def build(
    g,
    dt_s: float,
    history_steps: int,
    quadrature: str,
    method: str,
    fit_tolerance: float = 1e-10,
    run_steps: int | None = None,
    cut_tolerance: float = 0.0,
    min_head_steps: int = 0,
) -> Convolution:
    """The run's convolution by ``method``: ``direct`` (and ``full``, whose caller passes a
    history as long as the run) sums the history (O(L) a step); ``recursive`` keeps the head
    exact and fits the rest by exponentials updated recursively (O(terms) a step), to
    ``fit_tolerance`` of the largest weight (:func:`fit_tail`); ``run_steps``, the run's
    steps, tells whether the history ends at g's cut (the recursion's terms past it count in
    the error, against the larger of ``fit_tolerance`` and ``cut_tolerance``, the level where
    g was cut) or with the run (nothing lies past it). Falls back to direct when the history
    is too short to be worth fitting.

    ``g`` holds the samples g(j dt), or is a :class:`frictionride.track.GreenFunction`: a
    contact's own function is taken by its samples, the same as passing them; a cross
    function (``offset_m`` != 0) by its exact hat weights (:func:`cross_weights`,
    ``quadrature`` unused), as :func:`frictionride.simulation.cross_convolution` builds it.

    Raises :class:`ConvolutionFitError` when the fit misses ``fit_tolerance``: a run with a
    tail less accurate than asked is never made.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, not {method!r}")
    if getattr(g, "hat_weights_m_per_n", None) is not None:
        if float(dt_s) != g.dt_s:
            raise ValueError(f"the cross Green's function has dt = {g.dt_s:g} s, not {dt_s:g}")
        c0, krev = cross_weights(g, history_steps)
    else:
        c0, krev = weights(getattr(g, "g_m_per_ns", g), dt_s, history_steps, quadrature)
    return _from_weights(
        c0, krev, history_steps, method, fit_tolerance, run_steps, cut_tolerance, min_head_steps
    )


def _from_weights(
    c0: float,
    krev: np.ndarray,
    history_steps: int,
    method: str,
    fit_tolerance: float,
    run_steps: int | None,
    cut_tolerance: float,
    min_head_steps: int = 0,
) -> Convolution:
    """:func:`build` once the weights are known."""
    empty = np.zeros(0, dtype=np.complex128)
    if method in ("direct", "full") or history_steps <= DIRECT_BELOW_STEPS:
        return Convolution(
            "direct" if method != "full" else "full", c0, krev, empty, empty, history_steps
        )
    c = np.ascontiguousarray(krev[::-1])  # c_1..c_L
    past_end = run_steps is None or run_steps > history_steps
    beyond_tol = max(fit_tolerance, cut_tolerance) if past_end else 0.0
    floor = {"min_head_steps": min_head_steps} if min_head_steps else {}
    head_steps, z, a, err, k = _fit_cached(c, fit_tolerance, beyond_tol, **floor)
    if not err <= fit_tolerance:
        raise ConvolutionFitError(
            f"the recursive tail's best fit has error {err:.3g} (relative to the largest "
            f"weight), above the tolerance {fit_tolerance:.3g}",
            err,
        )
    head = np.ascontiguousarray(c[:head_steps][::-1])
    return Convolution(
        "recursive",
        c0,
        head,
        np.ascontiguousarray(z),
        np.ascontiguousarray(a),
        history_steps,
        float(err),
        int(k),
    )


# --------------------------------------------------------------------------------------------
# several contacts: cross Green's functions and their coupling


def cross_weights(green, history_steps: int):
    """``(c_0, krev)`` as :func:`weights` gives them, for a cross Green's function
    (:func:`frictionride.track.compute_green_function` with ``offset_m`` != 0): its exact hat
    weights c_m = Int g_ij(s) hat_m(s) ds, m = 0 .. history_steps, each wavenumber's wave
    integrated against the hat in closed form. The samples of g_ij alias near s = 0 (a chirp
    of phase d^2/(4 a s)), where no quadrature of them is right."""
    w = getattr(green, "hat_weights_m_per_n", None)
    if w is None:
        raise ValueError(
            "not a cross Green's function (offset 0 has no hat weights): use "
            "weights() on its samples"
        )
    big_l = int(history_steps)
    if w.size < big_l + 1:
        raise ValueError(f"need {big_l + 1} cross weights, have {w.size}")
    return float(w[0]), np.ascontiguousarray(np.asarray(w[1 : big_l + 1], dtype=np.float64)[::-1])


def all_weights(conv: Convolution, n: int | None = None) -> np.ndarray:
    """c_0, c_1, .. c_{n-1} that ``conv`` applies (n = history_steps + 1 by default): the
    head as it is, a recursive tail evaluated from its terms (past the history too)."""
    n = int(conv.history_steps) + 1 if n is None else int(n)
    out = np.zeros(n)
    body = np.concatenate([[conv.c0], np.asarray(conv.head)[::-1]])[:n]
    out[: body.size] = body
    if conv.poles.size and n > body.size:
        out[body.size :] = _evaluate(conv.poles, conv.residues, n - body.size)
    return out


def _green_weights(green, history_steps: int | None = None) -> np.ndarray:
    """c_0 .. c_L of a GreenFunction: a cross function's hat weights, a contact's own by
    the trapezoid rule (L = history_steps, default all it has)."""
    big_l = green.g_m_per_ns.size - 2 if history_steps is None else int(history_steps)
    w = getattr(green, "hat_weights_m_per_n", None)
    if w is not None:
        return np.asarray(w[: big_l + 1], dtype=np.float64)
    c0, krev = weights(green.g_m_per_ns, green.dt_s, big_l, "trapezoid")
    return np.concatenate([[c0], krev[::-1]])


def l1_norm(conv, beyond: bool = True) -> float:
    """Sum_m |c_m| (m/N) of the weights ``conv`` applies, c_0 included.

    The head is summed as it is; a recursive tail's weights c_m = Re(Sum_k a_k z_k^j),
    j = m - H - 1, are evaluated and summed over the history, m = H+1 .. history_steps (the
    fitted function where the true weights are, within the fit's error of them). The
    recursion does not stop at the history's end: with ``beyond`` the rest is bounded by
    :func:`beyond_cut`, Sum_k |a_k| |z_k|^n/(1 - |z_k|) (the geometric series of each term's
    modulus), and added, so that the result bounds what the recursion applies; without, it
    is the sum over the history alone. ``conv`` may also be a GreenFunction: the L1 norm of
    its weights over its whole history (a cross function's hat weights, a contact's own by
    the trapezoid rule), nothing beyond."""
    if not isinstance(conv, Convolution):
        return float(np.sum(np.abs(_green_weights(conv))))
    total = abs(float(conv.c0)) + float(np.sum(np.abs(conv.head)))
    if conv.poles.size:
        n = int(conv.history_steps) - int(conv.head.size)
        if n > 0:
            total += float(np.sum(np.abs(_evaluate(conv.poles, conv.residues, n))))
        if beyond:
            total += beyond_cut(conv.poles, conv.residues, max(n, 0))
    return total


def weight_sum(conv) -> float:
    """Sum_m c_m (m/N): the deflection ``conv`` gives under a constant unit force. A
    recursive tail is summed to infinity in closed form, Re(Sum_k a_k/(1 - z_k)) (each term's
    geometric series): what the recursion applies, past the history too. A GreenFunction:
    the sum of its weights over its history."""
    if not isinstance(conv, Convolution):
        return float(np.sum(_green_weights(conv)))
    total = float(conv.c0) + float(np.sum(conv.head))
    if conv.poles.size:
        total += float(np.sum(conv.residues / (1.0 - conv.poles)).real)
    return total


#: the norms :func:`coupling_ratio` takes
COUPLING_NORMS = ("l1", "sum")


def coupling_ratio(conv_ij, conv_ii, norm: str = "l1") -> float:
    """How much contact j's force moves contact i, relative to how much i's own does.

    ``norm = "l1"`` (default): l1_norm(conv_ij) / l1_norm(conv_ii, beyond=False). It bounds
    the dynamic coupling: |w_i from j| <= Sum_m |c_ij,m| max|dQ_j| for any force history.
    The cross weights count the recursion's terms past the history too (bounded, see
    :func:`l1_norm`), the self weights do not: the ratio errs high, so that a pair dropped
    because its ratio is below a tolerance couples by less than that.

    ``norm = "sum"``: |weight_sum(conv_ij)| / weight_sum(conv_ii), the tails summed to
    infinity in closed form: the static coupling, the steady deflection at the offset under
    a constant moving load relative to that under the load.

    The two differ by orders of magnitude: a varying force couples by up to the L1 ratio,
    which on an Euler-Bernoulli beam stays large far out (its bending waves travel the
    faster the shorter, and the hat of width dt passes them up to ~1/dt): on the paper's
    track at 80 km/h and dt = 5e-5 s, 0.30 (ahead) and 0.39 (behind) at 1.8 m and 0.09 at
    9 m, against 9e-5, 1.0e-2 and 6e-7, 4e-6 for "sum".

    Either argument may be a Convolution or a GreenFunction (:func:`l1_norm`,
    :func:`weight_sum`), so that a pair can be judged before its tail is fitted."""
    if norm not in COUPLING_NORMS:
        raise ValueError(f"norm must be one of {COUPLING_NORMS}, not {norm!r}")
    if norm == "sum":
        own = weight_sum(conv_ii)
        if not own > 0.0:
            raise ValueError("the self convolution has no positive weight sum (rigid track?)")
        return abs(weight_sum(conv_ij)) / own
    own = l1_norm(conv_ii, beyond=False)
    if not own > 0.0:
        raise ValueError("the self convolution has no weights (rigid track?)")
    return l1_norm(conv_ij, beyond=True) / own
