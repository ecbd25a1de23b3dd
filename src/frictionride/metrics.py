"""Summary metrics of a run, computed from its series over the evaluated section.

All inputs are SI arrays sampled at the run's time step; the returned keys carry their units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.fft

from . import arithmetic, comfort
from ._jit import kernel
from .kernel import STATS_FIELDS, count_loss, union_loss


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
    spec = arithmetic.fft(scipy.fft.rfft, x * w, n=nfft)
    freq = scipy.fft.rfftfreq(nfft, dt_s)
    amp = 2.0 * np.abs(spec) / w.sum()
    return freq, amp


def peak_frequency_hz(
    signal: np.ndarray, dt_s: float, f_min_hz: float = 0.0, f_max_hz: float = np.inf
) -> float:
    """Frequency of the largest peak of the amplitude spectrum in (``f_min_hz``,
    ``f_max_hz``], refined by a parabola through the log-amplitudes of the three bins
    around it."""
    freq, amp = amplitude_spectrum(signal, dt_s)
    sel = np.flatnonzero((freq > f_min_hz) & (freq <= f_max_hz))
    if sel.size < 3 or not np.any(amp[sel] > 0):
        return float("nan")
    i = sel[np.argmax(amp[sel])]
    if 0 < i < freq.size - 1 and amp[i - 1] > 0 and amp[i + 1] > 0:
        la, lb, lc = arithmetic.transcendental("log", np.log, amp[i - 1 : i + 2])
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
    p = np.abs(arithmetic.fft(scipy.fft.rfft, x, n=nfft)) ** 2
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
    """The section's sums and counts: ``(sum_sq, variance, stick_steps, slip_events,
    loss_steps)``; stick > 0.5 counts as stuck. A NaN or an infinity in ac makes sum_sq
    non-finite. (Floating-point min and max do not vectorise with NaN kept, so the caller
    takes those from numpy.)

    Each sum over the section runs in four partial sums, sample i into partial i % 4 and
    the last n % 4 samples after, the partials added pairwise: four chains of additions
    instead of one, in an order the code fixes, so that the bits do not depend on the CPU
    (:mod:`frictionride._jit`). The counts are exact in any order."""
    n = ac.shape[0]
    n_quads = n // 4
    t0 = t1 = t2 = t3 = 0.0  # sums of ac
    s0 = s1 = s2 = s3 = 0.0  # sums of ac^2
    for b in range(n_quads):
        i = 4 * b
        t0 += ac[i]
        t1 += ac[i + 1]
        t2 += ac[i + 2]
        t3 += ac[i + 3]
        s0 += ac[i] * ac[i]
        s1 += ac[i + 1] * ac[i + 1]
        s2 += ac[i + 2] * ac[i + 2]
        s3 += ac[i + 3] * ac[i + 3]
    total = (t0 + t1) + (t2 + t3)
    sum_sq = (s0 + s1) + (s2 + s3)
    for i in range(4 * n_quads, n):
        total += ac[i]
        sum_sq += ac[i] * ac[i]
    mean = total / n
    v0 = v1 = v2 = v3 = 0.0
    for b in range(n_quads):
        i = 4 * b
        v0 += (ac[i] - mean) * (ac[i] - mean)
        v1 += (ac[i + 1] - mean) * (ac[i + 1] - mean)
        v2 += (ac[i + 2] - mean) * (ac[i + 2] - mean)
        v3 += (ac[i + 3] - mean) * (ac[i + 3] - mean)
    var = (v0 + v1) + (v2 + v3)
    for i in range(4 * n_quads, n):
        var += (ac[i] - mean) * (ac[i] - mean)
    stick_steps = 0
    for i in range(n):
        stick_steps += 1 if stick[i] > 0.5 else 0
    slip_events = 0  # stick -> slip transitions
    for i in range(1, n):
        slip_events += 1 if (stick[i - 1] > 0.5) & (stick[i] <= 0.5) else 0
    loss_steps = 0
    for i in range(n):
        loss_steps += 1 if static_load_n + dq[i] <= 0.0 else 0
    # the wheel-rail force Q0 + dQ between samples, linear: the time it spends <= 0
    lost = np.zeros((1, 3))
    for i in range(1, n):
        count_loss(lost, 0, static_load_n + dq[i - 1], static_load_n + dq[i])
    return sum_sq, var / n, stick_steps, slip_events, loss_steps, lost[0, 0], lost[0, 1]


@dataclass(frozen=True)
class Section:
    """What the metrics need of a run's evaluated section besides its resampled
    acceleration: ``n`` samples; the sum of the car body acceleration and of its square
    (m/s^2, m^2/s^4), its mean square about the mean, its first, last and largest absolute
    sample; the samples that stick and the stick -> slip transitions; dQ's extremes (N);
    with Q0 + dQ linear between samples, the samples with Q0 + dQ <= 0, the time (in steps)
    and the times it falls to 0. Taken from the stored series (:meth:`of_series`) or summed
    by the kernel as it steps (:meth:`of_kernel`), with the same bits for the sums."""

    n: int
    sum_sq: float
    variance: float
    ac_first: float
    ac_last: float
    a_max: float
    stick_steps: int
    slip_events: int
    dq_min_n: float
    dq_max_n: float
    loss_steps: int
    loss_time_steps: float
    loss_events: int

    @property
    def finite(self) -> bool:
        return bool(np.isfinite(self.sum_sq))

    @classmethod
    def of_series(cls, ac, stick, dq, static_load_n: float) -> "Section":
        """From the section's series: ``ac`` (m/s^2), ``stick`` (1 where stuck), ``dq`` (N)."""
        ac = np.ascontiguousarray(ac, dtype=np.float64)
        stick = np.ascontiguousarray(stick)
        dq = np.ascontiguousarray(dq, dtype=np.float64)
        sum_sq, variance, stick_steps, slip_events, loss_steps, loss_time, loss_events = (
            _section_stats(ac, stick, dq, float(static_load_n))
        )
        return cls(
            ac.size,
            float(sum_sq),
            float(variance),
            float(ac[0]),
            float(ac[-1]),
            float(max(ac.max(), -ac.min())),
            int(stick_steps),
            int(slip_events),
            float(dq.min()),
            float(dq.max()),
            int(loss_steps),
            float(loss_time),
            int(loss_events),
        )

    @classmethod
    def of_kernel(cls, stats, n: int) -> "Section":
        """From a lane's ``stats_out`` row of :func:`frictionride.kernel.run_lanes` over a
        section of ``n`` samples."""
        s = {name: float(v) for name, v in zip(STATS_FIELDS, stats)}
        mean = s["sum_ac"] / n
        # the mean square about the mean from the two sums (the series form takes a second
        # pass): the car body's mean is near zero, so nothing cancels
        finite = bool(np.isfinite(s["sum_sq"]))
        variance = max(s["sum_sq"] / n - mean * mean, 0.0) if finite else math.nan
        # the kernel's extremes skip NaN; a run with a NaN has none (as numpy's min and max)
        a_max = max(s["ac_max"], -s["ac_min"]) if finite else math.nan
        return cls(
            n,
            s["sum_sq"],
            variance,
            s["ac_first"],
            s["ac_last"],
            a_max,
            int(s["stick_steps"]),
            int(s["slip_events"]),
            s["dq_min"] if finite else math.nan,
            s["dq_max"] if finite else math.nan,
            int(s["loss_steps"]),
            s["loss_time_steps"],
            int(s["loss_events"]),
        )


def _spectral(
    section_n: int,
    n_all: int,
    n_lead: int,
    dt_s: float,
    hf_cutoff_hz: float,
    variance: float,
    finite: bool,
    wb_weighting: str,
    resampled=None,
    ac=None,
) -> dict:
    """Peak frequency, high-frequency energy share and comfort indices of one section, the
    last ``section_n`` of the run's ``n_all`` samples (the first ``n_lead`` are the lead-in,
    on which the Wb filter settles).

    All three come from the acceleration at its working rate of about 1 kHz
    (:func:`frictionride.comfort.resampled`, flat to 150 Hz): ``resampled`` ``(y, fs_work)``
    as the kernel streamed it, or made here from ``ac``, the whole run's full-rate
    acceleration. The peak is searched up to 150 Hz (the car body's spectrum lives far
    below), and the energy above V/wavelength_min is the full-rate mean square less the
    resampled content below it. ``variance`` is the section's full-rate mean square about
    its mean, ``finite`` whether every sample is finite. A section too short or too coarse
    to resample (fewer than 8 samples, a rate below the Wb weighting's) is taken at its own
    rate from ``ac``.
    """
    fs = 1.0 / dt_s
    if not finite:
        return {
            "peak_frequency_hz": math.nan,
            "hf_energy_fraction": math.nan,
            "a_wb_rms_ms2": math.nan,
            "sperling_wz": math.nan,
        }
    if section_n < 8 or fs < comfort.MIN_RATE_HZ:
        if ac is None:
            raise ValueError("a section this short or this coarse needs its full-rate series")
        section = ac[n_lead:]
        return {
            "peak_frequency_hz": peak_frequency_hz(section, dt_s, f_min_hz=0.1),
            "hf_energy_fraction": energy_fraction_above(section, dt_s, hf_cutoff_hz),
            **comfort.indices(ac, dt_s, evaluate_from=n_lead, wb_weighting=wb_weighting),
        }
    if resampled is None:
        resampled = comfort.resampled(ac, fs)
    y, fs_work = resampled
    y_section = y[comfort.working_index(n_lead, fs) :]  # as comfort.indices places it
    if variance > 0 and hf_cutoff_hz < comfort.KEPT_BAND_HZ:
        low = mean_power_below(y_section, 1.0 / fs_work, hf_cutoff_hz)
        hf = min(max(1.0 - low / variance, 0.0), 1.0)
    elif variance > 0:  # a cut-off beyond the kept band: the full-rate spectrum
        if ac is None:
            raise ValueError(
                f"a cut-off of {hf_cutoff_hz:g} Hz, beyond the kept band, needs "
                "the full-rate series"
            )
        hf = energy_fraction_above(ac[n_lead:], dt_s, hf_cutoff_hz)
    else:
        hf = 0.0
    return {
        "peak_frequency_hz": peak_frequency_hz(
            y_section, 1.0 / fs_work, f_min_hz=0.1, f_max_hz=comfort.KEPT_BAND_HZ
        ),
        "hf_energy_fraction": hf,
        # Wb RMS and Sperling Wz over the same section; NaN where it is too short
        **comfort.indices_resampled(
            y, fs_work, n_all, dt_s, evaluate_from=n_lead, wb_weighting=wb_weighting
        ),
    }


def _trapezoid_rms(sum_sq: float, n: int, first: float, last: float) -> float:
    """sqrt(1/T Int a^2 dt) over the section by the trapezoid rule (the end samples weigh
    half): second order in dt, where the plain mean of the samples' squares is first order
    (it counts both ends whole). ``sum_sq`` is the sum of the squares of the section's ``n``
    samples, ``first`` and ``last`` its end samples."""
    if n < 2:
        return float(np.sqrt(sum_sq))
    ends = 0.5 * (first * first + last * last)
    return float(np.sqrt(max(sum_sq - ends, 0.0) / (n - 1)))


def summarize(
    *,
    ac,
    stick,
    dq,
    dt_s,
    distance_m,
    static_load_n,
    hf_cutoff_hz,
    n_lead=0,
    wb_weighting=comfort.WB_DEFAULT,
    a2_correction=0.0,
    contact_loss=None,
) -> dict:
    """The metrics of one evaluated section: every one of them over exactly the same samples.

    ``ac`` car body acceleration (m/s^2), ``stick`` 1 where the suspension sticks, ``dq``
    dynamic contact force (N), each of the whole run: ``n_lead`` lead-in samples (run, not
    evaluated; the Wb filter settles on them) followed by the section. ``hf_cutoff_hz`` is
    the highest frequency the irregularity excites, V / wavelength_min. ``a_wb_rms_ms2`` and
    ``sperling_wz`` are those of :func:`frictionride.comfort.indices` with ``wb_weighting``.
    ``a_eff_ms2`` is the RMS by the trapezoid rule, plus ``a2_correction`` (m^2/s^4 in units
    of dt: the kernel's split of the trapezoid at each switch inside a step, where the
    acceleration jumps), so that it is second order in dt through stick and slip.
    ``contact_loss``: (time without contact in steps, losses) from the kernel under Hertzian
    contact (:func:`frictionride.kernel.run_lanes`); else (linear contact, where the force
    goes into tension) both come from Q0 + dQ, linear between samples.

    A sweep's runs take the same metrics from what the kernel summed and filtered as it
    stepped (:func:`summarize_section`), with no full-rate series.
    """
    ac_all = np.ascontiguousarray(ac, dtype=np.float64)
    n_all = ac_all.size
    if np.size(stick) != n_all or np.size(dq) != n_all or not 0 <= n_lead < n_all:
        raise ValueError(
            f"ac, stick and dq of one length > n_lead = {n_lead}, not {n_all}, "
            f"{np.size(stick)}, {np.size(dq)}"
        )
    section = Section.of_series(
        ac_all[n_lead:], np.asarray(stick)[n_lead:], np.asarray(dq)[n_lead:], static_load_n
    )
    return summarize_section(
        section,
        n_all=n_all,
        n_lead=n_lead,
        dt_s=dt_s,
        distance_m=distance_m,
        hf_cutoff_hz=hf_cutoff_hz,
        wb_weighting=wb_weighting,
        a2_correction=a2_correction,
        contact_loss=contact_loss,
        ac=ac_all,
    )


def _contact_fields(section: Section, dt_s: float, contact_loss=None) -> dict:
    """The contact force's part of a section's metrics (see :func:`summarize`)."""
    loss_time, loss_events = section.loss_time_steps, section.loss_events
    if contact_loss is not None:
        loss_time, loss_events = contact_loss
    return {
        "dq_min_n": section.dq_min_n,
        "dq_max_n": section.dq_max_n,
        "contact_loss": bool(section.loss_steps > 0 or loss_events > 0),
        "contact_loss_steps": int(section.loss_steps),
        "contact_loss_time_s": float(loss_time) * dt_s,
        "contact_loss_events": int(loss_events),
    }


@kernel
def _losses(gaps, lost, union):
    """Contact losses over a section from every wheel's gap at its samples (``gaps[i]``,
    m or N: > 0 in contact, linear between samples). Per wheel, into ``lost[i]``, what
    :func:`frictionride.kernel.count_loss` counts; for the vehicle, into ``union[0]``, what
    :func:`frictionride.kernel.union_loss` counts (as the vehicle kernel does as it steps)."""
    n_c, n = gaps.shape
    for i in range(n_c):
        for j in range(1, n):
            count_loss(lost, i, gaps[i, j - 1], gaps[i, j])
    for j in range(n):
        union_loss(union, 0, gaps, j - 1, j, j == 0, gaps.shape[0])


def contact_losses(gaps: np.ndarray) -> tuple[list[tuple[float, int]], tuple[int, float, int]]:
    """A vehicle's contact losses over its evaluated section from every wheel's gap
    (``gaps``, one row per wheel, positive in contact: the total compression under Hertzian
    contact, Q0 + dQ under linear), linear between samples (:func:`_losses`): each wheel's
    (time out of contact in steps, losses), and the vehicle's (samples with some wheel out,
    time in steps during which any wheel is out, such intervals)."""
    g = np.ascontiguousarray(gaps, dtype=np.float64)
    lost = np.zeros((g.shape[0], 3))
    union = np.zeros((1, 3))
    _losses(g, lost, union)
    (time, events, steps) = union[0]
    return [(float(t), int(k)) for t, k, _ in lost], (int(steps), float(time), int(events))


def summarize_section(
    section: Section,
    *,
    n_all: int,
    n_lead: int,
    dt_s: float,
    distance_m: float,
    hf_cutoff_hz: float,
    wb_weighting: str = comfort.WB_DEFAULT,
    a2_correction: float = 0.0,
    contact_loss=None,
    resampled=None,
    ac=None,
) -> dict:
    """The metrics of :func:`summarize` from a :class:`Section` of a run of ``n_all``
    samples, the first ``n_lead`` the lead-in, and its acceleration at the working rate
    (``resampled``, ``(y, fs_work_hz)`` as :func:`frictionride.comfort.resampled` gives) or
    at full rate (``ac``, the whole run)."""
    if section.n != n_all - n_lead:
        raise ValueError(
            f"a section of {section.n} samples in a run of {n_all} with {n_lead} lead-in samples"
        )
    stick_fraction = section.stick_steps / section.n
    return {
        "a_eff_ms2": _trapezoid_rms(
            section.sum_sq + a2_correction, section.n, section.ac_first, section.ac_last
        ),
        "a_max_ms2": section.a_max,  # NaN if ac has one
        "stick_fraction": stick_fraction,
        "stick_distance_m": stick_fraction * distance_m,
        # a slip event is a stick -> slip transition inside the section
        "slip_events": int(section.slip_events),
        **_contact_fields(section, dt_s, contact_loss),
        **_spectral(
            section.n,
            n_all,
            n_lead,
            dt_s,
            hf_cutoff_hz,
            section.variance,
            section.finite,
            wb_weighting,
            resampled=resampled,
            ac=ac,
        ),
    }
