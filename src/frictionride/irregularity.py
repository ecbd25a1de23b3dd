"""Vertical track irregularity r(x): the ORE B176 spectrum, synthetic and measured profiles.

Units and conventions
---------------------
- x is the distance along the track in m, measured from the start of the run; r(x) is the
  vertical irregularity in m, positive downward like every displacement in frictionride.
- Omega is the spatial angular frequency in rad/m (wavelength lambda = 2*pi/Omega in m).
- S(Omega) is the one-sided power spectral density in m^2/(rad/m), so the variance of r is
  Int_0^inf S dOmega. The ORE B176 amplitude A is in m*rad.
- Only the vertical ORE B176 amplitudes live here (:data:`LEVEL_AMPLITUDES_M_RAD`); the lateral
  ones (2.119e-7 and 6.125e-7 m*rad) belong to another spectrum and must not be used.

A :class:`Profile` is an immutable C2 cubic spline of r(x); the oscillator reads r and dr/dx
from it at any x, so a profile is a function of x only and never of the speed or time step.
"""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING

import numpy as np

from frictionride import arithmetic
from frictionride.errors import ParameterError, ProfileError
from frictionride.parameters import check_amplitude, check_band, check_seed

# the levels and the synthesis grid live in frictionride.standards (below the rules, which
# need them); re-exported here
from frictionride.standards import (  # noqa: F401
    _BASE_STEP_M,
    _SAMPLES_PER_WAVELENGTH,
    LEVEL_AMPLITUDES_M_RAD,
    MAX_SYNTHESIS_SAMPLES,
    SYNTHESIS_PERIOD_M,
    synthesis_grid,
)

if TYPE_CHECKING:  # scipy is imported where a spline is made: the CLI starts without it
    from scipy.interpolate import PPoly

__all__ = [
    "OMEGA_C_RAD_PER_M",
    "OMEGA_R_RAD_PER_M",
    "LEVEL_AMPLITUDES_M_RAD",
    "SYNTHESIS_PERIOD_M",
    "level_amplitude_m_rad",
    "ore_b176_psd",
    "band_variance_m2",
    "Profile",
    "synthesize",
    "check_profile_request",
    "profile_from_columns",
    "rescaled_to_rms",
]

OMEGA_C_RAD_PER_M = 0.8246
OMEGA_R_RAD_PER_M = 0.0206
# Gauss-Legendre nodes on [-1, 1]: 4 nodes integrate r^2 (degree 6 per piece) exactly.
_GL_NODES, _GL_WEIGHTS = arithmetic.leggauss(4)
# Relative slack on the profile's x range: x = V*n*dt may overshoot the end by rounding, and
# a measured file's x (written as decimals) may fall short of the run's ends by as much.
_RANGE_SLACK = 1e-9


# --------------------------------------------------------------------------------------
# Spectrum
# --------------------------------------------------------------------------------------


def _is_real_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


_check_amplitude = check_amplitude  # the rule is the parameters module's


def level_amplitude_m_rad(level: str) -> float:
    """Vertical ORE B176 amplitude A in m*rad of a named track level ("low" or "high")."""
    try:
        return LEVEL_AMPLITUDES_M_RAD[level]
    except (KeyError, TypeError):
        raise ParameterError(
            "irregularity.level", level, f"must be one of {sorted(LEVEL_AMPLITUDES_M_RAD)}"
        ) from None


def ore_b176_psd(omega_rad_per_m, amplitude_m_rad):
    """One-sided ORE B176 vertical PSD S(Omega) in m^2/(rad/m); Omega in rad/m (array-like).

    S = A*Omega_c^2 / ((Omega^2 + Omega_r^2) * (Omega^2 + Omega_c^2)).
    """
    a = _check_amplitude(amplitude_m_rad)
    w2 = np.square(np.asarray(omega_rad_per_m, dtype=float))
    wc2 = OMEGA_C_RAD_PER_M**2
    return a * wc2 / ((w2 + OMEGA_R_RAD_PER_M**2) * (w2 + wc2))


def _atan_difference(w1, w2, w0):
    """atan(w2/w0) - atan(w1/w0) for 0 <= w1 <= w2 (w2 may be inf), without cancellation."""
    finite = np.isfinite(w2)
    w2f = np.where(finite, w2, 0.0)
    # atan(b) - atan(a) = atan((b - a)/(1 + a*b)) for a*b >= 0; at b = inf it is atan(1/a).
    return np.where(
        finite,
        arithmetic.transcendental("arctan2", np.arctan2, w0 * (w2f - w1), w0 * w0 + w1 * w2f),
        arithmetic.transcendental("arctan2", np.arctan2, w0, w1),
    )


def band_variance_m2(amplitude_m_rad, omega_1, omega_2):
    """Variance in m^2 of the ORE B176 spectrum between Omega_1 and Omega_2 (rad/m).

    The closed form of docs/theory/irregularity.md, Int_{Omega_1}^{Omega_2} S dOmega =
    A*Omega_c^2/(Omega_c^2 - Omega_r^2) * [atan(W/Omega_r)/Omega_r - atan(W/Omega_c)/Omega_c],
    with the arctangent differences taken in a form that keeps full relative precision even
    for very narrow bands. Array-like omegas broadcast; 0 <= omega_1 <= omega_2 <= inf.
    """
    a = _check_amplitude(amplitude_m_rad)
    w1 = np.asarray(omega_1, dtype=float)
    w2 = np.asarray(omega_2, dtype=float)
    if not (np.all(np.isfinite(w1)) and np.all(w1 >= 0) and np.all(w2 >= w1)):
        raise ValueError(
            f"band_variance_m2 needs 0 <= omega_1 <= omega_2 (omega_1 finite); got "
            f"omega_1={omega_1!r}, omega_2={omega_2!r}"
        )
    wc, wr = OMEGA_C_RAD_PER_M, OMEGA_R_RAD_PER_M
    factor = a * wc * wc / (wc * wc - wr * wr)
    result = factor * (_atan_difference(w1, w2, wr) / wr - _atan_difference(w1, w2, wc) / wc)
    return result[()] if result.ndim == 0 else result


# --------------------------------------------------------------------------------------
# Profile
# --------------------------------------------------------------------------------------


def _frozen(pp: PPoly) -> PPoly:
    pp.c.flags.writeable = False
    pp.x.flags.writeable = False
    return pp


class Profile:
    """Immutable C2 cubic spline of the irregularity r(x) in m, x in m.

    Evaluate with ``profile(x_m)`` (r in m) and ``profile.slope(x_m)`` (dr/dx, dimensionless);
    both are vectorised and accept x in [x_min_m, x_max_m] (plus a relative 1e-9 of the range,
    so that x = V*n*dt at the last step does not trip over rounding). ``source`` says where
    the profile came from: "ore_b176 seed=..." or the path of a measured file.

    Build one with :func:`synthesize`, :func:`profile_from_columns` (a file's columns, as
    :func:`frictionride.profile_file.read_profile` reads them) or :meth:`from_samples`.
    """

    __slots__ = ("_pp", "_dpp", "_x_min_m", "_x_max_m", "_source")

    def __init__(self, pp: PPoly, x_min_m: float, x_max_m: float, source: str):
        if not (pp.x[0] <= x_min_m < x_max_m <= pp.x[-1]):
            raise ValueError(
                f"Profile range [{x_min_m}, {x_max_m}] m must lie inside the spline's "
                f"breakpoints [{pp.x[0]}, {pp.x[-1]}] m"
            )
        object.__setattr__(self, "_pp", _frozen(pp))
        object.__setattr__(self, "_dpp", _frozen(pp.derivative()))
        object.__setattr__(self, "_x_min_m", float(x_min_m))
        object.__setattr__(self, "_x_max_m", float(x_max_m))
        object.__setattr__(self, "_source", str(source))

    @classmethod
    def from_samples(cls, x_m, r_m, *, source: str, x_max_m: float | None = None) -> Profile:
        """Not-a-knot cubic spline through samples r_m (m) at strictly increasing x_m (m).

        The profile covers [x_m[0], x_m[-1]], or [x_m[0], x_max_m] for an x_max_m beyond the
        last sample: the spline's last piece continues there (C2, the cubic through the last
        samples); at least 4 finite samples are needed.
        """
        x = np.array(x_m, dtype=float)
        r = np.array(r_m, dtype=float)
        if x.ndim != 1 or x.shape != r.shape or x.size < 4:
            raise ValueError("x_m and r_m must be 1-d arrays of equal length >= 4")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(r))):
            raise ValueError("x_m and r_m must be finite")
        if not np.all(np.diff(x) > 0):
            raise ValueError("x_m must be strictly increasing")
        from scipy.interpolate import CubicSpline, PPoly

        spline = CubicSpline(x, r, bc_type="not-a-knot", extrapolate=True)
        breakpoints = spline.x.copy()
        x_max = x[-1] if x_max_m is None else max(float(x_max_m), x[-1])
        breakpoints[-1] = x_max  # each piece is a polynomial in x - its left end
        pp = PPoly.construct_fast(spline.c.copy(), breakpoints, extrapolate=True)
        return cls(pp, x[0], x_max, source)

    def __setattr__(self, name, value):
        raise AttributeError(f"Profile is immutable (cannot set {name!r})")

    def __delattr__(self, name):
        raise AttributeError(f"Profile is immutable (cannot delete {name!r})")

    def __repr__(self) -> str:
        return (
            f"Profile(source={self._source!r}, x_min_m={self._x_min_m:g}, "
            f"x_max_m={self._x_max_m:g})"
        )

    @property
    def x_min_m(self) -> float:
        return self._x_min_m

    @property
    def x_max_m(self) -> float:
        return self._x_max_m

    @property
    def source(self) -> str:
        return self._source

    def _checked_x(self, x_m) -> np.ndarray:
        x = np.asarray(x_m, dtype=float)
        if x.size:
            slack = _RANGE_SLACK * (self._x_max_m - self._x_min_m)
            lo, hi = np.min(x), np.max(x)
            if not (lo >= self._x_min_m - slack and hi <= self._x_max_m + slack):
                raise ValueError(
                    f"x_m in [{lo}, {hi}] m is outside the profile "
                    f"[{self._x_min_m}, {self._x_max_m}] m ({self._source})"
                )
        return x

    @staticmethod
    def _out(values: np.ndarray):
        return float(values) if values.ndim == 0 else values

    def __call__(self, x_m):
        """r(x) in m at x_m in m (scalar in, float out; array in, array out)."""
        return self._out(self._pp(self._checked_x(x_m)))

    def slope(self, x_m):
        """dr/dx (m/m) at x_m in m."""
        return self._out(self._dpp(self._checked_x(x_m)))

    def _window(self, x0_m, x1_m) -> tuple[float, float]:
        x0, x1 = float(x0_m), float(x1_m)
        self._checked_x([x0, x1])
        if not x0 < x1:
            raise ValueError(f"window needs x0 < x1, got [{x0}, {x1}] m")
        return x0, x1

    def rms_m(self, x0_m, x1_m) -> float:
        """sqrt((1/(x1-x0)) * Int_{x0}^{x1} r^2 dx) in m.

        Evaluated on the Gauss-Legendre grid of 4 nodes per spline piece, which integrates
        the piecewise degree-6 polynomial r^2 exactly (to rounding).
        """
        x0, x1 = self._window(x0_m, x1_m)
        bp = self._pp.x
        inner = bp[np.searchsorted(bp, x0, "right") : np.searchsorted(bp, x1, "left")]
        edges = np.concatenate(([x0], inner, [x1]))
        half = 0.5 * np.diff(edges)
        mid = edges[:-1] + half
        nodes = mid[:, None] + half[:, None] * _GL_NODES[None, :]
        r = self._pp(nodes)
        mean_square = np.sum(half[:, None] * _GL_WEIGHTS[None, :] * r * r) / (x1 - x0)
        return math.sqrt(mean_square)

    def peak_m(self, x0_m, x1_m) -> float:
        """max |r| over [x0, x1] in m: exact, from the zeros of the spline's derivative."""
        x0, x1 = self._window(x0_m, x1_m)
        bp = self._dpp.x
        # only the pieces that meet the window (clipped to the outermost pieces)
        j0 = min(max(np.searchsorted(bp, x0, "right") - 1, 0), bp.size - 2)
        j1 = min(max(np.searchsorted(bp, x1, "left"), j0 + 1), bp.size - 1)
        piece = type(self._dpp).construct_fast(self._dpp.c[:, j0:j1], bp[j0 : j1 + 1], False)
        roots = piece.roots(discontinuity=False, extrapolate=False)
        roots = roots[np.isfinite(roots) & (roots > x0) & (roots < x1)]
        candidates = np.concatenate(([x0, x1], roots))
        return float(np.max(np.abs(self._pp(candidates))))

    def scaled(self, factor) -> Profile:
        """This profile times a finite real factor."""
        if not _is_real_number(factor) or not math.isfinite(factor):
            raise ValueError(f"scale factor must be a finite real number, got {factor!r}")
        pp = type(self._pp).construct_fast(self._pp.c * float(factor), self._pp.x.copy(), True)
        return Profile(pp, self._x_min_m, self._x_max_m, f"{self._source} *{factor:.6g}")


# --------------------------------------------------------------------------------------
# Synthesis
# --------------------------------------------------------------------------------------


def synthesize(amplitude_m_rad, wavelength_min_m, wavelength_max_m, seed, length_m) -> Profile:
    """ORE B176 profile on [0, length_m] (m) by harmonic superposition, drawn in space.

    r(x) = Sum_k a_k cos(Omega_k x + phi_k), Omega_k = k*dOmega, dOmega = 2*pi/P, k >= 1,
    over the band 2*pi/wavelength_max_m <= Omega <= 2*pi/wavelength_min_m. Each line carries
    the exact variance of its bin, a_k^2/2 = Int S over [(k-1/2), (k+1/2)]*dOmega clipped to
    the band (closed form :func:`band_variance_m2`), so the expected mean square equals the
    band variance exactly, however coarse the bins. phi_k = 2*pi*u_k, where u_1, u_2, ... are
    the successive draws of ``numpy.random.default_rng(seed).random()``: line k has the same
    phase whatever the band, the length or the step.

    Period: P = 8192 m (:data:`SYNTHESIS_PERIOD_M`) for every length_m <= 8192 m, so for a
    given (amplitude, band, seed) the profile of a shorter run is, bit for bit, the start of
    the profile of a longer one. For length_m > 8192 m, P becomes the next power of two
    >= length_m and the profile is a different draw. r is P-periodic; wavelength_max_m must
    not exceed P.

    Sampling and interpolation: one inverse real FFT gives r on x_n = n*h over a whole period,
    h = 0.1 m halved until h <= wavelength_min_m/30 (0.1 m for the usual 3 m). The spectrum is
    divided by that of the cubic B-spline, (2 + cos(Omega*h))/3, so the same FFT yields the
    coefficients of the periodic C2 cubic spline through the samples; its restriction to
    [0, length_m] is local and does not depend on length_m. Interpolation error (gain of the
    line itself plus images at Omega +- 2*pi/h, error ~ (Omega*h)^4 in r, ~ (Omega*h)^3 in
    dr/dx): a line with 30 samples per wavelength is reproduced to ~5e-6 of its amplitude in r
    and ~1e-4 in dr/dx (~3e-7 and ~1e-5 at 60 samples); for the 3-120 m band, where the
    shortest waves carry little of the variance, the largest error in r is ~4e-7 of the RMS
    of r and that in dr/dx ~5e-5 of the RMS of dr/dx.

    Inputs: amplitude_m_rad > 0 (m*rad), 0 < wavelength_min_m < wavelength_max_m (m), seed an
    integer >= 0, length_m > 0 (m). Raises ParameterError naming the key.
    """
    # the rules are the parameters module's (the same functions resolve() applies)
    amplitude = _check_amplitude(amplitude_m_rad)
    seed = check_seed(seed)
    check_band(wavelength_min_m, wavelength_max_m, length_m)
    length_m, wavelength_min_m = float(length_m), float(wavelength_min_m)
    wavelength_max_m = float(wavelength_max_m)
    period_m, step_m = synthesis_grid(length_m, wavelength_min_m)
    n_samples = round(period_m / step_m)

    d_omega = 2 * math.pi / period_m
    omega_lo = 2 * math.pi / wavelength_max_m
    omega_hi = 2 * math.pi / wavelength_min_m
    k_lo = max(1, math.floor(omega_lo / d_omega + 0.5))
    k_hi = math.ceil(omega_hi / d_omega - 0.5)
    k = np.arange(k_lo, k_hi + 1)
    edge_lo = np.maximum((k - 0.5) * d_omega, omega_lo)
    edge_hi = np.minimum((k + 0.5) * d_omega, omega_hi)
    line_variance = band_variance_m2(amplitude, edge_lo, np.maximum(edge_hi, edge_lo))
    line_amplitude = np.sqrt(2 * line_variance)

    phase = 2 * math.pi * np.random.default_rng(seed).random(k_hi)[k_lo - 1 :]
    spectrum = np.zeros(n_samples // 2 + 1, dtype=complex)
    bspline_gain = (2 + arithmetic.transcendental("cos", np.cos, k * d_omega * step_m)) / 3
    rotation = arithmetic.transcendental("exp", np.exp, 1j * phase)
    spectrum[k] = (0.5 * n_samples) * line_amplitude / bspline_gain * rotation
    coef = arithmetic.fft(np.fft.irfft, spectrum, n=n_samples)

    # Pieces [i*h, (i+1)*h] for i = 0 .. n_pieces-1; one spare piece past length_m.
    n_pieces = math.ceil(length_m / step_m * (1 - 1e-12)) + 1
    idx = np.arange(-1, n_pieces + 2) % n_samples
    c = coef[idx]
    cm, c0, cp, cpp = c[:-3], c[1:-2], c[2:-1], c[3:]
    pp_coef = np.empty((4, n_pieces))
    pp_coef[0] = (-cm + 3 * c0 - 3 * cp + cpp) / (6 * step_m**3)
    pp_coef[1] = (cm - 2 * c0 + cp) / (2 * step_m**2)
    pp_coef[2] = (cp - cm) / (2 * step_m)
    pp_coef[3] = (cm + 4 * c0 + cp) / 6
    breakpoints = np.arange(n_pieces + 1) * step_m
    from scipy.interpolate import PPoly

    pp = PPoly.construct_fast(pp_coef, breakpoints, True)
    source = (
        f"ore_b176 seed={seed} A={amplitude:g} m*rad "
        f"band={wavelength_min_m:g}-{wavelength_max_m:g} m"
    )
    return Profile(pp, 0.0, length_m, source)


# --------------------------------------------------------------------------------------
# Measured profiles and rescaling
# --------------------------------------------------------------------------------------


def _length(name: str, value, *, positive: bool = True) -> float:
    """A length in m: finite and > 0 (or >= 0)."""
    ok = _is_real_number(value) and math.isfinite(value)
    if not (ok and (value > 0 if positive else value >= 0)):
        relation = ">" if positive else ">="
        raise ParameterError(name, value, f"must be a finite number {relation} 0 in m")
    return float(value)


def check_profile_request(length_m, lead_in_m=None, reach_m=None):
    """``(length_m, lead_in_m, reach_m)`` of a measured profile's run, checked
    (:func:`profile_from_columns`)."""
    length_m = _length("length_m", length_m)
    if lead_in_m is not None:
        lead_in_m = _length("lead_in_m", lead_in_m, positive=False)
        if lead_in_m >= length_m:
            raise ParameterError("lead_in_m", lead_in_m, f"must be < length_m = {length_m!r} m")
    if reach_m is not None:
        reach_m = _length("reach_m", reach_m)
        if reach_m < length_m:
            raise ParameterError("reach_m", reach_m, f"must be >= length_m = {length_m!r} m")
    return length_m, lead_in_m, reach_m


def profile_from_columns(x, r, source: str, length_m, *, lead_in_m=None, reach_m=None) -> Profile:
    """A measured profile from its columns ``x_m`` and ``r_m`` as read from the file
    ``source`` (:func:`frictionride.profile_file.read_profile` reads them).

    ``x`` (m, strictly increasing, from the start of the run) and ``r`` (m, positive
    downward); at least 4 finite rows covering [0, length_m]: the run's length, its lead-in
    ``lead_in_m`` (m, named in the error when given) and then its evaluated section. Either
    end may miss by a relative 1e-9 of length_m (x written with rounding). Interpolated by a
    not-a-knot cubic spline (C2); the profile spans the file's x range, and up to ``reach_m``
    (m, >= length_m) where the run reads beyond the file's end: the time grid's last step,
    x = V*n*dt, can fall up to a step and a half past length_m, and there the spline's last
    piece continues. Raises ProfileError (key irregularity.profile_path, value the path)
    saying what is wrong.
    """

    def fail(reason: str):
        raise ProfileError("irregularity.profile_path", source, reason)

    length_m, lead_in_m, reach_m = check_profile_request(length_m, lead_in_m, reach_m)
    columns = {}
    for name, values in (("x_m", x), ("r_m", r)):
        values = np.asarray(values, dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            fail(
                f"column {name!r} has {bad.size} NaN/inf value(s), first at row {bad[0]} "
                f"(value {float(values[bad[0]])!r})"
            )
        columns[name] = values
    x, r = columns["x_m"], columns["r_m"]
    if x.size < 4:
        fail(f"has {x.size} point(s); a cubic spline needs at least 4")
    step = np.diff(x)
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        i = bad[0]
        fail(
            f"x_m is not strictly increasing: row {i + 1} has x_m={float(x[i + 1])!r} <= "
            f"{float(x[i])!r}"
        )
    slack = _RANGE_SLACK * length_m
    if x[0] > slack or x[-1] < length_m - slack:
        if lead_in_m is None:
            why = "the run's length"
        else:
            why = (
                f"x from the start of the run: the lead-in of {lead_in_m!r} m, then the "
                f"evaluated section of {length_m - lead_in_m:.12g} m"
            )
        fail(
            f"too short: x_m spans [{float(x[0])!r}, {float(x[-1])!r}] m but must cover "
            f"[0, {length_m!r}] m ({why})"
        )
    return Profile.from_samples(x, r, source=source, x_max_m=reach_m)


def rescaled_to_rms(profile: Profile, rms_m, x0_m, x1_m) -> Profile:
    """``profile`` scaled so that its RMS over [x0_m, x1_m] (m) equals rms_m (m)."""
    if not _is_real_number(rms_m) or not (math.isfinite(rms_m) and rms_m > 0):
        raise ParameterError(
            "irregularity.rms_mm",
            rms_m * 1e3 if _is_real_number(rms_m) else rms_m,
            "must be a finite number > 0 (mm)",
        )
    current = profile.rms_m(x0_m, x1_m)
    if not current > 0:
        raise ParameterError(
            "irregularity.rms_mm",
            rms_m * 1e3,
            f"cannot rescale: the profile is zero on [{x0_m}, {x1_m}] m ({profile.source})",
        )
    return profile.scaled(rms_m / current)
