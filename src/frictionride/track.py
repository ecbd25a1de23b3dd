"""Green's function of the track at the moving contact point.

An infinite Euler-Bernoulli beam (bending stiffness EI, mass per length m) on a Kelvin-Voigt
foundation (stiffness k, damping c per length) takes a unit vertical impulse at the contact
point at time 0; ``g(s)`` is the deflection, at time ``s``, of the point that has moved on with
the load at speed V (docs/theory/green.md):

    g(s) = (1/pi) Int_0^inf exp(-sigma s) sin(wd(b) s) cos(b V s) / (m wd(b)) db,
    sigma = c/(2m),  wd(b)^2 = (EI b^4 + k)/m - sigma^2.

With u = b sqrt(a s), a = sqrt(EI/m), w0^2 = k/m - sigma^2 this is

    g(s) = exp(-sigma s) sqrt(s) / (pi m sqrt(a)) * I(q, cs),
    I    = Int_0^inf sin(W)/W cos(cs u) du,  W = sqrt(u^4 + q),  q = (w0 s)^2,  cs = V sqrt(s/a),

an integrand with no scale left, which the compiled kernel below integrates panel by panel.
Units: SI throughout; ``g`` in m/(N s) (deflection per unit impulse).
"""

from __future__ import annotations

import cmath
import math
import time
from dataclasses import dataclass, field

import numpy as np

from . import arithmetic, parameters as _rules
from ._jit import kernel, prange
from .cache import cache_dir, call_cached
from .errors import ParameterError
from .parameters import check_track, green_samples

__all__ = [
    "ALGORITHM_VERSION",
    "CROSS_ALGORITHM_VERSION",
    "GreenFunction",
    "cache_dir",
    "compute_green_function",
    "critical_speed_ms",
    "cross_hat_weights",
    "decay_rate_per_s",
    "green_function_at",
]

#: Bump whenever the numbers that :func:`compute_green_function` returns may change: it is
#: part of the disk-cache key.
ALGORITHM_VERSION = "green-gl-1"

# Quadrature of I(q, cs). Panels are sized so that neither phase W +- cs*u advances by more
# than _PHASE_PER_PANEL on one panel; with _GL_NODES Gauss-Legendre nodes a panel is exact to
# ~1e-14 of the peak of g (6 nodes: 1e-7; 8 and 10 agree to 1e-14 on the paper's track).
# The range ends at U = max(_U_MIN, 2 q^(1/4), 2 cs), beyond the structure of the integrand and
# the stationary point of W - cs*u near u = cs/2. The tail beyond U is the integration-by-parts
# series: its leading term cos(phi)/(phi' W) alone leaves ~3/(4 U^5) = 1e-7 at U = 24, so the
# next term is kept too and the first omitted one is ~15/(8 U^7) ~ 4e-10, against I ~ 0.1..1.25
# (doubling U changes g by 2e-10 of its peak).
_U_MIN = 24.0
_GL_NODES = 8
_PHASE_PER_PANEL = 2.0 * math.pi

# The track's closed forms that the rules apply live with the rules (frictionride.parameters,
# which the command line loads without numba); here under their old names too.
MAX_GREEN_SAMPLES = _rules.MAX_GREEN_SAMPLES
critical_speed_ms = _rules.critical_speed_ms
decay_rate_per_s = _rules.decay_rate_per_s
truncation_time_s = _rules.truncation_time_s

# --------------------------------------------------------------------------------------------
# compiled kernels (plain floats and arrays in, nothing checked)


@kernel
def _tail(u_cut, q, cs, sign):
    """Int_U^inf sin(phi)/W du, phi = W + sign*cs*u, by two terms of integration by parts."""
    u2 = u_cut * u_cut
    w = math.sqrt(u2 * u2 + q)
    dw = 2.0 * u2 * u_cut / w
    d2w = 6.0 * u2 / w - 4.0 * u2 * u2 * u2 / (w * w * w)
    phi = w + sign * cs * u_cut
    dphi = dw + sign * cs
    amp = 1.0 / w
    damp = -dw / (w * w)
    psi = amp / dphi
    dpsi = (damp * dphi - amp * d2w) / (dphi * dphi)
    return math.cos(phi) * psi - math.sin(phi) * dpsi / dphi


@kernel
def _scaled_integral(q, cs, u_min, phase_per_panel, x_gl, w_gl):
    """I(q, cs) = Int_0^inf sin(W)/W cos(cs u) du, W = sqrt(u^4 + q)."""
    u_cut = max(u_min, 2.0 * math.sqrt(math.sqrt(q)), 2.0 * cs)
    n = x_gl.size
    total = 0.0
    u = 0.0
    while u < u_cut:
        # |d(W +- cs u)/du| <= 2u + cs since W >= u^2; take h so that the bound at the panel's
        # right end times h equals the allowed phase: 2h^2 + (2u + cs)h - phase = 0.
        b = 2.0 * u + cs
        h = (math.sqrt(b * b + 8.0 * phase_per_panel) - b) * 0.25
        if u + h > u_cut:
            h = u_cut - u
        half = 0.5 * h
        mid = u + half
        acc = 0.0
        for i in range(n):
            x = mid + half * x_gl[i]
            x2 = x * x
            w = math.sqrt(x2 * x2 + q)
            acc += w_gl[i] * math.sin(w) / w * math.cos(cs * x)
        total += half * acc
        u += h
    return total + 0.5 * (_tail(u_cut, q, cs, 1.0) + _tail(u_cut, q, cs, -1.0))


@kernel(parallel=True)
def _green_samples(t_s, sigma, w0sq, a, speed, mass, u_min, phase_per_panel, x_gl, w_gl, out):
    """out[j] = g(t_s[j]); one slot per prange iteration."""
    scale = 1.0 / (math.pi * mass * math.sqrt(a))
    for j in prange(t_s.size):
        s = t_s[j]
        if s <= 0.0:
            out[j] = 0.0
        else:
            q = w0sq * s * s
            cs = speed * math.sqrt(s / a)
            integral = _scaled_integral(q, cs, u_min, phase_per_panel, x_gl, w_gl)
            out[j] = math.exp(-sigma * s) * math.sqrt(s) * scale * integral


# --------------------------------------------------------------------------------------------
# closed forms


# --------------------------------------------------------------------------------------------
# validation: the rules are the parameters module's


def _check_track(
    bending_stiffness_nm2,
    mass_per_length_kg_per_m,
    foundation_stiffness_n_per_m2,
    foundation_damping_ns_per_m2,
    speed_ms,
):
    """Validated floats (EI, m, k, c, V) by :func:`frictionride.parameters.check_track`."""
    return check_track(
        bending_stiffness_nm2,
        mass_per_length_kg_per_m,
        foundation_stiffness_n_per_m2,
        foundation_damping_ns_per_m2,
        speed_ms,
    )


# --------------------------------------------------------------------------------------------
# evaluation


def _evaluate(
    t_s, ei, m, k, c, v, *, u_min=_U_MIN, n_nodes=_GL_NODES, phase_per_panel=_PHASE_PER_PANEL
):
    """g at the times ``t_s`` (validated inputs); quadrature settings exposed for tests."""
    shape = np.shape(t_s)
    t = np.ascontiguousarray(np.ravel(t_s), dtype=np.float64)
    sigma = c / (2.0 * m)
    w0sq = k / m - sigma * sigma
    a = math.sqrt(ei / m)
    x_gl, w_gl = arithmetic.leggauss(n_nodes)
    out = np.empty_like(t)
    _green_samples(t, sigma, w0sq, a, v, m, float(u_min), float(phase_per_panel), x_gl, w_gl, out)
    return out.reshape(shape)


def green_function_at(
    times_s,
    bending_stiffness_nm2: float,
    mass_per_length_kg_per_m: float,
    foundation_stiffness_n_per_m2: float,
    foundation_damping_ns_per_m2: float,
    speed_ms: float,
    *,
    offset_m: float = 0.0,
) -> np.ndarray:
    """g(s) in m/(N s) at arbitrary times ``times_s`` (s; g = 0 for s <= 0), not cached;
    ``offset_m`` != 0: the cross function g_ij at d = offset_m (:func:`compute_green_function`)."""
    ei, m, k, c, v = _check_track(
        bending_stiffness_nm2,
        mass_per_length_kg_per_m,
        foundation_stiffness_n_per_m2,
        foundation_damping_ns_per_m2,
        speed_ms,
    )
    t = np.asarray(times_s, dtype=np.float64)
    if not np.all(np.isfinite(t)):
        raise ParameterError("times_s", "non-finite", "times must be finite")
    offset = _check_offset(offset_m)
    if offset != 0.0:
        return _evaluate_cross(t, ei, m, k, c, v, offset)
    return _evaluate(t, ei, m, k, c, v)


#: Samples actually computed (cache misses) in this process; lets tests see cache hits.
_computations = 0


def _cache_version() -> str:
    """ALGORITHM_VERSION with the quadrature settings, so that changing one misses the cache."""
    return f"{ALGORITHM_VERSION}:U{_U_MIN!r}:n{_GL_NODES}:p{_PHASE_PER_PANEL!r}"


def _sampled_green(ei, m, k, c, v, dt, tolerance, version):
    """g(j dt) for j = 0 .. ceil(T/dt) + 1. ``version`` is only part of the cache key."""
    global _computations
    _computations += 1
    sigma = c / (2.0 * m)
    n = math.ceil(truncation_time_s(sigma, tolerance) / dt) + 2
    g = _evaluate(np.arange(n) * dt, ei, m, k, c, v)
    g[0] = 0.0
    return g


# --------------------------------------------------------------------------------------------
# disk cache


def _samples(args, use_cache):
    """(g, cache_hit)."""
    g, hit = call_cached(_sampled_green, args, use_cache, lambda: _computations)
    return np.array(g, dtype=np.float64), hit


# --------------------------------------------------------------------------------------------
# public result


@dataclass(frozen=True, eq=False)
class GreenFunction:
    """Sampled Green's function g(j dt), j = 0 .. n_samples-1, of the track at the moving
    contact point; ``g_m_per_ns[0] = 0``. Arrays are read-only.

    ``integral_m_per_n`` is Int_0^T g ds (m/N) from the samples: trapezoid rule plus the
    correction for the sqrt(s) start (see :func:`compute_green_function`); for a cross
    function (``offset_m`` != 0) the sum of its exact ``hat_weights_m_per_n``.
    ``peak_m_per_ns`` is the sample of largest magnitude, at ``peak_time_s``.
    """

    t_s: np.ndarray
    g_m_per_ns: np.ndarray
    dt_s: float
    speed_ms: float
    tolerance: float
    truncation_time_s: float
    n_samples: int
    integral_m_per_n: float
    peak_m_per_ns: float
    peak_time_s: float
    bending_stiffness_nm2: float
    mass_per_length_kg_per_m: float
    foundation_stiffness_n_per_m2: float
    foundation_damping_ns_per_m2: float
    elapsed_s: float = field(default=float("nan"))
    cache_hit: bool = False
    algorithm_version: str = ALGORITHM_VERSION
    #: d = x_i - x_j (m): the function is the deflection under a contact d ahead of (d < 0:
    #: behind) the impulsed one, both moving at V; 0 for the contact's own function.
    offset_m: float = 0.0
    #: For d != 0 only (None otherwise): the convolution weights c_m = Int g(s) hat_m(s) ds,
    #: m = 0 .. n_samples - 2 (m/N), integrated mode by mode in closed form
    #: (:func:`cross_hat_weights`); the samples alias near s = 0 and no quadrature of them
    #: gives these.
    hat_weights_m_per_n: np.ndarray | None = None

    @property
    def decay_rate_per_s(self) -> float:
        return decay_rate_per_s(self.mass_per_length_kg_per_m, self.foundation_damping_ns_per_m2)

    @property
    def critical_speed_ms(self) -> float:
        return critical_speed_ms(
            self.bending_stiffness_nm2,
            self.mass_per_length_kg_per_m,
            self.foundation_stiffness_n_per_m2,
        )

    @property
    def slowest_waves_beam(self) -> tuple[float, float, float, float]:
        """(EI, m, k, c) of the Kelvin track whose slowest waves arrive last at another
        wheel: when they have, a cross function's chirp has passed
        (:func:`frictionride.parameters.chirp_end_s`). This track itself."""
        return (
            self.bending_stiffness_nm2,
            self.mass_per_length_kg_per_m,
            self.foundation_stiffness_n_per_m2,
            self.foundation_damping_ns_per_m2,
        )

    def summary(self) -> dict:
        """JSON-able scalars, keys with units."""
        return {
            "speed_kmh": float(self.speed_ms * 3.6),
            "dt_s": float(self.dt_s),
            "tolerance": float(self.tolerance),
            "truncation_time_s": float(self.truncation_time_s),
            "n_samples": int(self.n_samples),
            "integral_m_per_n": float(self.integral_m_per_n),
            "peak_m_per_ns": float(self.peak_m_per_ns),
            "peak_time_s": float(self.peak_time_s),
            "decay_rate_per_s": float(self.decay_rate_per_s),
            "critical_speed_kmh": float(self.critical_speed_ms * 3.6),
            "elapsed_s": float(self.elapsed_s),
            "cache_hit": bool(self.cache_hit),
            "algorithm_version": self.algorithm_version,
            **({"offset_m": float(self.offset_m)} if self.offset_m != 0.0 else {}),
        }


# Near s = 0, g(s) = A0 s^(1/2) + A1 s^(3/2) + O(s^(5/2)) with the free-beam coefficient
# A0 = 1/(sqrt(2 pi) m^(3/4) EI^(1/4)) and A1 = -A0 (sigma + V^2/(4a)) (the exp(-sigma s) factor
# and the s-dependence of cos(cs u), with Int sin(u^2)/u^2 = 2 Int sin(u^2) = sqrt(pi/2)).
# A trapezoid sum of A s^p on step h starting at 0 is short of the integral by
# -zeta(-p) A h^(p+1) (generalised Euler-Maclaurin, Navot 1961). For p = 1/2 that is
# 0.2079 A0 h^(3/2) (docs/theory/green.md, "The sqrt(s) start"); g(dt)*dt/6 is the first interval's
# share of it only (the concave start makes the next intervals short too) and leaves 1.9e-4
# of the integral at the paper's dt; with both terms below the rest is ~5e-9.
_ZETA_M_HALF = -0.2078862249773545  # zeta(-1/2)
_ZETA_M_THREE_HALVES = -0.02548520188983305  # zeta(-3/2)


def _sqrt_start_correction(ei, m, sigma, v, dt):
    """What the trapezoid sum of g on step dt misses of Int g ds, in m/N."""
    a0 = 1.0 / (math.sqrt(2.0 * math.pi) * m**0.75 * ei**0.25)
    a1 = -a0 * (sigma + v * v / (4.0 * math.sqrt(ei / m)))
    return -_ZETA_M_HALF * a0 * dt**1.5 - _ZETA_M_THREE_HALVES * a1 * dt**2.5


def compute_green_function(
    bending_stiffness_nm2: float,
    mass_per_length_kg_per_m: float,
    foundation_stiffness_n_per_m2: float,
    foundation_damping_ns_per_m2: float,
    speed_ms: float,
    dt_s: float,
    tolerance: float = 1e-10,
    cache: bool = True,
    *,
    offset_m: float = 0.0,
) -> GreenFunction:
    """Sampled Green's function g(j*dt) of the track at the contact point moving at
    ``speed_ms`` (m/s, 0 allowed, below :func:`critical_speed_ms`).

    Truncation: every wavenumber decays as exp(-sigma t), sigma = c/(2m), so
    |g(t)| <= C exp(-sigma t). The cut is at T = ln(1/tolerance)/sigma, where that envelope,
    relative to its value at t = 0, has fallen to ``tolerance``. Samples j = 0 .. ceil(T/dt) + 1
    are returned: the extra one lets the convolution weights
    K[m] = G[m-1] + 4 G[m] + G[m+1] exist up to m = ceil(T/dt).

    Accuracy: each sample to ~1e-9 of the peak (composite Gauss-Legendre in the scale-free
    variable, see the module docstring). ``integral_m_per_n`` is the trapezoid sum over
    j = 0 .. ceil(T/dt) plus the sqrt-start correction -zeta(-1/2) A0 dt^(3/2)
    - zeta(-3/2) A1 dt^(5/2) of the two leading terms A0 s^(1/2) + A1 s^(3/2) of g
    (about 0.2079 g(dt) dt, docs/theory/green.md, "The sqrt(s) start"; g(dt) dt/6 would correct the
    first interval only and leave ~2e-4 of the integral at dt = 5e-5 s, this leaves ~5e-9).

    Results are kept in a joblib disk cache under :func:`cache_dir` (key: every input and
    :data:`ALGORITHM_VERSION`); ``cache=False`` bypasses it, and an unwritable folder means the
    result is computed without it.

    ``offset_m`` = d = x_i - x_j (m, ahead positive) gives the cross Green's function
    g_ij(s): the deflection at time s under contact i after a unit impulse at contact j at
    time 0, both moving at V (the comment above :func:`_cross_green_samples` says how it is
    computed; :data:`GreenFunction.hat_weights_m_per_n` are its exact convolution weights,
    and ``integral_m_per_n`` is their sum). 0, the
    default, is the contact's own function above, computed and cached exactly as without the
    keyword; any other value is keyed in the cache with the offset.

    Raises ParameterError (naming the parameter key) for non-positive EI, m, k or dt, negative
    or overdamping c, a speed < 0 or >= the critical speed, a tolerance outside (0, 1e-2],
    or a non-finite offset.
    """
    started = time.perf_counter()
    ei, m, k, c, v = _check_track(
        bending_stiffness_nm2,
        mass_per_length_kg_per_m,
        foundation_stiffness_n_per_m2,
        foundation_damping_ns_per_m2,
        speed_ms,
    )
    n = green_samples(c, m, dt_s, tolerance)
    dt, tol = float(dt_s), float(tolerance)
    sigma = c / (2.0 * m)
    t_cut = truncation_time_s(sigma, tol)
    offset = _check_offset(offset_m)
    if offset != 0.0:
        return _cross_result(ei, m, k, c, v, dt, tol, offset, t_cut, cache, started)

    g, hit = _samples((ei, m, k, c, v, dt, tol, _cache_version()), cache)
    g.setflags(write=False)
    t = np.arange(n) * dt
    t.setflags(write=False)

    body = g[: n - 1]  # j = 0 .. ceil(T/dt)
    integral = dt * (body.sum() - 0.5 * body[-1]) + _sqrt_start_correction(ei, m, sigma, v, dt)
    i_peak = int(np.argmax(np.abs(g)))
    return GreenFunction(
        t_s=t,
        g_m_per_ns=g,
        dt_s=dt,
        speed_ms=v,
        tolerance=tol,
        truncation_time_s=t_cut,
        n_samples=n,
        integral_m_per_n=float(integral),
        peak_m_per_ns=float(g[i_peak]),
        peak_time_s=float(t[i_peak]),
        bending_stiffness_nm2=ei,
        mass_per_length_kg_per_m=m,
        foundation_stiffness_n_per_m2=k,
        foundation_damping_ns_per_m2=c,
        elapsed_s=time.perf_counter() - started,
        cache_hit=hit,
    )


# --------------------------------------------------------------------------------------------
# cross Green's functions: one contact's deflection from another contact's impulse
#
# Contacts ride at x_i + V t (x along the vehicle, ahead positive; the load moves towards +x).
# An impulse at contact j at t = 0 strikes the beam at x_j; at time s contact i is at
# x_i + V s, a distance V s + d ahead of the struck point (d = x_i - x_j), and each
# wavenumber's standing wave cos(b (x - x_j)) reaches it as cos(b (V s + d)):
#
#     g_ij(s) = (1/pi) Int_0^inf exp(-sigma s) sin(wd(b) s) cos(b (V s + d)) / (m wd(b)) db,
#
# the module docstring's formula with cs = (V s + d)/sqrt(a s) (I is even in cs, so |cs| is
# integrated). For d < 0 the receiving contact runs behind and passes over the struck point at
# s = -d/V. Int_0^inf g_ij ds is the steady deflection at distance d from a constant unit load
# moving at V, which on a damped foundation is larger behind the load than ahead
# (tests/test_cross_green.py against the closed form in tests/naive.py).
#
# For s -> 0 the phase W - cs u is stationary at u ~ cs/2, where it is ~ -cs^2/4: g_ij(s)
# rises as s^(3/2) under a chirp of phase d^2/(4 a s), and the first
# ~ |d| / (2 sqrt(a dt)) samples advance its phase by more than a radian a step (by
# d^2/(4 a dt) on the first: 1e2 rad at 1.8 m, 4e3 at 10.8 m at the paper's dt). No
# quadrature of the samples can give the convolution weights there. The weights are instead
# integrated mode by mode in closed form: for m >= 1 the hat of width dt about t = m dt takes
# e^(lambda s) to dt e^(lambda t) (sinh(x/2)/(x/2))^2, x = lambda dt, lambda = -sigma + i w
# (w = wd +- b V, the frequency the moving contact sees), and the half hat on [0, dt] takes it
# to dt e^(lambda dt) (1 - (1 + x) e^(-x))/x^2. In the scaled variable of the module docstring
# (at s = t, and at s = dt for m = 0):
#
#     c_m = dt exp(-sigma t) sqrt(t) / (pi M sqrt(a)) *   (M the mass per length)
#           Int_0^inf (1/(2W)) Sum_+- Im( e^(i (W +- cs u)) H(x+-) ) du,
#     x+- = -sigma dt + i (W +- cv u)/max(m, 1),   cv = V sqrt(t/a),
#
# H the factor above. The filter H falls as (w dt)^-2 where the chirp is faster than the step,
# so the weights are the exact integrals of g against the hats whatever the sampling; their
# sum is Int_0^T g ds to the quadrature's accuracy, with no start correction.
#
# Quadrature: the panels of _scaled_integral (8 Gauss-Legendre nodes, a bound on the fastest
# of the phases (1 + k/max(m,1)) W +- (cs + k cv/max(m,1)) u, k = -1, 0, 1, of the terms of H
# advancing by at most 2 pi a panel) up to U = max(24, 2 q^(1/4), 2 (|cs| + cv)), beyond every
# stationary point; past U each term of H by two terms of integration by parts (the terms are
# added in the stable form H on the panels, split only in the tail where |x| >= 576/m). For
# m <= 1 one term of H, the e^(lambda 0) one of the hat touching s = 0, has the linear phase
# +-(cs - cv) u = +-d u/sqrt(a dt) and no W: it falls only as u^-4 (m = 0) or u^-6 (m = 1), and
# is integrated on its own panels from U to _LINEAR_TAIL_SPAN/|cs - cv| (at most
# _LINEAR_TAIL_CAP), then by parts, so that d -> 0 stays exact too.

#: Bump with any change to the cross function's numbers: part of its cache key.
CROSS_ALGORITHM_VERSION = "cross-hat-1"
#: The linear-phase term of c_0, c_1 is integrated on panels up to where its phase
#: |cs - cv| u reaches this, then by parts; without oscillation (|d| small) up to the cap,
#: where what is left is below ~ 1/(6 u^3) ~ 1e-15.
_LINEAR_TAIL_SPAN = 2000.0
_LINEAR_TAIL_CAP = 6.0e4
#: the terms k = 0, 1, -1 of H, as numpy integers: numba types a Python int constant as a
#: literal and compiles _hat_term_tail once for each value it is called with
_K0, _K1, _KM1 = np.int64(0), np.int64(1), np.int64(-1)


@kernel(parallel=True)
def _cross_green_samples(
    t_s, sigma, w0sq, a, speed, offset, mass, u_min, phase_per_panel, x_gl, w_gl, order, out
):
    """out[j] = g_ij(t_s[j]) at offset d; ``order`` spreads the costly early samples
    (cs^2 panels each) over the threads."""
    scale = 1.0 / (math.pi * mass * math.sqrt(a))
    for i in prange(order.size):
        j = order[i]
        s = t_s[j]
        if s <= 0.0:
            out[j] = 0.0
        else:
            q = w0sq * s * s
            cs = abs(speed * s + offset) / math.sqrt(a * s)
            integral = _scaled_integral(q, cs, u_min, phase_per_panel, x_gl, w_gl)
            out[j] = math.exp(-sigma * s) * math.sqrt(s) * scale * integral


# 1/(2n+1)! for the series of sinh(z)/z
_S3, _S5, _S7, _S9, _S11, _S13, _S15 = (1.0 / math.factorial(2 * n + 1) for n in range(1, 8))


@kernel
def _hat_factor(x, first, sh_half, ch_half):
    """H(x), x = lambda dt: (sinh(x/2)/(x/2))^2 for a full hat, (1 - (1 + x) e^(-x))/x^2 for
    the half hat of c_0 (``first``); series near x = 0. ``sh_half``, ``ch_half``: sinh and
    cosh of Re(x)/2 = -sigma dt/2, the same for every x."""
    if first:
        if abs(x) < 0.5:
            # Sum_{n >= 2} (n - 1)/n! (-x)^(n - 2)
            y = -x
            p = 1.0 + 0.0j
            inv_fact = 0.5
            total = 0.0j
            for n in range(2, 24):
                total += (n - 1) * inv_fact * p
                p *= y
                inv_fact /= n + 1
            return total
        return (1.0 - (1.0 + x) * cmath.exp(-x)) / (x * x)
    z = 0.5 * x
    if z.real * z.real + z.imag * z.imag < 0.25:
        # sinh(z)/z = Sum_{n <= 7} z^(2n)/(2n+1)! (the next term is < 4e-19 for |z| < 1/2)
        z2 = z * z
        shz = 1.0 + z2 * (
            _S3 + z2 * (_S5 + z2 * (_S7 + z2 * (_S9 + z2 * (_S11 + z2 * (_S13 + z2 * _S15)))))
        )
    else:
        shz = complex(sh_half * math.cos(z.imag), ch_half * math.sin(z.imag)) / z
    return shz * shz


@kernel
def _hat_integrand(u, q, cs, cv, inv_m, sdt, first, sh_half, ch_half):
    """(1/(2W)) Sum_+- Im(e^(i (W +- cs u)) H(x+-)), x+- = -sigma dt + i (W +- cv u)/m."""
    u2 = u * u
    w = math.sqrt(u2 * u2 + q)
    hp = _hat_factor(complex(-sdt, (w + cv * u) * inv_m), first, sh_half, ch_half)
    hm = _hat_factor(complex(-sdt, (w - cv * u) * inv_m), first, sh_half, ch_half)
    pp = w + cs * u
    pm = w - cs * u
    return (
        math.sin(pp) * hp.real
        + math.cos(pp) * hp.imag
        + math.sin(pm) * hm.real
        + math.cos(pm) * hm.imag
    ) / (2.0 * w)


@kernel
def _hat_term_tail(u, q, cs, cv, inv_m, sdt, sgn, k, first):
    """Int_U^inf Im(A e^(i psi)) du by two terms of integration by parts, for the term k of H
    (e^(k x) times P_k(x)) on the branch ``sgn`` (+-): psi = W + sgn cs u + k (W + sgn cv u)/m,
    A = e^(-k sigma dt) P_k(x) / (2W)."""
    u2 = u * u
    w = math.sqrt(u2 * u2 + q)
    dw = 2.0 * u2 * u / w
    d2w = 6.0 * u2 / w - 4.0 * u2 * u2 * u2 / (w * w * w)
    x = complex(-sdt, (w + sgn * cv * u) * inv_m)
    dx = complex(0.0, (dw + sgn * cv) * inv_m)
    if first and k == -1:  # -(1 + x)/x^2
        p = -(1.0 + x) / (x * x)
        dp = 2.0 / (x * x * x) + 1.0 / (x * x)
    else:
        coef = -2.0 if k == 0 and not first else 1.0
        p = coef / (x * x)
        dp = -2.0 * coef / (x * x * x)
    damp = math.exp(-k * sdt)
    amp = damp * p / (2.0 * w)
    damp_du = damp * (dp * dx / (2.0 * w) - p * dw / (2.0 * w * w))
    rate = 1.0 + k * inv_m
    dpsi = rate * dw + sgn * (cs + k * cv * inv_m)
    d2psi = rate * d2w
    psi = rate * w + sgn * (cs + k * cv * inv_m) * u
    b = amp / dpsi
    db = damp_du / dpsi - amp * d2psi / (dpsi * dpsi)
    val = cmath.exp(1j * psi) * (1j * b - db / dpsi)
    return val.imag


@kernel
def _linear_term(u, q, cs, cv, sdt, sgn, first):
    """Im(A e^(i psi)) of the e^(lambda 0) term of c_0 or c_1 (m <= 1, scaled at s = dt):
    psi = sgn (cs - cv) u, A = e^(sigma dt) P(x)/(2W)."""
    u2 = u * u
    w = math.sqrt(u2 * u2 + q)
    x = complex(-sdt, w + sgn * cv * u)
    if first:
        p = -(1.0 + x) / (x * x)
    else:
        p = 1.0 / (x * x)
    val = math.exp(sdt) * p / (2.0 * w) * cmath.exp(1j * sgn * (cs - cv) * u)
    return val.imag


@kernel
def _hat_scaled_integral(q, cs, cv, m_index, sdt, u_min, phase_per_panel, x_gl, w_gl):
    """Int_0^inf (1/(2W)) Sum_+- Im(e^(i (W +- cs u)) H(x+-)) du for the weight c_m."""
    first = m_index == 0
    inv_m = 1.0 if m_index <= 1 else 1.0 / m_index
    acs = abs(cs)
    u_cut = max(u_min, 2.0 * math.sqrt(math.sqrt(q)), 2.0 * (acs + cv))
    n = x_gl.size
    sh_half = math.sinh(-0.5 * sdt)
    ch_half = math.cosh(-0.5 * sdt)
    rate = 2.0 * (1.0 + inv_m)
    cb = acs + cv * inv_m
    total = 0.0
    u = 0.0
    while u < u_cut:
        # every phase's rate is <= rate u + cb (W' <= 2u): rate h^2 + (rate u + cb) h = phase
        b = rate * u + cb
        h = (math.sqrt(b * b + 4.0 * rate * phase_per_panel) - b) / (2.0 * rate)
        if u + h > u_cut:
            h = u_cut - u
        half = 0.5 * h
        mid = u + half
        acc = 0.0
        for i in range(n):
            acc += w_gl[i] * _hat_integrand(
                mid + half * x_gl[i], q, cs, cv, inv_m, sdt, first, sh_half, ch_half
            )
        total += half * acc
        u += h
    # the tails of the terms of H that carry W in their phase
    for sgn in (1.0, -1.0):
        total += _hat_term_tail(u_cut, q, cs, cv, inv_m, sdt, sgn, _K0, first)
        if not first:
            total += _hat_term_tail(u_cut, q, cs, cv, inv_m, sdt, sgn, _K1, first)
        if m_index >= 2:
            total += _hat_term_tail(u_cut, q, cs, cv, inv_m, sdt, sgn, _KM1, first)
    if m_index <= 1:
        # the linear-phase term: panels to U2, then by parts (or nothing, if it barely turns)
        clin = abs(cs - cv)
        u_end = _LINEAR_TAIL_CAP
        if clin * _LINEAR_TAIL_CAP > _LINEAR_TAIL_SPAN:
            u_end = max(u_cut, _LINEAR_TAIL_SPAN / clin)
        u = u_cut
        while u < u_end:
            h = 0.5 * u
            if clin * h > phase_per_panel:
                h = phase_per_panel / clin
            if u + h > u_end:
                h = u_end - u
            half = 0.5 * h
            mid = u + half
            acc = 0.0
            for i in range(n):
                x = mid + half * x_gl[i]
                acc += w_gl[i] * (
                    _linear_term(x, q, cs, cv, sdt, 1.0, first)
                    + _linear_term(x, q, cs, cv, sdt, -1.0, first)
                )
            total += half * acc
            u += h
        if clin * u_end >= _LINEAR_TAIL_SPAN:
            for sgn in (1.0, -1.0):
                total += _hat_term_tail(u_end, q, cs, cv, 1.0, sdt, sgn, _KM1, first)
    return total


@kernel(parallel=True)
def _hat_weights(
    dt,
    n_weights,
    sigma,
    w0sq,
    a,
    speed,
    offset,
    mass,
    u_min,
    phase_per_panel,
    x_gl,
    w_gl,
    order,
    out,
):
    """out[m] = c_m = Int g_ij(s) hat_m(s) ds, m = 0 .. n_weights - 1 (``order`` as above)."""
    scale = dt / (math.pi * mass * math.sqrt(a))
    sdt = sigma * dt
    for i in prange(order.size):
        m = order[i]
        t = dt * max(m, 1)
        q = w0sq * t * t
        root = math.sqrt(a * t)
        cs = (speed * t + offset) / root
        cv = speed * t / root
        integral = _hat_scaled_integral(q, cs, cv, m, sdt, u_min, phase_per_panel, x_gl, w_gl)
        out[m] = math.exp(-sigma * t) * math.sqrt(t) * scale * integral


def _thread_order(n: int) -> np.ndarray:
    """0 .. n-1 reordered so that each thread's contiguous share of a prange holds every
    P-th index: the costly early samples and weights are spread over the P threads."""
    import numba

    p = max(1, int(numba.get_num_threads()))
    return np.ascontiguousarray(
        np.concatenate([np.arange(r, n, p) for r in range(p)]), dtype=np.int64
    )


def _evaluate_cross(
    t_s,
    ei,
    m,
    k,
    c,
    v,
    offset,
    *,
    u_min=_U_MIN,
    n_nodes=_GL_NODES,
    phase_per_panel=_PHASE_PER_PANEL,
):
    """g_ij at the times ``t_s`` for the offset d (validated inputs)."""
    shape = np.shape(t_s)
    t = np.ascontiguousarray(np.ravel(t_s), dtype=np.float64)
    sigma = c / (2.0 * m)
    w0sq = k / m - sigma * sigma
    a = math.sqrt(ei / m)
    x_gl, w_gl = arithmetic.leggauss(n_nodes)
    out = np.empty_like(t)
    _cross_green_samples(
        t,
        sigma,
        w0sq,
        a,
        v,
        float(offset),
        m,
        float(u_min),
        float(phase_per_panel),
        x_gl,
        w_gl,
        _thread_order(t.size),
        out,
    )
    return out.reshape(shape)


def _hat_weights_of(
    ei,
    m,
    k,
    c,
    v,
    dt,
    n_weights,
    offset,
    *,
    u_min=_U_MIN,
    n_nodes=_GL_NODES,
    phase_per_panel=_PHASE_PER_PANEL,
):
    """c_0 .. c_{n_weights-1} (validated inputs); quadrature settings exposed for tests."""
    sigma = c / (2.0 * m)
    w0sq = k / m - sigma * sigma
    a = math.sqrt(ei / m)
    x_gl, w_gl = arithmetic.leggauss(n_nodes)
    n = int(n_weights)
    out = np.empty(n)
    _hat_weights(
        float(dt),
        n,
        sigma,
        w0sq,
        a,
        v,
        float(offset),
        m,
        float(u_min),
        float(phase_per_panel),
        x_gl,
        w_gl,
        _thread_order(n),
        out,
    )
    return out


def _check_offset(offset_m) -> float:
    try:
        d = float(offset_m)
    except (TypeError, ValueError):
        raise ParameterError("offset_m", offset_m, "must be a number (m)") from None
    if not math.isfinite(d):
        raise ParameterError("offset_m", offset_m, "must be finite (m)")
    return d


def cross_hat_weights(
    bending_stiffness_nm2: float,
    mass_per_length_kg_per_m: float,
    foundation_stiffness_n_per_m2: float,
    foundation_damping_ns_per_m2: float,
    speed_ms: float,
    dt_s: float,
    n_weights: int,
    offset_m: float,
) -> np.ndarray:
    """The convolution weights c_m = Int_0^inf g_ij(s) hat_m(s) ds, m = 0 .. n_weights - 1,
    in m/N, of the Green's function at offset ``offset_m`` (d = x_i - x_j, ahead positive;
    0 allowed: the contact's own function, exactly, without its sqrt(s) start's quadrature
    error). hat_m is the hat of half-width dt about m dt; c_0's is the half hat 1 - s/dt on
    [0, dt], so that w_n = Sum_m c_m dQ_{n-m} for dQ linear on each step. Each wavenumber's
    damped wave is integrated against the hat in closed form (see the comment above
    :func:`_hat_factor`), so no sampling of g enters, and Sum_m c_m = Int_0^{(L+1) dt} g ds
    but for the last hat's half. Not cached (:func:`compute_green_function` caches them)."""
    ei, m, k, c, v = _check_track(
        bending_stiffness_nm2,
        mass_per_length_kg_per_m,
        foundation_stiffness_n_per_m2,
        foundation_damping_ns_per_m2,
        speed_ms,
    )
    dt = float(dt_s)
    if not (math.isfinite(dt) and dt > 0.0):
        raise ParameterError("run.dt_s", dt_s, "must be > 0")
    return _hat_weights_of(ei, m, k, c, v, dt, int(n_weights), _check_offset(offset_m))


def _cross_cache_version() -> str:
    """The cross function's cache version: the sample quadrature's, and the weights'."""
    return (
        f"{_cache_version()}:{CROSS_ALGORITHM_VERSION}:L{_LINEAR_TAIL_SPAN!r}:C{_LINEAR_TAIL_CAP!r}"
    )


def _sampled_cross_green(ei, m, k, c, v, dt, tolerance, offset, version):
    """(g_ij(j dt) for j = 0 .. ceil(T/dt) + 1, c_0 .. c_ceil(T/dt)); ``version`` only keys
    the cache."""
    global _computations
    _computations += 1
    sigma = c / (2.0 * m)
    n = math.ceil(truncation_time_s(sigma, tolerance) / dt) + 2
    g = _evaluate_cross(np.arange(n) * dt, ei, m, k, c, v, offset)
    g[0] = 0.0
    weights = _hat_weights_of(ei, m, k, c, v, dt, n - 1, offset)
    return g, weights


def _cross_samples(args, use_cache):
    """(g, weights, cache_hit) of :func:`_sampled_cross_green`, as :func:`_samples`."""
    (g, weights), hit = call_cached(_sampled_cross_green, args, use_cache, lambda: _computations)
    return np.array(g, dtype=np.float64), np.array(weights, dtype=np.float64), hit


def _cross_result(ei, m, k, c, v, dt, tol, offset, t_cut, cache, started):
    """:func:`compute_green_function` for an offset d != 0."""
    g, weights, hit = _cross_samples(
        (ei, m, k, c, v, dt, tol, offset, _cross_cache_version()), cache
    )
    return weighted_green_function(
        GreenFunction,
        g,
        weights,
        (ei, m, k, c),
        (v, dt, tol, t_cut, offset),
        started,
        hit,
        f"{ALGORITHM_VERSION}+{CROSS_ALGORITHM_VERSION}",
    )


def weighted_green_function(cls, g, weights, beam, run, started, hit, version, **extra):
    """A ``cls`` (:class:`GreenFunction` or a subclass) from samples ``g`` and exact hat
    weights ``weights`` (both made read-only), ``beam`` = (EI, m, k, c), ``run`` = (V, dt,
    tolerance, cut time, offset); ``extra`` holds a subclass's own fields."""
    ei, m, k, c = beam
    v, dt, tol, t_cut, offset = run
    n = int(g.size)
    g.setflags(write=False)
    weights.setflags(write=False)
    t = np.arange(n) * dt
    t.setflags(write=False)
    i_peak = int(np.argmax(np.abs(g)))
    return cls(
        t_s=t,
        g_m_per_ns=g,
        dt_s=dt,
        speed_ms=v,
        tolerance=tol,
        truncation_time_s=t_cut,
        n_samples=n,
        integral_m_per_n=float(np.sum(weights)),
        peak_m_per_ns=float(g[i_peak]),
        peak_time_s=float(t[i_peak]),
        bending_stiffness_nm2=ei,
        mass_per_length_kg_per_m=m,
        foundation_stiffness_n_per_m2=k,
        foundation_damping_ns_per_m2=c,
        elapsed_s=time.perf_counter() - started,
        cache_hit=hit,
        algorithm_version=version,
        offset_m=offset,
        hat_weights_m_per_n=weights,
        **extra,
    )
