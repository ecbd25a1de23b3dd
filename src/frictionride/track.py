"""Green's function of the track at the moving contact point.

An infinite Euler-Bernoulli beam (bending stiffness EI, mass per length m) on a Kelvin-Voigt
foundation (stiffness k, damping c per length) takes a unit vertical impulse at the contact
point at time 0; ``g(s)`` is the deflection, at time ``s``, of the point that has moved on with
the load at speed V (docs/model.md, "Beam Green's function at the contact point"):

    g(s) = (1/pi) Int_0^inf exp(-sigma s) sin(wd(b) s) cos(b V s) / (m wd(b)) db,
    sigma = c/(2m),  wd(b)^2 = (EI b^4 + k)/m - sigma^2.

With u = b sqrt(a s), a = sqrt(EI/m), w0^2 = k/m - sigma^2 this is

    g(s) = exp(-sigma s) sqrt(s) / (pi m sqrt(a)) * I(q, cs),
    I    = Int_0^inf sin(W)/W cos(cs u) du,  W = sqrt(u^4 + q),  q = (w0 s)^2,  cs = V sqrt(s/a),

an integrand with no scale left, which the compiled kernel below integrates panel by panel.
Units: SI throughout; ``g`` in m/(N s) (deflection per unit impulse).
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._jit import kernel, prange
from .errors import ParameterError
from . import parameters as _rules
from .parameters import check_track, green_samples

__all__ = [
    "ALGORITHM_VERSION",
    "GreenFunction",
    "cache_dir",
    "compute_green_function",
    "critical_speed_ms",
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


def _check_track(bending_stiffness_nm2, mass_per_length_kg_per_m, foundation_stiffness_n_per_m2,
                 foundation_damping_ns_per_m2, speed_ms):
    """Validated floats (EI, m, k, c, V) by :func:`frictionride.parameters.check_track`."""
    return check_track(bending_stiffness_nm2, mass_per_length_kg_per_m,
                       foundation_stiffness_n_per_m2, foundation_damping_ns_per_m2, speed_ms)


# --------------------------------------------------------------------------------------------
# evaluation


def _evaluate(t_s, ei, m, k, c, v, *, u_min=_U_MIN, n_nodes=_GL_NODES,
              phase_per_panel=_PHASE_PER_PANEL):
    """g at the times ``t_s`` (validated inputs); quadrature settings exposed for tests."""
    shape = np.shape(t_s)
    t = np.ascontiguousarray(np.ravel(t_s), dtype=np.float64)
    sigma = c / (2.0 * m)
    w0sq = k / m - sigma * sigma
    a = math.sqrt(ei / m)
    x_gl, w_gl = np.polynomial.legendre.leggauss(int(n_nodes))
    out = np.empty_like(t)
    _green_samples(t, sigma, w0sq, a, v, m, float(u_min), float(phase_per_panel), x_gl, w_gl,
                   out)
    return out.reshape(shape)


def green_function_at(times_s, bending_stiffness_nm2: float, mass_per_length_kg_per_m: float,
                      foundation_stiffness_n_per_m2: float, foundation_damping_ns_per_m2: float,
                      speed_ms: float) -> np.ndarray:
    """g(s) in m/(N s) at arbitrary times ``times_s`` (s; g = 0 for s <= 0), not cached."""
    ei, m, k, c, v = _check_track(bending_stiffness_nm2, mass_per_length_kg_per_m,
                                  foundation_stiffness_n_per_m2, foundation_damping_ns_per_m2,
                                  speed_ms)
    t = np.asarray(times_s, dtype=np.float64)
    if not np.all(np.isfinite(t)):
        raise ParameterError("times_s", "non-finite", "times must be finite")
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


def cache_dir() -> Path:
    """``$FRICTIONRIDE_CACHE_DIR``, else ``$XDG_CACHE_HOME/frictionride``, else
    ``~/.cache/frictionride``."""
    explicit = os.environ.get("FRICTIONRIDE_CACHE_DIR")
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "frictionride"


_memorized: dict = {}


def cached_function(fn, folder: Path | None = None):
    """``fn`` memorized by joblib under ``folder`` (default :func:`cache_dir`), or None if the
    folder cannot be written (then the caller computes without a cache)."""
    folder = cache_dir() if folder is None else folder
    key = (str(folder), fn.__module__, fn.__qualname__)
    if key in _memorized:
        return _memorized[key]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return None  # not cached this time; checked again on the next call
    import joblib

    func = joblib.Memory(location=str(folder), verbose=0).cache(fn)
    _memorized[key] = func
    return func


def _cached_function(folder: Path):
    """The joblib-memorized ``_sampled_green`` under ``folder``, or None if it is unusable."""
    return cached_function(_sampled_green, folder)


def _samples(args, use_cache):
    """(g, cache_hit)."""
    if use_cache:
        func = _cached_function(cache_dir())
        if func is not None:
            before = _computations
            try:
                g = func(*args)
            except OSError:
                pass  # the cache went away or filled the disk: compute without it
            else:
                return np.array(g, dtype=np.float64), _computations == before
    return _sampled_green(*args), False


# --------------------------------------------------------------------------------------------
# public result


@dataclass(frozen=True, eq=False)
class GreenFunction:
    """Sampled Green's function g(j dt), j = 0 .. n_samples-1, of the track at the moving
    contact point; ``g_m_per_ns[0] = 0``. Arrays are read-only.

    ``integral_m_per_n`` is Int_0^T g ds (m/N) from the samples: trapezoid rule plus the
    correction for the sqrt(s) start (see :func:`compute_green_function`).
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

    @property
    def decay_rate_per_s(self) -> float:
        return decay_rate_per_s(self.mass_per_length_kg_per_m, self.foundation_damping_ns_per_m2)

    @property
    def critical_speed_ms(self) -> float:
        return critical_speed_ms(self.bending_stiffness_nm2, self.mass_per_length_kg_per_m,
                                 self.foundation_stiffness_n_per_m2)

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
        }


# Near s = 0, g(s) = A0 s^(1/2) + A1 s^(3/2) + O(s^(5/2)) with the free-beam coefficient
# A0 = 1/(sqrt(2 pi) m^(3/4) EI^(1/4)) and A1 = -A0 (sigma + V^2/(4a)) (the exp(-sigma s) factor
# and the s-dependence of cos(cs u), with Int sin(u^2)/u^2 = 2 Int sin(u^2) = sqrt(pi/2)).
# A trapezoid sum of A s^p on step h starting at 0 is short of the integral by
# -zeta(-p) A h^(p+1) (generalised Euler-Maclaurin, Navot 1961). For p = 1/2 that is
# 0.2079 A0 h^(3/2) (docs/model.md, "The sqrt(s) start"); g(dt)*dt/6 is the first interval's
# share of it only (the concave start makes the next intervals short too) and leaves 1.9e-4
# of the integral at the paper's dt; with both terms below the rest is ~5e-9.
_ZETA_M_HALF = -0.2078862249773545  # zeta(-1/2)
_ZETA_M_THREE_HALVES = -0.02548520188983305  # zeta(-3/2)


def _sqrt_start_correction(ei, m, sigma, v, dt):
    """What the trapezoid sum of g on step dt misses of Int g ds, in m/N."""
    a0 = 1.0 / (math.sqrt(2.0 * math.pi) * m ** 0.75 * ei ** 0.25)
    a1 = -a0 * (sigma + v * v / (4.0 * math.sqrt(ei / m)))
    return -_ZETA_M_HALF * a0 * dt ** 1.5 - _ZETA_M_THREE_HALVES * a1 * dt ** 2.5


def compute_green_function(bending_stiffness_nm2: float, mass_per_length_kg_per_m: float,
                           foundation_stiffness_n_per_m2: float,
                           foundation_damping_ns_per_m2: float, speed_ms: float, dt_s: float,
                           tolerance: float = 1e-10, cache: bool = True) -> GreenFunction:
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
    (about 0.2079 g(dt) dt, docs/model.md, "The sqrt(s) start"; g(dt) dt/6 would correct the
    first interval only and leave ~2e-4 of the integral at dt = 5e-5 s, this leaves ~5e-9).

    Results are kept in a joblib disk cache under :func:`cache_dir` (key: every input and
    :data:`ALGORITHM_VERSION`); ``cache=False`` bypasses it, and an unwritable folder means the
    result is computed without it.

    Raises ParameterError (naming the parameter key) for non-positive EI, m, k or dt, negative
    or overdamping c, a speed < 0 or >= the critical speed, or a tolerance outside (0, 1e-2].
    """
    started = time.perf_counter()
    ei, m, k, c, v = _check_track(bending_stiffness_nm2, mass_per_length_kg_per_m,
                                  foundation_stiffness_n_per_m2, foundation_damping_ns_per_m2,
                                  speed_ms)
    n = green_samples(c, m, dt_s, tolerance)
    dt, tol = float(dt_s), float(tolerance)
    sigma = c / (2.0 * m)
    t_cut = truncation_time_s(sigma, tol)

    g, hit = _samples((ei, m, k, c, v, dt, tol, _cache_version()), cache)
    g.setflags(write=False)
    t = np.arange(n) * dt
    t.setflags(write=False)

    body = g[: n - 1]  # j = 0 .. ceil(T/dt)
    integral = dt * (body.sum() - 0.5 * body[-1]) + _sqrt_start_correction(ei, m, sigma, v, dt)
    i_peak = int(np.argmax(np.abs(g)))
    return GreenFunction(
        t_s=t, g_m_per_ns=g, dt_s=dt, speed_ms=v, tolerance=tol, truncation_time_s=t_cut,
        n_samples=n, integral_m_per_n=float(integral), peak_m_per_ns=float(g[i_peak]),
        peak_time_s=float(t[i_peak]), bending_stiffness_nm2=ei, mass_per_length_kg_per_m=m,
        foundation_stiffness_n_per_m2=k, foundation_damping_ns_per_m2=c,
        elapsed_s=time.perf_counter() - started, cache_hit=hit,
    )
