"""Ride comfort indices of a vertical car body acceleration: the Wb frequency-weighted RMS
and the Sperling ride index Wz.

Wb comes in the two parameter sets published under that name (:data:`WB_WEIGHTINGS`):
``"en12299"`` (the default), the railway comfort standard's set as railway comfort codes
implement it, and ``"iso2631"``, the set of ISO 2631-4 and ISO 8041. They share their corner
frequencies and step gains and differ in the Q of the acceleration-velocity transition and
of the upward step: the EN 12299 magnitude is up to 8 % below the ISO one (at 4 Hz) and 13 %
above it (at 17 Hz).

Both indices work on the acceleration resampled to a working rate of 1000-2000 Hz (an
integer decimation or interpolation factor, anti-alias FIR of :func:`resampling_filter`):
1000 Hz exactly for the kernel's 20 kHz. Nothing the two weightings let through lies above a
few hundred hertz, and the cost of an index is then set by the resampling, a few
milliseconds for a run of 10^6 samples.

The Wb filter needs :func:`wb_settling_s` (3.89 s) to forget its start. A simulation runs a
lead-in before the evaluated section and hands over both (:func:`indices` with
``evaluate_from``): the filter settles on the lead-in and the RMS covers exactly the
section. A measured signal without a lead-in (:func:`a_wb_rms_ms2` without ``lead_in_s``)
has its first 3.89 s discarded instead.

``fs_hz`` is a sampling rate in Hz, accelerations are in m/s^2. Inputs that cannot give an
index (rate below :data:`MIN_RATE_HZ`, a signal shorter than an index needs) raise
:class:`~frictionride.errors.ParameterError` naming the argument; :func:`indices` returns
NaN for them instead, as the run summary wants.
"""

from __future__ import annotations

import math
import operator
from functools import lru_cache

import numpy as np

from . import arithmetic
from .errors import ParameterError

# the Wb weightings as published live in frictionride.standards (below the rules, which
# need the settling time); re-exported here, where the indices are
from .standards import (  # noqa: F401
    WB_BUTTERWORTH_Q,
    WB_DEFAULT,
    WB_EN12299,
    WB_ISO2631,
    WB_SETTLING_TOLERANCE,
    WB_WEIGHTINGS,
    WbWeighting,
    _omega,
    wb_parameters,
    wb_response,
    wb_sections,
    wb_settling_s,
)

#: Lowest sampling rate accepted for either index.
MIN_RATE_HZ = 250.0
#: The working rate lies in [WORK_RATE_HZ, 2 WORK_RATE_HZ).
WORK_RATE_HZ = 1000.0
#: Band the resampling keeps flat (0.1 % ripple) and free of aliases (-60 dB).
KEPT_BAND_HZ = 150.0
_ALIAS_ATTENUATION_DB = 60.0


#: Shortest evaluated stretch of the Wb-weighted signal: one period at 0.5 Hz.
WB_MIN_EVALUATED_S = 2.0

# --- Sperling (vertical) ----------------------------------------------------------------
#: Band of the Sperling index (Hz).
SPERLING_BAND_HZ = (0.5, 40.0)
#: Shortest signal for Wz: two periods of the lowest band frequency (0.25 Hz resolution).
SPERLING_MIN_DURATION_S = 4.0
#: Wz = SPERLING_FACTOR * (Int B^2 G df)^0.15, G one-sided in (m/s^2)^2/Hz: (2 * 100^2)^0.15,
#: 2 for the amplitude of a sine from its one-sided power, 100 for cm/s^2 (see sperling_wz).
SPERLING_FACTOR = (2.0 * 100.0**2) ** 0.15


def wb_sos(fs_hz: float, weighting: str = WB_DEFAULT) -> np.ndarray:
    """The Wb weighting at sampling rate ``fs_hz`` as second-order sections: every analogue
    factor by the bilinear transform, prewarped at its own corner frequency (f1, f2, f4, f6).
    At 1000 Hz the magnitude is within 0.72 % of :func:`wb_response` up to 63 Hz (within
    0.01 % up to 16 Hz), for either weighting; the error falls as 1/fs^2."""
    return _wb_sos(float(fs_hz), wb_parameters(weighting).name).copy()


def _designed(design, *args) -> np.ndarray:
    """``design(*args)``, a filter designed with ``scipy.signal``, from the disk cache of
    :func:`frictionride.cache.cache_dir` where it was designed before (keyed by the
    arguments and scipy's version), so that a run does not import ``scipy.signal``; read
    only. Routed (:func:`frictionride.arithmetic.routed`): scipy's designs go through numpy's
    transcendental functions and BLAS."""
    from importlib.metadata import version

    from .cache import cached_function

    def designed():
        cached = cached_function(design)
        if cached is not None:
            try:
                return cached(*args, version("scipy"))
            except OSError:
                pass  # the cache went away or filled the disk: design it here
        return design(*args, None)

    out = arithmetic.routed(f"design:{design.__name__}", designed)
    out = np.array(out, dtype=np.float64)
    out.setflags(write=False)
    return out


@lru_cache(maxsize=32)
def _wb_sos(fs_hz: float, name: str) -> np.ndarray:
    return _designed(_design_wb_sos, fs_hz, name)


def _design_wb_sos(fs_hz: float, name: str, scipy_version) -> np.ndarray:
    import scipy.signal

    sos = []
    for zeros, poles, gain, f_warp in wb_sections(name):
        f_warp = min(f_warp, 0.4 * fs_hz)
        # bilinear with s = c (z-1)/(z+1), c chosen so that f_warp maps onto itself
        c = _omega(f_warp) / math.tan(math.pi * f_warp / fs_hz)
        z, p, k = scipy.signal.bilinear_zpk(zeros, poles, gain, c / 2.0)
        sos.append(scipy.signal.zpk2sos(z, p, k))
    return np.vstack(sos)


def working_rate(fs_hz: float) -> tuple[int, int, float]:
    """``(up, down, fs_work_hz)``: the integer resampling factors that take ``fs_hz`` into
    [WORK_RATE_HZ, 2 WORK_RATE_HZ), and the resulting rate."""
    ratio = fs_hz / WORK_RATE_HZ
    if ratio >= 1.0 - 1e-9:
        up, down = 1, max(1, math.floor(ratio + 1e-9))
    else:
        up, down = math.ceil(1.0 / ratio - 1e-9), 1
    return up, down, fs_hz * up / down


def working_index(n: int, fs_hz: float) -> int:
    """The working-rate sample nearest to sample ``n`` at ``fs_hz`` (a tie to the even one),
    from the integer factors rather than rounded times."""
    up, down, _ = working_rate(fs_hz)
    return round(n * up / down)


def resampling_filter(fs_hz: float) -> np.ndarray:
    """Anti-alias (or anti-image) FIR of the resampling of ``fs_hz`` to its working rate, at
    the rate ``fs_hz * up`` (empty when no resampling is needed): Kaiser window, flat to
    0.1 % up to :data:`KEPT_BAND_HZ` (or 0.45 of the lower rate) and 60 dB down from where
    an alias or image would fall into that band."""
    return _resampling_filter(float(fs_hz)).copy()


@lru_cache(maxsize=16)
def _resampling_filter(fs_hz: float) -> np.ndarray:
    return _designed(_design_resampling_filter, fs_hz)


def _design_resampling_filter(fs_hz: float, scipy_version) -> np.ndarray:
    import scipy.signal

    up, down, fs_work = working_rate(fs_hz)
    if up == down == 1:
        return np.zeros(0)
    low_rate = min(fs_hz, fs_work)
    f_pass = min(KEPT_BAND_HZ, 0.45 * low_rate)
    f_stop = low_rate - f_pass
    nyquist = 0.5 * fs_hz * up
    taps, beta = scipy.signal.kaiserord(_ALIAS_ATTENUATION_DB, (f_stop - f_pass) / nyquist)
    taps |= 1  # odd: linear phase with an integer delay
    h = scipy.signal.firwin(taps, 0.5 * (f_pass + f_stop), window=("kaiser", beta), fs=fs_hz * up)
    return h


def streamed_filter(fs_hz: float) -> tuple[np.ndarray, int]:
    """``(fir, down)``: what the kernel applies to the car body acceleration as it steps, so
    that a sweep keeps one sample in ``down`` and no full-rate series
    (:func:`frictionride.kernel.run_lanes`): the anti-alias filter of
    :func:`resampling_filter` and the decimation factor of :func:`working_rate`; ``([1.0],
    1)``, the signal at its own rate, where no decimation is needed or the working rate
    needs upsampling (which :func:`finish_streamed` then does). Output k of the kernel is
    Sum_m fir[m] a[k down - half + m] (half = len(fir) // 2) with a = 0 outside the run."""
    up, down, _ = working_rate(float(fs_hz))
    if up != 1 or down == 1:
        return np.ones(1), 1
    return _resampling_filter(float(fs_hz)).copy(), down


def finish_streamed(
    y: np.ndarray, fs_hz: float, n_in: int, first: float, last: float
) -> tuple[np.ndarray, float]:
    """``(a, fs_work_hz)``, as :func:`resampled` gives for the run's whole acceleration,
    from the kernel's filtered output ``y`` (:func:`streamed_filter`) of a signal of
    ``n_in`` samples at ``fs_hz`` whose first and last samples are ``first`` and ``last``.

    The kernel takes the signal as zero outside the run; :func:`resampled` extends it by
    the line through its end samples (``padtype="line"``), so the extension's share of the
    outputs within half the filter's length of either end is added here (the filter is
    linear)."""
    fs_hz = float(fs_hz)
    up, down, fs_work = working_rate(fs_hz)
    y = np.asarray(y, dtype=np.float64)
    if up != 1:
        return _resampled(y, fs_hz)
    if down == 1:
        return y, fs_work
    h = _resampling_filter(fs_hz)
    half = h.size // 2
    slope = (last - first) / (n_in - 1)
    y = y.copy()
    offsets = np.arange(-half, half + 1)
    for k in range(min(y.size, half // down + 1)):  # outputs that reach before sample 0
        idx = k * down + offsets
        out = idx < 0
        y[k] += np.sum(h[out] * (first + idx[out] * slope))
    k_right = max(0, (n_in - 1 - half) // down)
    for k in range(k_right, y.size):  # outputs that reach past the last sample
        idx = k * down + offsets
        out = idx > n_in - 1
        if out.any():
            y[k] += np.sum(h[out] * (last + (idx[out] - (n_in - 1)) * slope))
    return y, fs_work


def resampled(a_ms2, fs_hz: float) -> tuple[np.ndarray, float]:
    """``(a, fs_work_hz)``: ``a_ms2`` at its working rate (see :func:`working_rate`). Sample
    k of the result is at time k / fs_work_hz, as sample n of ``a_ms2`` is at n / fs_hz."""
    a, fs_hz = _checked(a_ms2, fs_hz, 0.0)
    return _resampled(a, fs_hz)


def _resampled(a: np.ndarray, fs_hz: float) -> tuple[np.ndarray, float]:
    import scipy.signal

    up, down, fs_work = working_rate(fs_hz)
    if up == down == 1:
        return a, fs_work
    # padtype="line": the ends extrapolated, not zero-padded, so they carry no edge step
    out = scipy.signal.resample_poly(a, up, down, window=_resampling_filter(fs_hz), padtype="line")
    return out, fs_work


def _checked(a_ms2, fs_hz, min_duration_s: float, what: str = "") -> tuple[np.ndarray, float]:
    try:
        fs = float(fs_hz)
    except (TypeError, ValueError):
        raise ParameterError("fs_hz", fs_hz, "a sampling rate in Hz") from None
    if not (math.isfinite(fs) and fs >= MIN_RATE_HZ):
        raise ParameterError(
            "fs_hz",
            fs_hz,
            f"a sampling rate of at least {MIN_RATE_HZ:g} Hz (the Wb weighting reaches 100 Hz)",
        )
    a = np.asarray(a_ms2, dtype=np.float64)
    if a.ndim != 1:
        raise ParameterError("a_ms2", f"array of shape {a.shape}", "a one-dimensional signal")
    if not np.all(np.isfinite(a)):
        raise ParameterError("a_ms2", "signal with NaN or infinite samples", "finite samples")
    duration = a.size / fs
    if a.size < 2 or duration < min_duration_s:
        raise ParameterError(
            "a_ms2",
            f"{a.size} samples ({duration:.4g} s at {fs:g} Hz)",
            f"at least {min_duration_s:.4g} s{what}",
        )
    return a, fs


def _wb_checked(a_ms2, fs_hz, name: str):
    settle = wb_settling_s(name)
    return _checked(
        a_ms2,
        fs_hz,
        settle + WB_MIN_EVALUATED_S,
        f": the Wb filter's settling time {settle:.3g} s (discarded) plus "
        f"{WB_MIN_EVALUATED_S:g} s evaluated",
    )


def wb_weighted(a_ms2, fs_hz: float, weighting: str = WB_DEFAULT) -> tuple[np.ndarray, float]:
    """``(a_wb, fs_work_hz)``: ``a_ms2`` (m/s^2 at ``fs_hz``) resampled to its working rate
    and Wb-weighted (``weighting``, see :func:`wb_parameters`), the initial transient
    included. The filter starts in the steady state of a constant input equal to the first
    sample, so an offset at the start rings no step. The signal must last at least
    :func:`wb_settling_s` plus :data:`WB_MIN_EVALUATED_S`.
    """
    name = wb_parameters(weighting).name
    a, fs = _wb_checked(a_ms2, fs_hz, name)
    return _wb_weighted(*_resampled(a, fs), name)


@lru_cache(maxsize=32)
def _wb_zi(fs_work: float, name: str) -> np.ndarray:
    # the filter's steady state for a unit constant input; a sweep asks for it per run
    return _designed(_design_wb_zi, fs_work, name)


def _design_wb_zi(fs_work: float, name: str, scipy_version) -> np.ndarray:
    import scipy.signal

    return scipy.signal.sosfilt_zi(_wb_sos(fs_work, name))


def _wb_weighted(a: np.ndarray, fs_work: float, name: str) -> tuple[np.ndarray, float]:
    from ._sosfilt import sosfilt

    a = np.ascontiguousarray(a, dtype=np.float64)
    out = np.empty_like(a)
    sosfilt(_wb_sos(fs_work, name), a, _wb_zi(fs_work, name) * a[0], out)
    return out, fs_work


def _wb_rms(a: np.ndarray, fs_work: float, name: str, start: int) -> float:
    """RMS of the Wb-weighted working-rate signal from sample ``start`` to the end."""
    weighted, _ = _wb_weighted(a, fs_work, name)
    tail = weighted[start:]
    return float(np.sqrt(np.mean(tail * tail)))


def a_wb_rms_ms2(
    a_ms2, fs_hz: float, weighting: str = WB_DEFAULT, *, lead_in_s: float | None = None
) -> float:
    """RMS of the Wb-weighted vertical acceleration (m/s^2) of ``a_ms2`` (m/s^2 at
    ``fs_hz``). ``weighting``: ``"en12299"`` (default) or ``"iso2631"`` (ISO 2631-4 /
    ISO 8041), see :data:`WB_WEIGHTINGS`; neither is the older BS 6841 Wb.

    The filter runs over the whole signal, starting in the steady state of its first
    sample. Without ``lead_in_s`` (a measured signal) the first :func:`wb_settling_s`
    (3.89 s) of the weighted signal are discarded and the RMS is taken over the rest, so
    the signal must last that plus :data:`WB_MIN_EVALUATED_S`. With ``lead_in_s`` (s) the
    first ``lead_in_s`` are a lead-in on which the filter settles, and the RMS is taken from
    the working-rate sample nearest to ``lead_in_s`` to the end: ``lead_in_s`` must be at
    least the settling time (before it the filter still remembers its start) and at least
    :data:`WB_MIN_EVALUATED_S` must follow it.

    A sine of amplitude A at f gives ``|H(f)| A / sqrt(2)`` (:func:`wb_response`).
    """
    name = wb_parameters(weighting).name
    settle = wb_settling_s(name)
    if lead_in_s is None:
        a, fs = _wb_checked(a_ms2, fs_hz, name)
        x, fs_work = _resampled(a, fs)
        return _wb_rms(x, fs_work, name, math.ceil(settle * fs_work))
    try:
        lead_s = float(lead_in_s)
    except (TypeError, ValueError):
        raise ParameterError("lead_in_s", lead_in_s, "a duration in s") from None
    if not (math.isfinite(lead_s) and lead_s >= settle):
        raise ParameterError(
            "lead_in_s",
            lead_in_s,
            f"at least the Wb filter's settling time {settle:.3g} s (the "
            "filter has not settled on a shorter lead-in)",
        )
    a, fs = _checked(
        a_ms2,
        fs_hz,
        lead_s + WB_MIN_EVALUATED_S,
        f": the lead-in {lead_s:.4g} s plus {WB_MIN_EVALUATED_S:g} s evaluated",
    )
    x, fs_work = _resampled(a, fs)
    return _wb_rms(x, fs_work, name, round(lead_s * fs_work))


def sperling_weighting(f_hz) -> np.ndarray:
    """Sperling's continuous weighting B(f) for vertical vibration (dimensionless):
    0.588 sqrt((1.911 f^2 + (0.25 f^2)^2) / ((1 - 0.277 f^2)^2 + (1.563 f - 0.0368 f^3)^2))."""
    f = np.asarray(f_hz, dtype=np.float64)
    f2 = f * f
    num = 1.911 * f2 + (0.25 * f2) ** 2
    den = (1.0 - 0.277 * f2) ** 2 + (1.563 * f - 0.0368 * f2 * f) ** 2
    return 0.588 * np.sqrt(num / den)


def sperling_table(f_hz) -> np.ndarray:
    """Sperling's discrete frequency factor F(f) for vertical vibration: 0.325 f^2 below
    5.9 Hz, 400/f^2 from 5.9 to 20 Hz, 1 above (f in Hz, the table is for 0.5-30 Hz)."""
    f = np.asarray(f_hz, dtype=np.float64)
    return np.where(f < 5.9, 0.325 * f * f, np.where(f < 20.0, 400.0 / (f * f), 1.0))


def sperling_classical_wz(amplitude_ms2, f_hz):
    """Sperling's single-frequency ride index 0.896 (b^3 F(f) / f)^0.1, b the amplitude of the
    sine in cm/s^2."""
    b = 100.0 * np.asarray(amplitude_ms2, dtype=np.float64)
    f = np.asarray(f_hz, dtype=np.float64)
    return 0.896 * (b**3 * sperling_table(f) / f) ** 0.1


def sperling_sine_wz(amplitude_ms2, f_hz):
    """What :func:`sperling_wz` gives for a sine of amplitude ``amplitude_ms2`` at ``f_hz``:
    (b B(f))^0.3, b in cm/s^2. It is the classical value with B(f)^3 in place of
    0.896^10 F(f)/f; the two agree to 0.8 % in Wz at 1 Hz and 0.1 % at 5 Hz."""
    b = 100.0 * np.asarray(amplitude_ms2, dtype=np.float64)
    return (b * sperling_weighting(f_hz)) ** 0.3


def _sperling(a: np.ndarray, fs_work: float) -> float:
    import scipy.fft

    # one-sided periodogram with a rectangular window (scipy.signal.periodogram's density),
    # written out because only the band is needed. No taper: a taper weights the middle of
    # the section more than its ends, and a stick-slip run is not stationary (Hann gives
    # 2.3 % less on the paper's 120 km/h case).
    # Zero-padded to a fast FFT length (a prime length costs ten times as much); the
    # padding interpolates the spectrum and leaves its integral, by Parseval, unchanged.
    n_fft = scipy.fft.next_fast_len(a.size, real=True)
    spectrum = arithmetic.fft(scipy.fft.rfft, a - a.mean(), n_fft)
    freq = scipy.fft.rfftfreq(n_fft, 1.0 / fs_work)
    lo, hi = SPERLING_BAND_HZ
    band = (freq >= lo) & (freq <= hi)
    psd = 2.0 * np.abs(spectrum[band]) ** 2 / (fs_work * a.size)
    power = float(np.sum(sperling_weighting(freq[band]) ** 2 * psd) * (fs_work / n_fft))
    return SPERLING_FACTOR * power**0.15


def sperling_wz(a_ms2, fs_hz: float) -> float:
    """Sperling ride index Wz of a vertical acceleration (m/s^2 at ``fs_hz``), spectral form.

    ``Wz = (2 Int_{0.5}^{40} b^2 G(f) B(f)^2 df)^0.15``, i.e. ``4.42 (Int B^2 G df)^0.15``
    with G the one-sided power spectral density of the acceleration in (m/s^2)^2/Hz (the
    periodogram of the whole resampled signal, mean removed, rectangular window, so that the
    band power is the plain time mean over the signal, as for the RMS; b^2 = 100^2 converts to
    (cm/s^2)^2) and B the continuous vertical weighting of :func:`sperling_weighting`.

    Variant and source: B(f) is Sperling's continuous fit to his single-frequency tables
    (Sperling & Betzhold 1956, as quoted in Garg & Dukkipati, *Dynamics of Railway Vehicle
    Systems*, 1984). The factor 2 is derived here from the single-frequency case: a sine of
    amplitude b (cm/s^2) has one-sided power b^2/2, and the classical value
    0.896 (b^3 F(f)/f)^0.1 = (b B(f))^0.3 (B(f) = (0.896^10 F(f)/f)^(1/3) to 2.6 % at 1 Hz,
    0.3 % at 5 Hz) needs (2 * b^2/2 * B^2)^0.15. Codes that integrate B^2 G without the 2
    (the "3.57" variant, amplitude read as RMS) give Wz lower by 2^0.15 = 1.11.

    One value for the whole signal (not the mean of 5 s blocks); it must last at least
    :data:`SPERLING_MIN_DURATION_S`.
    """
    a, fs = _checked(
        a_ms2,
        fs_hz,
        SPERLING_MIN_DURATION_S,
        f": two periods of the lowest Sperling frequency {SPERLING_BAND_HZ[0]:g} Hz",
    )
    return _sperling(*_resampled(a, fs))


def indices(
    a_ms2,
    dt_s: float,
    *,
    evaluate_from: int | None = None,
    wb_weighting: str = WB_DEFAULT,
    resampled_signal=None,
) -> dict:
    """``{"a_wb_rms_ms2": ..., "sperling_wz": ...}`` of a car body acceleration (m/s^2)
    sampled every ``dt_s`` seconds, resampled once for both (or given already resampled, the
    whole of ``a_ms2``, as ``(a, fs_work_hz)`` from :func:`resampled`). ``wb_weighting`` names
    the Wb weighting (:data:`WB_WEIGHTINGS`; an unknown name raises
    :class:`~frictionride.errors.ParameterError`).

    ``evaluate_from`` (an integer sample index): ``a_ms2`` holds that many lead-in samples
    followed by the evaluated section. The Wb filter runs over the whole signal, starting in
    the steady state of its first sample, and its RMS is taken over exactly the section: from
    the working-rate sample nearest to the section's start time ``evaluate_from * dt_s`` to
    the end, nothing discarded. Wz is computed over the same working-rate samples. The Wb
    value is NaN when the lead-in is shorter than :func:`wb_settling_s` (the filter has not
    settled: its start would still show in the section; ``evaluate_from = 0`` included) or
    the section shorter than :data:`WB_MIN_EVALUATED_S`; Wz is NaN for a section shorter
    than :data:`SPERLING_MIN_DURATION_S`.

    ``evaluate_from = None`` (the default): the whole signal is the section and the Wb
    filter settles on its first :func:`wb_settling_s`, which are discarded from the Wb RMS
    (as :func:`a_wb_rms_ms2` without a lead-in); Wb is NaN for a signal shorter than that
    plus :data:`WB_MIN_EVALUATED_S`.

    Either index is NaN, too, for a rate below :data:`MIN_RATE_HZ` or a non-finite sample.
    """
    name = wb_parameters(wb_weighting).name
    # math.nan, one object: summaries of equal runs compare equal as dicts
    out = {"a_wb_rms_ms2": math.nan, "sperling_wz": math.nan}
    a = np.asarray(a_ms2, dtype=np.float64)
    if evaluate_from is None:
        n_lead = 0
    else:
        try:
            if isinstance(evaluate_from, bool):
                raise TypeError
            n_lead = operator.index(evaluate_from)
        except TypeError:
            raise ParameterError(
                "evaluate_from", evaluate_from, "a whole number of samples"
            ) from None
        if not 0 <= n_lead <= a.size:
            raise ParameterError(
                "evaluate_from",
                evaluate_from,
                f"a sample index from 0 to the signal's {a.size} samples",
            )
    if not np.all(np.isfinite(a)):
        return out
    return _indices(a, dt_s, a.size, n_lead, evaluate_from is None, name, resampled_signal)


def indices_resampled(
    y: np.ndarray,
    fs_work_hz: float,
    n_all: int,
    dt_s: float,
    *,
    evaluate_from: int,
    wb_weighting: str = WB_DEFAULT,
) -> dict:
    """:func:`indices` of a run of ``n_all`` samples every ``dt_s`` seconds, the first
    ``evaluate_from`` its lead-in, from its acceleration at the working rate alone (``y``
    at ``fs_work_hz``, as :func:`resampled` or the kernel's streamed filter with
    :func:`finish_streamed` gives it; every sample finite)."""
    name = wb_parameters(wb_weighting).name
    return _indices(None, dt_s, n_all, int(evaluate_from), False, name, (y, fs_work_hz))


def _indices(
    a, dt_s: float, n_all: int, n_lead: int, whole: bool, name: str, resampled_signal
) -> dict:
    out = {"a_wb_rms_ms2": math.nan, "sperling_wz": math.nan}
    fs = 1.0 / dt_s
    settle = wb_settling_s(name)
    section_s = (n_all - n_lead) * dt_s
    if whole:
        wb_ok = section_s >= settle + WB_MIN_EVALUATED_S
    else:
        wb_ok = n_lead * dt_s >= settle and section_s >= WB_MIN_EVALUATED_S
    wz_ok = section_s >= SPERLING_MIN_DURATION_S
    if fs < MIN_RATE_HZ or not (wb_ok or wz_ok):
        return out
    x, fs_work = _resampled(a, fs) if resampled_signal is None else resampled_signal
    if whole:
        start, wb_start = 0, math.ceil(settle * fs_work)
    else:
        start = wb_start = working_index(n_lead, fs)
    if wb_ok:
        out["a_wb_rms_ms2"] = _wb_rms(x, fs_work, name, wb_start)
    if wz_ok:
        out["sperling_wz"] = _sperling(x[start:], fs_work)
    return out
