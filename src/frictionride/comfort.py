"""Ride comfort indices of a vertical car body acceleration: the EN 12299 / ISO 2631-4 Wb
frequency-weighted RMS and the Sperling ride index Wz.

Both work on the acceleration resampled to a working rate of 1000-2000 Hz (an integer
decimation or interpolation factor, anti-alias FIR of :func:`resampling_filter`): 1000 Hz
exactly for the kernel's 20 kHz. Nothing the two weightings let through lies above a few
hundred hertz, and the cost of an index is then set by the resampling, a few milliseconds
for a run of 10^6 samples.

``fs_hz`` is a sampling rate in Hz, accelerations are in m/s^2. Inputs that cannot give an
index (rate below :data:`MIN_RATE_HZ`, a signal shorter than an index needs) raise
:class:`~frictionride.errors.ParameterError` naming the argument; :func:`indices` returns
NaN for them instead, as the run summary wants.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import scipy.fft
import scipy.signal

from .errors import ParameterError

#: Lowest sampling rate accepted for either index.
MIN_RATE_HZ = 250.0
#: The working rate lies in [WORK_RATE_HZ, 2 WORK_RATE_HZ).
WORK_RATE_HZ = 1000.0
#: Band the resampling keeps flat (0.1 % ripple) and free of aliases (-60 dB).
KEPT_BAND_HZ = 150.0
_ALIAS_ATTENUATION_DB = 60.0

# --- Wb (EN 12299:2009 Annex, ISO 2631-4:2001): vertical acceleration on the floor --------
#: Band limiting: second-order Butterworth high pass f1 and low pass f2 (Hz).
WB_F1_HZ, WB_F2_HZ = 0.4, 100.0
#: Acceleration-velocity transition (Hz, -).
WB_F3_HZ, WB_F4_HZ, WB_Q4 = 16.0, 16.0, 0.63
#: Upward step (Hz, -) and its low-frequency gain K.
WB_F5_HZ, WB_Q5, WB_F6_HZ, WB_Q6, WB_K = 2.5, 0.8, 4.0, 0.8, 0.4
#: Envelope left of the slowest mode of the Wb filter when the transient is discarded.
WB_SETTLING_TOLERANCE = 1e-3
#: Shortest stretch evaluated after the discarded transient: one period at 0.5 Hz.
WB_MIN_EVALUATED_S = 2.0

# --- Sperling (vertical) ----------------------------------------------------------------
#: Band of the Sperling index (Hz).
SPERLING_BAND_HZ = (0.5, 40.0)
#: Shortest signal for Wz: two periods of the lowest band frequency (0.25 Hz resolution).
SPERLING_MIN_DURATION_S = 4.0
#: Wz = SPERLING_FACTOR * (Int B^2 G df)^0.15, G one-sided in (m/s^2)^2/Hz: (2 * 100^2)^0.15,
#: 2 for the amplitude of a sine from its one-sided power, 100 for cm/s^2 (see sperling_wz).
SPERLING_FACTOR = (2.0 * 100.0 ** 2) ** 0.15


def _omega(f_hz: float) -> float:
    return 2.0 * math.pi * f_hz


def wb_sections() -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """The analogue Wb weighting as four second-order factors ``(zeros, poles, gain,
    f_prewarp_hz)`` in s (rad/s): high pass, low pass, transition, step. The product of
    their transfer functions is

    ``Hh = s^2 / (s^2 + sqrt2 w1 s + w1^2)``, ``Hl = w2^2 / (s^2 + sqrt2 w2 s + w2^2)``,
    ``Ht = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2)``,
    ``Hs = K (1 + s/(Q5 w5) + s^2/w5^2) / (1 + s/(Q6 w6) + s^2/w6^2)``.
    """
    w1, w2, w3, w4, w5, w6 = map(_omega, (WB_F1_HZ, WB_F2_HZ, WB_F3_HZ, WB_F4_HZ, WB_F5_HZ,
                                          WB_F6_HZ))
    sqrt2 = math.sqrt(2.0)
    return [
        (np.zeros(2), np.roots([1.0, sqrt2 * w1, w1 * w1]), 1.0, WB_F1_HZ),
        (np.zeros(0), np.roots([1.0, sqrt2 * w2, w2 * w2]), w2 * w2, WB_F2_HZ),
        (np.array([-w3]), np.roots([1.0, w4 / WB_Q4, w4 * w4]), w4 * w4 / w3, WB_F4_HZ),
        (np.roots([1.0, w5 / WB_Q5, w5 * w5]), np.roots([1.0, w6 / WB_Q6, w6 * w6]),
         WB_K * (w6 / w5) ** 2, WB_F6_HZ),
    ]


def wb_response(f_hz) -> np.ndarray:
    """The analogue Wb weighting H(j 2 pi f) (complex, dimensionless) at ``f_hz``."""
    s = 1j * 2.0 * np.pi * np.asarray(f_hz, dtype=np.float64)
    h = np.ones_like(s)
    for zeros, poles, gain, _ in wb_sections():
        h = (h * gain * np.prod([s - z for z in zeros], axis=0)
             / np.prod([s - p for p in poles], axis=0))
    return h


@lru_cache(maxsize=1)
def wb_settling_s() -> float:
    """Transient discarded from the Wb-weighted signal (s): the time in which the envelope
    exp(-sigma t) of the slowest analogue mode (the 0.4 Hz high pass, sigma = w1/sqrt2)
    falls to :data:`WB_SETTLING_TOLERANCE`; 3.89 s."""
    sigma = min(float(np.min(-poles.real)) for _, poles, _, _ in wb_sections())
    return math.log(1.0 / WB_SETTLING_TOLERANCE) / sigma


def wb_sos(fs_hz: float) -> np.ndarray:
    """The Wb weighting at sampling rate ``fs_hz`` as second-order sections: every analogue
    factor by the bilinear transform, prewarped at its own corner frequency (f1, f2, f4, f6).
    At 1000 Hz the magnitude is within 0.72 % of :func:`wb_response` up to 63 Hz (within
    0.01 % up to 16 Hz); the error falls as 1/fs^2."""
    return _wb_sos(float(fs_hz)).copy()


@lru_cache(maxsize=16)
def _wb_sos(fs_hz: float) -> np.ndarray:
    sos = []
    for zeros, poles, gain, f_warp in wb_sections():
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


def resampling_filter(fs_hz: float) -> np.ndarray:
    """Anti-alias (or anti-image) FIR of the resampling of ``fs_hz`` to its working rate, at
    the rate ``fs_hz * up`` (empty when no resampling is needed): Kaiser window, flat to
    0.1 % up to :data:`KEPT_BAND_HZ` (or 0.45 of the lower rate) and 60 dB down from where
    an alias or image would fall into that band."""
    return _resampling_filter(float(fs_hz)).copy()


@lru_cache(maxsize=16)
def _resampling_filter(fs_hz: float) -> np.ndarray:
    up, down, fs_work = working_rate(fs_hz)
    if up == down == 1:
        return np.zeros(0)
    low_rate = min(fs_hz, fs_work)
    f_pass = min(KEPT_BAND_HZ, 0.45 * low_rate)
    f_stop = low_rate - f_pass
    nyquist = 0.5 * fs_hz * up
    taps, beta = scipy.signal.kaiserord(_ALIAS_ATTENUATION_DB, (f_stop - f_pass) / nyquist)
    taps |= 1  # odd: linear phase with an integer delay
    h = scipy.signal.firwin(taps, 0.5 * (f_pass + f_stop), window=("kaiser", beta),
                            fs=fs_hz * up)
    return h


def resampled(a_ms2, fs_hz: float) -> tuple[np.ndarray, float]:
    """``(a, fs_work_hz)``: ``a_ms2`` at its working rate (see :func:`working_rate`)."""
    a, fs_hz = _checked(a_ms2, fs_hz, 0.0)
    return _resampled(a, fs_hz)


def _resampled(a: np.ndarray, fs_hz: float) -> tuple[np.ndarray, float]:
    up, down, fs_work = working_rate(fs_hz)
    if up == down == 1:
        return a, fs_work
    # padtype="line": the ends extrapolated, not zero-padded, so they carry no edge step
    out = scipy.signal.resample_poly(a, up, down, window=_resampling_filter(fs_hz),
                                     padtype="line")
    return out, fs_work


def _checked(a_ms2, fs_hz, min_duration_s: float, what: str = "") -> tuple[np.ndarray, float]:
    try:
        fs = float(fs_hz)
    except (TypeError, ValueError):
        raise ParameterError("fs_hz", fs_hz, "a sampling rate in Hz") from None
    if not (math.isfinite(fs) and fs >= MIN_RATE_HZ):
        raise ParameterError("fs_hz", fs_hz, f"a sampling rate of at least {MIN_RATE_HZ:g} Hz "
                             "(the Wb weighting reaches 100 Hz)")
    a = np.asarray(a_ms2, dtype=np.float64)
    if a.ndim != 1:
        raise ParameterError("a_ms2", f"array of shape {a.shape}", "a one-dimensional signal")
    if not np.all(np.isfinite(a)):
        raise ParameterError("a_ms2", "signal with NaN or infinite samples", "finite samples")
    duration = a.size / fs
    if a.size < 2 or duration < min_duration_s:
        raise ParameterError("a_ms2", f"{a.size} samples ({duration:.4g} s at {fs:g} Hz)",
                             f"at least {min_duration_s:.4g} s{what}")
    return a, fs


def _wb_min_duration_s() -> float:
    return wb_settling_s() + WB_MIN_EVALUATED_S


def _wb_checked(a_ms2, fs_hz):
    settle = wb_settling_s()
    return _checked(a_ms2, fs_hz, _wb_min_duration_s(),
                    f": the Wb filter's settling time {settle:.3g} s (discarded) plus "
                    f"{WB_MIN_EVALUATED_S:g} s evaluated")


def wb_weighted(a_ms2, fs_hz: float) -> tuple[np.ndarray, float]:
    """``(a_wb, fs_work_hz)``: ``a_ms2`` (m/s^2 at ``fs_hz``) resampled to its working rate
    and Wb-weighted, the initial transient included. The filter starts in the steady state
    of a constant input equal to the first sample, so an offset at the start rings no step.
    """
    a, fs = _wb_checked(a_ms2, fs_hz)
    return _wb_weighted(*_resampled(a, fs))


@lru_cache(maxsize=16)
def _wb_zi(fs_work: float) -> np.ndarray:
    # the filter's steady state for a unit constant input; a sweep asks for it per run
    zi = scipy.signal.sosfilt_zi(_wb_sos(fs_work))
    zi.setflags(write=False)
    return zi


def _wb_weighted(a: np.ndarray, fs_work: float) -> tuple[np.ndarray, float]:
    sos = _wb_sos(fs_work)
    return scipy.signal.sosfilt(sos, a, zi=_wb_zi(fs_work) * a[0])[0], fs_work


def _wb_rms(a: np.ndarray, fs_work: float) -> float:
    weighted, _ = _wb_weighted(a, fs_work)
    skip = math.ceil(wb_settling_s() * fs_work)
    tail = weighted[skip:]
    return float(np.sqrt(np.mean(tail * tail)))


def a_wb_rms_ms2(a_ms2, fs_hz: float) -> float:
    """RMS of the Wb-weighted vertical acceleration (m/s^2), EN 12299 / ISO 2631-4 (not the
    BS 6841 Wb, which has other Q values).

    The first :func:`wb_settling_s` (3.89 s) of the weighted signal are discarded and the RMS
    is taken over the rest, so the signal must last that plus :data:`WB_MIN_EVALUATED_S`;
    a sine of amplitude A at f gives |H(f)| A / sqrt 2 (:func:`wb_response`).
    """
    a, fs = _wb_checked(a_ms2, fs_hz)
    return _wb_rms(*_resampled(a, fs))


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
    return 0.896 * (b ** 3 * sperling_table(f) / f) ** 0.1


def sperling_sine_wz(amplitude_ms2, f_hz):
    """What :func:`sperling_wz` gives for a sine of amplitude ``amplitude_ms2`` at ``f_hz``:
    (b B(f))^0.3, b in cm/s^2. It is the classical value with B(f)^3 in place of
    0.896^10 F(f)/f; the two agree to 0.8 % in Wz at 1 Hz and 0.1 % at 5 Hz."""
    b = 100.0 * np.asarray(amplitude_ms2, dtype=np.float64)
    return (b * sperling_weighting(f_hz)) ** 0.3


def _sperling(a: np.ndarray, fs_work: float) -> float:
    # one-sided periodogram with a rectangular window (scipy.signal.periodogram's density),
    # written out because only the band is needed. No taper: a taper weights the middle of
    # the section more than its ends, and a stick-slip run is not stationary (Hann gives
    # 2.3 % less on the paper's 120 km/h case).
    # Zero-padded to a fast FFT length (a prime length costs ten times as much); the
    # padding interpolates the spectrum and leaves its integral, by Parseval, unchanged.
    n_fft = scipy.fft.next_fast_len(a.size, real=True)
    spectrum = scipy.fft.rfft(a - a.mean(), n_fft)
    freq = scipy.fft.rfftfreq(n_fft, 1.0 / fs_work)
    lo, hi = SPERLING_BAND_HZ
    band = (freq >= lo) & (freq <= hi)
    psd = 2.0 * np.abs(spectrum[band]) ** 2 / (fs_work * a.size)
    power = float(np.sum(sperling_weighting(freq[band]) ** 2 * psd) * (fs_work / n_fft))
    return SPERLING_FACTOR * power ** 0.15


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
    a, fs = _checked(a_ms2, fs_hz, SPERLING_MIN_DURATION_S,
                     f": two periods of the lowest Sperling frequency {SPERLING_BAND_HZ[0]:g} Hz")
    return _sperling(*_resampled(a, fs))


def indices(a_ms2, dt_s: float, resampled_signal=None) -> dict:
    """``{"a_wb_rms_ms2": ..., "sperling_wz": ...}`` of a car body acceleration (m/s^2) sampled
    every ``dt_s`` seconds, resampled once for both (or given already resampled as
    ``(a, fs_work_hz)`` from :func:`resampled`). An index the signal is too short or too
    coarsely sampled for is NaN (see :func:`a_wb_rms_ms2`, :func:`sperling_wz`)."""
    # math.nan, one object: summaries of equal runs compare equal as dicts
    out = {"a_wb_rms_ms2": math.nan, "sperling_wz": math.nan}
    fs = 1.0 / dt_s
    a = np.asarray(a_ms2, dtype=np.float64)
    duration = a.size * dt_s
    wb_ok = duration >= _wb_min_duration_s()
    wz_ok = duration >= SPERLING_MIN_DURATION_S
    if fs < MIN_RATE_HZ or not (wb_ok or wz_ok) or not np.all(np.isfinite(a)):
        return out
    x, fs_work = _resampled(a, fs) if resampled_signal is None else resampled_signal
    if wb_ok:
        out["a_wb_rms_ms2"] = _wb_rms(x, fs_work)
    if wz_ok:
        out["sperling_wz"] = _sperling(x, fs_work)
    return out
