"""The layered track: an Euler-Bernoulli rail on railpads, a sleeper layer, then ballast.

Per metre of track, the rail (bending stiffness EI, mass m) rests on the pads (stiffness kp,
damping cp per length), the pads on a continuous sleeper layer (mass ms per length), the
sleepers on the ballast (kb, cb per length) over a rigid base. For a wave exp(i b x) and the
Laplace variable z the rail's deflection W and the sleepers' Z obey (docs/theory/layered.md)

    [ EI b^4 + m z^2 + cp z + kp     -(kp + cp z)                 ] [W]   [F]
    [ -(kp + cp z)                   ms z^2 + (cp + cb) z + kp + kb ] [Z] = [0],

so the rail's receptance is R(b, z) = Z11 / (Z00 Z11 - Z01^2). A unit force moving at V,
harmonic at Omega, deflects the rail at distance d ahead of it by the moving receptance

    G(Omega, d) = (1/2 pi) Int R(b, i (Omega - b V)) exp(i b d) db,

a rational function of b, integrated here by residues (its poles are the roots of a
polynomial of degree 6 in b, none on the real axis while the track is damped).

The Green's function's convolution weights c_m = Int g(s) hat_m(s) ds follow from G by one
inverse FFT. G itself falls slowly with Omega (the free rail's Omega^(-3/2)), so the
weights are split: the rail on its pads alone (the Kelvin track EI, m, kp, cp, whose weights
:func:`frictionride.track.cross_hat_weights` gives exactly, mode by mode) plus the layered
track's difference from it. The difference's spectrum falls fast (the sleepers leave the
rail's short waves alone), so a few folds of the FFT's aliases give it to round-off.

The Timoshenko rail (``kga`` finite, on either foundation) adds the rail's rotation to the
system per wavenumber (:func:`_timoshenko_polynomials`). Its Green's function jumps where
the shear wave arrives, so the split takes out the front's start in closed form instead of
a Kelvin reference (:func:`_front_terms`), and the undamped rotation's ringing past the cut
is measured (:attr:`LayeredGreenFunction.ringing`, :func:`check_ringing`).
docs/theory/layered.md gives the equations and the numbers. Units: SI throughout.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.fft

from . import arithmetic, parameters as _rules, track
from ._jit import kernel
from .cache import call_cached
from .errors import ParameterError

__all__ = [
    "ALGORITHM_VERSION",
    "LayeredTrack",
    "green_weights",
    "moving_receptance",
]

#: Bump whenever the numbers :func:`green_weights` returns may change (the cache key).
ALGORITHM_VERSION = "layered-fft-4"

#: Aliases of the FFT's frequency band summed on each side. The weights' error is estimated
#: as their change from the sum over half as many: the aliases' remainder falls about as
#: folds^-3 (measured at 3, 6, 12, 48 folds; tests/test_layered.py), so that change is some
#: seven times the error it stands for.
FOLDS = 6
#: The Timoshenko rail's first count (its error estimate needs a quarter of it, >= 3); it
#: doubles up to four times this while the estimate misses :data:`ACCURACY`.
TIMOSHENKO_FOLDS = 2 * FOLDS


def _arrival_s(c: float, speed_ms: float, offset_m: float) -> float:
    """When a wave of speed c (m/s) sent from a load moving at V reaches the point d ahead
    of it (behind for d < 0), s: d/(c - V), or |d|/(c + V) behind."""
    v, d = float(speed_ms), float(offset_m)
    return d / (c - v) if d >= 0.0 else -d / (c + v)


class LayeredTrack:
    """The track's values, SI: ``ei`` (N m^2), ``m`` the rail's mass (kg/m), ``kp``,
    ``cp`` the pads' (N/m^2, N s/m^2), ``ms`` the sleepers' mass (kg/m), ``kb``, ``cb`` the
    ballast's (N/m^2, N s/m^2); ``kga`` the rail's shear stiffness kappa G A (N) and
    ``rho_i`` its rotary inertia rho I per length (kg m) for a Timoshenko rail (``kga`` =
    inf: the Euler-Bernoulli rail). ``kb`` = inf holds the sleepers still: the rail then
    rests on the pads alone, the Kelvin foundation (k, c) = (kp, cp)."""

    __slots__ = ("ei", "m", "kp", "cp", "ms", "kb", "cb", "kga", "rho_i")

    def __init__(self, ei, m, kp, cp, ms, kb, cb, kga=math.inf, rho_i=0.0):
        self.ei, self.m, self.kp, self.cp = float(ei), float(m), float(kp), float(cp)
        self.ms, self.kb, self.cb = float(ms), float(kb), float(cb)
        self.kga, self.rho_i = float(kga), float(rho_i)

    def astuple(self) -> tuple[float, ...]:
        return (self.ei, self.m, self.kp, self.cp, self.ms, self.kb, self.cb)

    @property
    def timoshenko(self) -> bool:
        return math.isfinite(self.kga)

    @property
    def sleepers_move(self) -> bool:
        return math.isfinite(self.kb)

    def first_arrival_s(self, speed_ms: float, offset_m: float) -> float:
        """When the Timoshenko rail's fastest wave (its speed the larger of sqrt(kGA/m) and
        sqrt(EI/rho I)) first reaches the point d ahead of the load, s: before it the
        rail there has not moved (its equations are hyperbolic), 0 at the load."""
        c = max(math.sqrt(self.kga / self.m), math.sqrt(self.ei / self.rho_i))
        return _arrival_s(c, speed_ms, offset_m)

    def shear_front(self, speed_ms: float, offset_m: float) -> tuple[float, float, float]:
        """(a, sigma, s_f) of the Timoshenko rail's leading singularity: its impulse response
        jumps by a exp(-sigma s_f) when the shear wave (speed c_s = sqrt(kappa G A/m)) reaches
        the point d ahead of the load, at s_f = d/(c_s - V) (behind: -d/(c_s + V); at the
        load, 0), with a = 1/(2 m c_s) and sigma = cp/(2 m): what a string of tension kappa G A
        gives, the only part of the rail's equations that acts at the front
        (docs/theory/layered.md)."""
        c_s = math.sqrt(self.kga / self.m)
        s_f = _arrival_s(c_s, speed_ms, offset_m)
        return 1.0 / (2.0 * self.m * c_s), self.cp / (2.0 * self.m), s_f

    def reference(self, dt_s: float) -> tuple[float, float, float, float]:
        """(EI, m, k, c) of the Kelvin track whose weights are exact, with the layered
        track's rail, so that the two differ little at high frequency:
        - the rail on its pads (kp, cp), what the rail rests on above the sleepers' own
          frequency, when the rail-on-pad frequency sqrt(kp/m) lies within the step's band
          (sqrt(kp/m) dt <= 1): their difference then falls fastest;
        - otherwise the pads and ballast in series, k = kp kb/(kp + kb), with their
          low-frequency series damping c = (cp kb^2 + cb kp^2)/(kp + kb)^2: the layered
          track's limit as the pads stiffen and the sleepers' mass vanishes.
        The damping is held below critical (1.8 sqrt(k m))."""
        if math.sqrt(self.kp / self.m) * dt_s <= 1.0:
            k, c = self.kp, self.cp
        else:
            _, _, k, c = _rules.layered_long_wave_kelvin(*self.astuple())
        return self.ei, self.m, k, min(c, 1.8 * math.sqrt(k * self.m))


# --------------------------------------------------------------------------------------------
# polynomials in b, coefficients ascending, one row per frequency


def _polymul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros((a.shape[0], a.shape[1] + b.shape[1] - 1), dtype=np.complex128)
    for i in range(a.shape[1]):
        for j in range(b.shape[1]):
            out[:, i + j] += a[:, i] * b[:, j]
    return out


def _polyval(coef: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Each row's polynomial at each of its points x[:, k] (Horner)."""
    out = np.zeros_like(x)
    for i in range(coef.shape[1] - 1, -1, -1):
        out = out * x + coef[:, i : i + 1]
    return out


def _polyder(coef: np.ndarray) -> np.ndarray:
    return coef[:, 1:] * np.arange(1, coef.shape[1])


#: The roots of every ANCHOR_EVERY-th row come from the companion matrix's eigenvalues; the rows
#: between are continued from the row before (:func:`_continued_roots`), since the rows run
#: along frequency and a row's roots lie near its neighbour's.
ANCHOR_EVERY = 32
#: Most Aberth passes a continued row takes, and the relative step its roots must reach; a row
#: that does not, or whose roots do not come out distinct, is taken from the eigenvalues.
ABERTH_PASSES = 12
ABERTH_TOLERANCE = 1e-13


@kernel(nrt=False)
def _continued_roots(coef, roots, done):
    """Each row's roots from the row before's, by Aberth's simultaneous iteration, in
    ``roots`` (rows x degree): rows with done[i] = 1 (the anchors) are given, every other
    row starts from the one before. A row whose iteration does not settle within
    ABERTH_PASSES passes, or whose roots are not distinct or do not sum to the polynomial's
    -c_{n-1}/c_n, is left for the eigenvalues (done[i] = 0), and so are the rows after it up
    to the next anchor; the rest get done[i] = 1."""
    rows, m = coef.shape
    n = m - 1
    carry = False  # the row before holds roots to start from
    for i in range(rows):
        if done[i] != 0:
            carry = True
            continue
        if not carry:
            continue
        for k in range(n):
            roots[i, k] = roots[i - 1, k]
        settled = False
        for _ in range(ABERTH_PASSES):
            largest = 0.0
            for k in range(n):
                z = roots[i, k]
                p = coef[i, n] + 0j
                dp = 0j
                for j in range(n - 1, -1, -1):
                    dp = dp * z + p
                    p = p * z + coef[i, j]
                if dp == 0j:
                    largest = np.inf
                    break
                w = p / dp
                s = 0j
                for j in range(n):
                    if j != k:
                        s += 1.0 / (z - roots[i, j])
                step = w / (1.0 - w * s)
                roots[i, k] = z - step
                largest = max(largest, abs(step) / max(abs(z), 1e-300))
            if largest <= ABERTH_TOLERANCE:
                settled = True
                break
        total = 0j
        scale = 0.0
        for k in range(n):
            total += roots[i, k]
            scale += abs(roots[i, k])
            for j in range(k):
                if abs(roots[i, k] - roots[i, j]) <= 1e-8 * max(abs(roots[i, k]), abs(roots[i, j])):
                    settled = False
        if abs(total + coef[i, n - 1] / coef[i, n]) > 1e-10 * scale:
            settled = False
        done[i] = 1 if settled else 0
        carry = settled


def _roots(coef: np.ndarray) -> np.ndarray:
    """The roots of each row's polynomial (ascending coefficients, a non-zero leading one),
    polished by two Newton steps: every ANCHOR_EVERY-th row's the eigenvalues of its
    companion matrix, the rows between continued from their neighbours
    (:func:`_continued_roots`), and the rows it leaves the eigenvalues' too."""
    coef = np.ascontiguousarray(coef, dtype=np.complex128)
    rows, n = coef.shape[0], coef.shape[1] - 1
    roots = np.empty((rows, n), dtype=np.complex128)
    done = np.zeros(rows, dtype=np.int64)
    anchors = np.arange(0, rows, ANCHOR_EVERY)
    roots[anchors] = _eigen_roots(coef[anchors])
    done[anchors] = 1
    _continued_roots(coef, roots, done)
    rest = np.flatnonzero(done == 0)
    if rest.size:
        roots[rest] = _eigen_roots(coef[rest])
    der = _polyder(coef)
    for _ in range(2):
        dp = _polyval(der, roots)
        step = np.where(dp != 0, _polyval(coef, roots) / np.where(dp != 0, dp, 1.0), 0.0)
        roots = roots - step
    return roots


def _eigen_roots(coef: np.ndarray) -> np.ndarray:
    """The roots of each row's polynomial: the eigenvalues of its companion matrix."""
    n = coef.shape[1] - 1
    lead = coef[:, -1:]
    comp = np.zeros((coef.shape[0], n, n), dtype=np.complex128)
    comp[:, 0, :] = -coef[:, -2::-1] / lead
    comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    return arithmetic.eigvals(comp)


def _receptance_polynomials(t: LayeredTrack, omega: np.ndarray, speed: float, layered):
    """(numerator, denominator) of R(b, i (Omega - b V)) in powers of b, one row per Omega:
    the layered track's (``layered``) or its Kelvin reference's."""
    q = omega.size
    alpha = 1j * omega.astype(np.complex128)  # z = alpha + beta b
    beta = -1j * speed

    def quadratic(mass, damping, stiffness):
        out = np.zeros((q, 3), dtype=np.complex128)
        out[:, 0] = mass * alpha**2 + damping * alpha + stiffness
        out[:, 1] = 2.0 * mass * alpha * beta + damping * beta
        out[:, 2] = mass * beta**2
        return out

    if layered is not True:  # the reference (EI, m, k, c)
        ei, m, k, c = layered
        z00 = np.zeros((q, 5), dtype=np.complex128)
        z00[:, :3] = quadratic(m, c, k)
        z00[:, 4] = ei
        return np.ones((q, 1), dtype=np.complex128), z00
    if t.timoshenko:
        num, den = _timoshenko_polynomials(t, quadratic)
        if not t.sleepers_move:
            return num, den
        return _on_sleepers(t, quadratic, alpha, beta, speed, num, den)
    z00 = np.zeros((q, 5), dtype=np.complex128)
    z00[:, :3] = quadratic(t.m, t.cp, t.kp)
    z00[:, 4] = t.ei
    return _on_sleepers(t, quadratic, alpha, beta, speed, None, z00)


def _on_sleepers(t: LayeredTrack, quadratic, alpha, beta, speed, num, den):
    """(numerator, denominator) of the rail's receptance on the pads over the moving
    sleepers, from the rail's own on pads over held ones, num/den (``num`` None: 1). The
    sleepers' row -(kp + cp z) W + Z_s U = 0, Z_s = ms z^2 + (cp + cb) z + kp + kb, taken
    out: R = num Z_s / (den Z_s - (kp + cp z)^2 num)."""
    q = alpha.size
    z11 = quadratic(t.ms, t.cp + t.cb, t.kp + t.kb)
    if speed == 0.0:
        z11 = z11[:, :1]  # no b in it: the sleepers do not see the wave's length
    z01 = np.zeros((q, 2), dtype=np.complex128)
    z01[:, 0] = -(t.kp + t.cp * alpha)
    z01[:, 1] = -t.cp * beta
    full = _polymul(den, z11)
    sq = _polymul(z01, z01)
    if num is not None:
        sq = _polymul(sq, num)
    full[:, : sq.shape[1]] -= sq
    return (z11 if num is None else _polymul(num, z11)), full


def _timoshenko_polynomials(t: LayeredTrack, quadratic):
    """(numerator, denominator) of the Timoshenko rail's receptance on the pads, the
    sleepers held (:func:`_on_sleepers` lets them move): for the rail's deflection W and
    Phi = i times its rotation, the symmetric system
        [ m z^2 + kGA b^2 + kp + cp z   kGA b                    ] [W]   [F]
        [ kGA b                         rho_I z^2 + EI b^2 + kGA ] [Phi] = [0],
    so R = A22 / det: degree 2 over 4 in b (4 over 6 on moving sleepers)."""
    a22 = quadratic(t.rho_i, 0.0, t.kga)
    a22[:, 2] += t.ei
    a11 = quadratic(t.m, t.cp, t.kp)
    a11[:, 2] += t.kga
    den = _polymul(a11, a22)
    den[:, 2] -= t.kga * t.kga
    return a22, den


def _residue_integral(num, den, offset: float) -> np.ndarray:
    """(1/2 pi) Int num(b)/den(b) exp(i b d) db over the real line, by residues: the upper
    half plane's for d >= 0, the lower's for d < 0 (the integrand falls as b^-4 or faster)."""
    r = _roots(den)
    if np.any(np.abs(r.imag) <= 1e-12 * np.maximum(np.abs(r), 1.0)):
        raise ParameterError(
            "track.pad_damping_ns_per_m2",
            "",
            "leaves a pole of the receptance on the real wavenumber axis: the layered track "
            "must be damped (pad and ballast damping > 0)",
        )
    res = _polyval(num, r) / _polyval(_polyder(den), r)
    upper = r.imag > 0 if offset >= 0 else r.imag < 0
    phase = arithmetic.transcendental("exp", np.exp, 1j * np.where(upper, r, 0.0) * offset)
    sign = 1j if offset >= 0 else -1j
    return sign * np.sum(np.where(upper, res * phase, 0.0), axis=1)


def moving_receptance(
    t: LayeredTrack, omega_rad_s, speed_ms: float, offset_m: float = 0.0, reference=None
) -> np.ndarray:
    """G(Omega, d) in m/N: the rail's deflection d ahead of a unit force moving at V,
    harmonic at Omega (exp(i Omega t)); ``reference`` = (EI, m, k, c): that Kelvin track's
    instead (:meth:`LayeredTrack.reference`)."""
    omega = np.atleast_1d(np.asarray(omega_rad_s, dtype=np.float64))
    which = True if reference is None else tuple(reference)
    num, den = _receptance_polynomials(t, omega.ravel(), float(speed_ms), which)
    return _residue_integral(num, den, float(offset_m)).reshape(omega.shape)


def _hat_spectrum(x: np.ndarray, first: bool) -> np.ndarray:
    """Int hat(s) exp(i Omega s) ds / dt at x = Omega dt: the full hat about 0,
    (sin(x/2)/(x/2))^2, or for c_0 the half hat 1 - s/dt on [0, dt], (e^(ix) - 1 - ix)/(ix)^2
    (series near 0)."""
    if not first:
        h = 0.5 * x
        safe = np.where(h == 0.0, 1.0, h)
        s = np.where(h == 0.0, 1.0, arithmetic.transcendental("sin", np.sin, safe) / safe)
        return (s * s).astype(np.complex128)
    y = 1j * x
    small = np.abs(x) < 1e-2
    safe = np.where(small, 1.0, y)
    big = (arithmetic.transcendental("exp", np.exp, safe) - 1.0 - safe) / (safe * safe)
    series = 0.5 + y / 6.0 + y * y / 24.0 + y**3 / 120.0
    return np.where(small, series, big)


def fft_size(n_weights: int) -> int:
    """The FFT's length: the least length of small prime factors (scipy's fast lengths) at
    least twice the weights' count, so that the weights past the cut that wrap round onto
    the first ones are below it; each frequency costs its polynomials' roots, so no more."""
    return int(scipy.fft.next_fast_len(2 * max(int(n_weights), 8), real=False))


def _difference_spectrum(t, speed, dt, offset, n_fft, folds):
    """The track's moving receptance minus its reference's on the FFT's grid and its
    aliases: shape (2 folds + 1, n_fft), row p for Omega + (p - folds) 2 pi/dt. The
    reference is the Kelvin track of :meth:`LayeredTrack.reference` for the Euler-Bernoulli
    rail, the shear front's jump (:func:`_front_spectrum`) for the Timoshenko rail."""
    base = 2.0 * math.pi * np.fft.fftfreq(n_fft, d=dt)
    shifts = 2.0 * math.pi / dt * np.arange(-folds, folds + 1)
    omega = base[None, :] + shifts[:, None]
    layered = moving_receptance(t, omega, speed, offset)
    if t.timoshenko:
        front = _front_terms(t, speed, offset)
        return omega, layered - _front_spectrum(t, omega, speed, offset, front), front
    ref = moving_receptance(t, omega, speed, offset, reference=t.reference(dt))
    return omega, layered - ref, None


# The Timoshenko rail's impulse response jumps where its shear wave arrives, so its spectrum
# falls only as 1/Omega. Its start there, (a + kappa u + mu u^2/2) exp(-sigma s) with
# u = s - s_f >= 0 (a from LayeredTrack.shear_front), is taken out exactly: its spectrum
# exp(-p s_f) (a/p + kappa/p^2 + mu/p^3), p = sigma + i Omega, and its weights in closed
# form; the rest, whose spectrum falls as Omega^-4, by the FFT as the layered track's
# difference. kappa and mu are read from the receptance far above the FFT's band
# (:func:`_front_terms`); any values split the function exactly, good ones make the rest
# smooth.

#: Where kappa and mu are read: this many times the rail's shear cut-on sqrt(kGA/rho I),
#: deep in the range where the receptance follows its expansion in 1/p.
FRONT_FREQUENCY_FACTOR = 100.0


def _front_terms(t: LayeredTrack, speed, offset) -> tuple[float, float, float]:
    """(a, kappa, mu), m/(N s), m/(N s^2), m/(N s^3): a exactly, kappa and mu from
    G p exp(p s_f) = a + kappa/p + mu/p^2 + O(p^-3) at one high frequency (its real and
    imaginary parts: kappa and mu are real). Where the polynomial's roots come too near the
    real axis to be told apart there (a very light rotation), ten times lower, then 0 and 0:
    the split stays exact, only slower, which the weights' estimate then says."""
    a, sigma, s_f = t.shear_front(speed, offset)
    for factor in (1.0, 0.1):
        w = factor * FRONT_FREQUENCY_FACTOR * math.sqrt(t.kga / t.rho_i)
        try:
            g = moving_receptance(t, np.array([w]), speed, offset)[0]
            break
        except ParameterError:
            continue
    else:
        return a, 0.0, 0.0
    p = sigma + 1j * w
    h = g * p * arithmetic.transcendental("exp", np.exp, np.array([p * s_f]))[0] - a
    q = 1.0 / p
    lhs = np.array([[q.real, (q * q).real], [q.imag, (q * q).imag]])
    kappa, mu = arithmetic.solve(lhs, np.array([h.real, h.imag]))
    return a, float(kappa), float(mu)


def _front_spectrum(t: LayeredTrack, omega, speed, offset, front) -> np.ndarray:
    """Int (a + kappa u + mu u^2/2) exp(-sigma s) H(u) exp(-i Omega s) ds, u = s - s_f,
    m/N, for ``front`` = (a, kappa, mu)."""
    _, sigma, s_f = t.shear_front(speed, offset)
    a, kappa, mu = front
    p = sigma + 1j * np.asarray(omega)
    shift = arithmetic.transcendental("exp", np.exp, -p * s_f)
    return shift * (a + (kappa + mu / p) / p) / p


#: Gauss-Legendre nodes for the front's hat weights (mapped onto each piece): exact to
#: round-off for exp(-sigma s) times a cubic on a piece of one step (sigma dt < 1).
_GL_NODES = 12


def _front_value(s, sigma: float, s_f: float, front, hat=1.0) -> np.ndarray:
    """exp(-sigma s) hat (a + kappa u + mu u^2/2), u = s - s_f, at times ``s`` (s >= s_f),
    ``hat`` a factor at each (in this order: the weights' and the samples' bits)."""
    a, kappa, mu = front
    u = s - s_f
    return (
        arithmetic.transcendental("exp", np.exp, -sigma * s)
        * hat
        * (a + u * (kappa + 0.5 * mu * u))
    )


def _front_weights(t: LayeredTrack, speed, dt, n, offset, front) -> np.ndarray:
    """Int (a + kappa u + mu u^2/2) exp(-sigma s) H(u) hat_m(s) ds, u = s - s_f,
    m = 0 .. n-1 (m/N): each hat's rising and falling halves, cut at s_f, by
    Gauss-Legendre."""
    _, sigma, s_f = t.shear_front(speed, offset)
    m = np.arange(n, dtype=np.float64)
    x_gl, w_gl = arithmetic.leggauss(_GL_NODES)
    x_gl, w_gl = 0.5 * (x_gl + 1.0), 0.5 * w_gl
    out = np.zeros(n)
    for lo_step, rising in ((-1.0, True), (0.0, False)):
        lo = np.maximum((m + lo_step) * dt, max(s_f, 0.0))
        hi = np.maximum((m + lo_step + 1.0) * dt, lo)
        s = lo[:, None] + (hi - lo)[:, None] * x_gl[None, :]
        hat = (s / dt - (m[:, None] - 1.0)) if rising else ((m[:, None] + 1.0) - s / dt)
        f = _front_value(s, sigma, s_f, front, hat)
        out += (hi - lo) * np.sum(f * w_gl[None, :], axis=1)
    return out


def _front_samples(t: LayeredTrack, speed, dt, n, offset, front) -> np.ndarray:
    """(a + kappa u + mu u^2/2) exp(-sigma s) H(u), u = s - s_f, at s = j dt,
    j = 0 .. n-1, the value just past the front at the front itself (at the load,
    g(0+) = a: the rest is continuous there)."""
    _, sigma, s_f = t.shear_front(speed, offset)
    s = np.arange(n) * dt
    return np.where(s >= s_f, _front_value(s, sigma, s_f, front), 0.0)


def green_weights(
    t: LayeredTrack, speed_ms: float, dt_s: float, n_weights: int, offset_m=0.0, folds=FOLDS
):
    """``(weights, samples, error)``: the convolution weights c_0 .. c_{n-1} (m/N) of the
    layered track's Green's function at offset d, its samples g(j dt), j = 0 .. n (m/(N s);
    g(0) = 0), and the weights' estimated error relative to the largest (the change from the sum
    over half as many aliases, the imaginary part the FFT leaves, and what wraps round from
    past the cut)."""
    n = int(n_weights)
    dt, v, d = float(dt_s), float(speed_ms), float(offset_m)
    n_fft = fft_size(n + 1)
    omega, diff, front = _difference_spectrum(t, v, dt, d, n_fft, int(folds))
    x = omega * dt
    full = diff * _hat_spectrum(x, first=False)
    half = diff * _hat_spectrum(x, first=True)
    ifft = lambda a: arithmetic.fft(np.fft.ifft, a)  # noqa: E731
    delta = ifft(full.sum(axis=0))
    delta_0 = half.sum() / n_fft
    folds = int(folds)
    inner = slice(folds - folds // 2, folds + folds // 2 + 1)  # half as many aliases
    change = ifft(full[inner].sum(axis=0)) - delta
    change_0 = half[inner].sum() / n_fft - delta_0
    samples_delta = ifft(diff.sum(axis=0)) / dt

    if t.timoshenko:
        ref = _front_weights(t, v, dt, n, d, front)
    else:
        ei, m, k, c = t.reference(dt)
        ref = track.cross_hat_weights(ei, m, k, c, v, dt, n, d)
    weights = ref + delta[:n].real
    weights[0] = ref[0] + delta_0.real
    quiet = 0
    if t.timoshenko:
        # the hats that end before the fastest wave arrives weigh nothing, exactly; the
        # FFT's sums there carry only what the pre-front chirp leaves at high frequency
        quiet = min(int(math.floor(t.first_arrival_s(v, d) / dt)), n)
        weights[:quiet] = 0.0
        change[:quiet] = 0.0
        delta[:quiet] = 0.0
        if quiet:
            change_0 = 0.0
    scale = float(np.max(np.abs(weights)))
    parts = (
        max(float(np.max(np.abs(change[1:n]))), abs(change_0)),
        float(np.max(np.abs(delta[:n].imag))),
        float(np.max(np.abs(delta[n:]))),  # the wrap: what lies past the cut
    )
    if t.timoshenko:
        # past the cut lies the rotation's undamped ringing (LayeredGreenFunction.ringing
        # measures it), not an error of the weights kept; the aliases' remainder falls
        # fast here (30-100 times a doubling, tests/test_layered.py), so the change from
        # half as many, c2, is read against the change before it, c1, from a quarter: the
        # error is taken as 8 c2/rho, rho = c1/c2 held to at most 30, where rho >= 8, as
        # c2 otherwise (from 12 aliases on: with fewer, rho misleads)
        quarter = slice(folds - folds // 4, folds + folds // 4 + 1)
        before = ifft(full[quarter].sum(axis=0)) - ifft(full[inner].sum(axis=0))
        before_0 = (half[quarter].sum() - half[inner].sum()) / n_fft if not quiet else 0.0
        before[:quiet] = 0.0
        c1 = max(float(np.max(np.abs(before[1:n]))), abs(before_0))
        c2 = parts[0]
        rho = c1 / c2 if c2 > 0.0 else math.inf
        alias = 8.0 * c2 / min(rho, 30.0) if rho >= 8.0 else c2
        parts = (alias, parts[1])
    error = max(parts) / max(scale, 1e-300)
    if t.timoshenko:
        ref_samples = _front_samples(t, v, dt, n + 1, d, front)
    else:
        ref_samples = track.green_function_at(np.arange(n + 1) * dt, ei, m, k, c, v, offset_m=d)
    samples = ref_samples + samples_delta[: n + 1].real
    if not t.timoshenko:
        samples[0] = 0.0
    elif d != 0.0:
        samples[np.arange(n + 1) * dt < t.first_arrival_s(v, d)] = 0.0
    return weights, samples, error


# --------------------------------------------------------------------------------------------
# the Green's function a run takes

#: Computations (cache misses) in this process; lets tests see cache hits.
_computations = 0

#: The weights' estimated error, relative to the largest weight, that a run accepts. The
#: Kelvin track's quadrature reaches ~1e-9 of its peak a sample; this is the same standard.
ACCURACY = 1e-8

#: The most the Timoshenko rail's rotation ringing may keep where the Green's function is
#: cut (:attr:`LayeredGreenFunction.ringing`), relative to the largest weight of the
#: wheel's own function (:func:`check_ringing`). Measured effect on a run:
#: docs/theory/layered.md, "The Timoshenko rail".
RINGING_LIMIT = 1e-6


def check_ringing(green, scale: float = 1.0) -> None:
    """Refuses a Green's function whose ringing at the cut, times its largest weight over
    the wheel's own largest (1/``scale``), passes :data:`RINGING_LIMIT`; nothing to check
    on the Euler-Bernoulli rail."""
    ringing = getattr(green, "ringing", math.nan)
    if ringing == ringing and not ringing / scale <= RINGING_LIMIT:
        raise ParameterError(
            "track.green_tolerance",
            green.tolerance,
            f"cuts the Timoshenko rail's Green's function{' at offset %g m' % green.offset_m if green.offset_m else ''} "
            f"where its undamped rotation still rings at {ringing / scale:.3g} of the wheel's "
            f"largest weight, above {RINGING_LIMIT:g}: use a smaller track.green_tolerance "
            "(a longer cut) or track.rail = euler-bernoulli",
        )


@dataclass(frozen=True, eq=False)
class LayeredGreenFunction(track.GreenFunction):
    """:class:`frictionride.track.GreenFunction` of the layered track: ``foundation_*``
    hold its Kelvin reference's k and c (:meth:`LayeredTrack.reference`), ``layered`` the
    track (EI, m, kp, cp, ms, kb, cb), and the weights are exact for the contact's own
    function too (``hat_weights_m_per_n`` always set), to ``weights_error`` of the
    largest (estimated, at most :data:`ACCURACY`)."""

    layered: tuple = ()
    weights_error: float = math.nan
    folds: int = FOLDS
    #: (kappa G A N, rho I kg m) of a Timoshenko rail, () for the Euler-Bernoulli one.
    rail: tuple = ()
    #: The largest weight in the last tenth before the cut, relative to the largest weight:
    #: what the cut leaves of the Timoshenko rail's undamped rotation ringing
    #: (:func:`frictionride.parameters.timoshenko_decay_rate_per_s`); NaN for the
    #: Euler-Bernoulli rail, whose every mode decays by the cut's rate.
    ringing: float = math.nan

    @property
    def values(self) -> tuple[float, ...]:
        """The track's 9 values (EI, m, kp, cp, ms, kb, cb, kGA, rho I)."""
        return (*self.layered, *(self.rail or (math.inf, 0.0)))

    @property
    def decay_rate_per_s(self) -> float:
        return _rules.receptance_decay_rate_per_s(self.values)

    @property
    def slowest_waves_beam(self) -> tuple[float, float, float, float]:
        """The long waves', rail and sleepers together on pads and ballast in series
        (:func:`frictionride.parameters.layered_long_wave_kelvin`), not the reference's; on
        the Kelvin foundation (sleepers held) the rail on it."""
        ei, m, kp, cp, _, kb, _ = self.layered
        if not math.isfinite(kb):
            return ei, m, kp, cp
        return _rules.layered_long_wave_kelvin(*self.layered)

    @property
    def critical_speed_ms(self) -> float:
        speeds = _rules.receptance_critical_speeds_ms(self.values)
        return speeds[0] if speeds else math.inf

    def summary(self) -> dict:
        extra = {}
        if self.rail:
            extra = {"rail": "timoshenko", "ringing_at_cut": float(self.ringing)}
        return {
            **super().summary(),
            "foundation": "layered" if math.isfinite(self.layered[5]) else "kelvin",
            "weights_error": float(self.weights_error),
            "fft_folds": int(self.folds),
            **extra,
        }


def _computed(values, speed, dt, n_weights, offset, version):
    """(weights, samples, error, folds): :func:`green_weights` with :data:`FOLDS` aliases,
    then twice as many if the estimate misses :data:`ACCURACY`. ``version`` only keys
    the cache; ``values`` are 7 (the Euler-Bernoulli rail) or 9."""
    global _computations
    _computations += 1
    t = LayeredTrack(*values)
    folds, most = (TIMOSHENKO_FOLDS, 8 * FOLDS) if t.timoshenko else (FOLDS, 2 * FOLDS)
    while True:
        weights, samples, error = green_weights(t, speed, dt, n_weights, offset, folds=folds)
        if error <= ACCURACY or 2 * folds > most:
            return weights, samples, error, folds
        folds *= 2


def compute_green_function(
    values,
    speed_ms: float,
    dt_s: float,
    tolerance: float = 1e-10,
    cache: bool = True,
    *,
    offset_m: float = 0.0,
) -> LayeredGreenFunction:
    """The layered track's Green's function at the contact moving at ``speed_ms`` (offset
    d = ``offset_m``: the cross function), ``values`` = (EI, m, kp, cp, ms, kb, cb) SI. Cut
    where the slowest mode's envelope falls to ``tolerance``
    (:func:`frictionride.parameters.layered_decay_rate_per_s`); kept in the disk cache as
    the Kelvin track's. Raises ParameterError for a speed at or above the lowest critical
    speed, or where the weights' estimated error exceeds :data:`ACCURACY`."""
    started = time.perf_counter()
    values = tuple(float(x) for x in values)
    full = values if len(values) == 9 else (*values, math.inf, 0.0)
    timoshenko = math.isfinite(full[7])
    values = full if timoshenko else full[:7]  # the Euler-Bernoulli rail's key as before
    _rules.check_receptance(full, speed_ms)
    v, dt, tol = float(speed_ms), float(dt_s), float(tolerance)
    m, cp = full[1], full[3]
    rate = _rules.receptance_decay_rate_per_s(full)
    n = _rules.green_samples(cp, m, dt, tol, rate_per_s=rate)
    t_cut = _rules.truncation_time_s(rate, tol)
    d = float(offset_m)
    args = (values, v, dt, n - 1, d, ALGORITHM_VERSION)
    result, hit = call_cached(_computed, args, cache, lambda: _computations)
    weights, samples, error, folds = (np.array(x) if i < 2 else x for i, x in enumerate(result))
    if not error <= ACCURACY:
        raise ParameterError(
            "run.dt_s",
            dt,
            f"leaves the layered track's Green's function with an estimated error of "
            f"{error:.3g} of its largest weight, above {ACCURACY:g}: take a smaller step (the "
            "FFT's band then reaches further and its aliases carry less)",
        )
    if samples.size != n:
        raise AssertionError(f"{samples.size} samples of a function cut at {n}")
    ringing = math.nan
    if timoshenko:
        last = weights[int(0.9 * weights.size) :]
        ringing = float(np.max(np.abs(last)) / np.max(np.abs(weights)))
    t = LayeredTrack(*values)
    beam = (t.ei, t.m, t.kp, t.cp) if timoshenko else t.reference(dt)
    return track.weighted_green_function(
        LayeredGreenFunction,
        samples,
        weights,
        beam,
        (v, dt, tol, t_cut, d),
        started,
        hit,
        ALGORITHM_VERSION,
        layered=values[:7],
        weights_error=float(error),
        folds=int(folds),
        rail=values[7:],
        ringing=ringing,
    )
