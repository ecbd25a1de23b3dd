"""Summary metrics of a run, computed from its series over the evaluated section.

All inputs are SI arrays sampled at the run's time step; the returned keys carry their units.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.fft

from . import comfort
from ._jit import kernel


@lru_cache(maxsize=8)
def _hann(n: int) -> np.ndarray:
    # a sweep's runs share a handful of lengths: build each window once
    w = np.hanning(n)
    w.setflags(write=False)
    return w


def amplitude_spectrum(signal: np.ndarray, dt_s: float, window: str = "hann"):
    """One-sided amplitude spectrum of ``signal`` (mean removed).

    Returns ``(frequency_hz, amplitude)`` with the amplitude in the signal's unit, scaled so
    that a sine of amplitude a at a bin frequency shows a peak of height a (window gain
    corrected).
    """
    x = np.asarray(signal, dtype=np.float64)
    x = x - x.mean()
    n = x.size
    w = _hann(n) if window == "hann" else np.ones(n)
    # zero-padded to a length the FFT factors quickly (a run's length often has a large prime
    # factor): the bins get finer, the amplitudes keep their scaling
    nfft = scipy.fft.next_fast_len(n, real=True)
    spec = scipy.fft.rfft(x * w, n=nfft)
    freq = scipy.fft.rfftfreq(nfft, dt_s)
    amp = 2.0 * np.abs(spec) / w.sum()
    return freq, amp


def peak_frequency_hz(signal: np.ndarray, dt_s: float, f_min_hz: float = 0.0,
                      f_max_hz: float = np.inf) -> float:
    """Frequency of the largest peak of the amplitude spectrum in (``f_min_hz``,
    ``f_max_hz``], refined by a parabola through the log-amplitudes of the three bins
    around it."""
    freq, amp = amplitude_spectrum(signal, dt_s)
    sel = np.flatnonzero((freq > f_min_hz) & (freq <= f_max_hz))
    if sel.size < 3 or not np.any(amp[sel] > 0):
        return float("nan")
    i = sel[np.argmax(amp[sel])]
    if 0 < i < freq.size - 1 and amp[i - 1] > 0 and amp[i + 1] > 0:
        la, lb, lc = np.log(amp[i - 1:i + 2])
        den = la - 2 * lb + lc
        shift = 0.5 * (la - lc) / den if den != 0 else 0.0
        return float(freq[i] + shift * (freq[1] - freq[0]))
    return float(freq[i])


def _power(signal: np.ndarray, dt_s: float):
    """``(frequency_hz, |X|^2, nfft, n)`` of the mean-removed signal, zero-padded to a fast
    FFT length (zeros add no energy)."""
    x = np.asarray(signal, dtype=np.float64)
    x = x - x.mean()
    nfft = scipy.fft.next_fast_len(x.size, real=True)
    p = np.abs(scipy.fft.rfft(x, n=nfft)) ** 2
    return scipy.fft.rfftfreq(nfft, dt_s), p, nfft, x.size


def energy_fraction_above(signal: np.ndarray, dt_s: float, f_hz: float) -> float:
    """Share of the (mean-removed) signal's energy at frequencies above ``f_hz`` (Parseval)."""
    freq, p, _, _ = _power(signal, dt_s)
    total = p[1:].sum()
    if total == 0:
        return 0.0
    return float(p[freq > f_hz].sum() / total)


def mean_power_below(signal: np.ndarray, dt_s: float, f_hz: float) -> float:
    """Mean square of the (mean-removed) signal's content in (0, ``f_hz``] (Parseval on the
    one-sided spectrum; zero padding adds no energy)."""
    freq, p, nfft, n = _power(signal, dt_s)
    return float(2.0 * p[(freq > 0) & (freq <= f_hz)].sum() / (nfft * n))


@kernel
def _section_stats(ac, stick, dq, static_load_n):
    """The section's sums and counts, in loops that vectorise: ``(sum_sq, variance,
    stick_steps, slip_events, loss_steps)``; stick > 0.5 counts as stuck. A NaN or an
    infinity in ac makes sum_sq non-finite. (Floating-point min and max do not vectorise
    with NaN kept, so the caller takes those from numpy.)"""
    n = ac.shape[0]
    total = 0.0
    sum_sq = 0.0
    for i in range(n):
        total += ac[i]
        sum_sq += ac[i] * ac[i]
    mean = total / n
    var = 0.0
    for i in range(n):
        var += (ac[i] - mean) * (ac[i] - mean)
    stick_steps = 0
    for i in range(n):
        stick_steps += 1 if stick[i] > 0.5 else 0
    slip_events = 0  # stick -> slip transitions
    for i in range(1, n):
        slip_events += 1 if (stick[i - 1] > 0.5) & (stick[i] <= 0.5) else 0
    loss_steps = 0
    for i in range(n):
        loss_steps += 1 if static_load_n + dq[i] < 0.0 else 0
    return sum_sq, var / n, stick_steps, slip_events, loss_steps


def _spectral(ac: np.ndarray, dt_s: float, hf_cutoff_hz: float, variance: float,
              finite: bool) -> dict:
    """Peak frequency, high-frequency energy share and comfort indices of one section.

    All three come from the acceleration resampled once to about 1 kHz
    (:func:`frictionride.comfort.resampled`, flat to 150 Hz): the peak is searched up to
    150 Hz (the car body's spectrum lives far below), and the energy above V/wavelength_min
    is the full-rate mean square less the resampled content below it. Twenty times fewer
    samples make this the cheap part of a sweep's run. ``variance`` is the full-rate mean
    square about the mean, ``finite`` whether every sample is finite (both known already).
    """
    fs = 1.0 / dt_s
    if ac.size < 8 or fs < comfort.MIN_RATE_HZ or not finite:
        return {"peak_frequency_hz": peak_frequency_hz(ac, dt_s, f_min_hz=0.1),
                "hf_energy_fraction": energy_fraction_above(ac, dt_s, hf_cutoff_hz),
                **comfort.indices(ac, dt_s)}
    y, fs_work = comfort.resampled(ac, fs)
    if variance > 0 and hf_cutoff_hz < comfort.KEPT_BAND_HZ:
        low = mean_power_below(y, 1.0 / fs_work, hf_cutoff_hz)
        hf = min(max(1.0 - low / variance, 0.0), 1.0)
    else:
        hf = energy_fraction_above(ac, dt_s, hf_cutoff_hz)
    return {"peak_frequency_hz": peak_frequency_hz(y, 1.0 / fs_work, f_min_hz=0.1,
                                                   f_max_hz=comfort.KEPT_BAND_HZ),
            "hf_energy_fraction": hf,
            # EN 12299 Wb RMS and Sperling Wz; NaN for a section too short for them
            **comfort.indices(ac, dt_s, resampled_signal=(y, fs_work))}


def summarize(*, ac, stick, dq, dt_s, distance_m, static_load_n, hf_cutoff_hz) -> dict:
    """The metrics of one evaluated section.

    ``ac`` car body acceleration (m/s^2), ``stick`` 1 where the suspension sticks, ``dq``
    dynamic contact force (N); all restricted to the section. ``hf_cutoff_hz`` is the
    highest frequency the irregularity excites, V / wavelength_min. ``a_wb_rms_ms2`` and
    ``sperling_wz`` are those of :func:`frictionride.comfort.indices`.
    """
    ac = np.ascontiguousarray(ac, dtype=np.float64)
    stick = np.ascontiguousarray(stick)
    dq = np.ascontiguousarray(dq, dtype=np.float64)
    n = ac.size
    if n == 0 or stick.size != n or dq.size != n:
        raise ValueError(f"a section of ac, stick and dq of one length >= 1, not {n}, "
                         f"{stick.size}, {dq.size}")
    sum_sq, variance, stick_steps, slip_events, loss_steps = _section_stats(
        ac, stick, dq, float(static_load_n))
    finite = bool(np.isfinite(sum_sq))
    stick_fraction = stick_steps / n
    return {
        "a_eff_ms2": float(np.sqrt(sum_sq / n)),
        "a_max_ms2": float(max(ac.max(), -ac.min())),  # NaN if ac has one
        "stick_fraction": stick_fraction,
        "stick_distance_m": stick_fraction * distance_m,
        # a slip event is a stick -> slip transition inside the section
        "slip_events": int(slip_events),
        "dq_min_n": float(dq.min()),
        "dq_max_n": float(dq.max()),
        "contact_loss": bool(loss_steps > 0),
        "contact_loss_steps": int(loss_steps),
        **_spectral(ac, dt_s, hf_cutoff_hz, variance=float(variance), finite=finite),
    }
