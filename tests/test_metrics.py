"""The section metrics against plain numpy restatements."""

import numpy as np
import pytest

from frictionride import metrics


def _numpy_reference(ac, stick, dq, static_load_n):
    st = np.asarray(stick) > 0.5
    return {
        # sqrt(1/T Int a^2 dt) by the trapezoid rule (numpy's), the time mean over the section
        "a_eff_ms2": (
            np.sqrt(np.trapezoid(ac * ac) / (ac.size - 1)) if ac.size > 1 else abs(ac[0])
        ),
        "a_max_ms2": np.max(np.abs(ac)),
        "stick_fraction": st.mean(),
        "slip_events": int(np.count_nonzero(st[:-1] & ~st[1:])),
        "dq_min_n": dq.min(),
        "dq_max_n": dq.max(),
        "contact_loss_steps": int(np.count_nonzero(static_load_n + dq <= 0)),
        **_loss_reference(static_load_n + dq, 5e-5),
    }


def _loss_reference(force, dt):
    """Time with the wheel-rail force <= 0 (the force linear between samples) and the
    losses, from the zero crossings found by numpy: each interval's share below zero."""
    f0, f1 = force[:-1], force[1:]
    below = np.where((f0 <= 0) & (f1 <= 0), 1.0, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = np.abs(np.minimum(f0, f1)) / np.abs(f1 - f0)  # share of the interval below 0
    below = np.where((f0 > 0) != (f1 > 0), cross, below)
    return {
        "contact_loss_time_s": below.sum() * dt,
        "contact_loss_events": int(np.count_nonzero((f0 > 0) & (f1 <= 0))),
    }


@pytest.mark.parametrize("stick_dtype", [np.uint8, np.float64])
@pytest.mark.parametrize("n", [1, 7, 100_003])
def test_plain_statistics_match_numpy(stick_dtype, n):
    rng = np.random.default_rng(n)
    ac = 0.4 * rng.standard_normal(n) + 0.01
    stick = (rng.random(n) < 0.6).astype(stick_dtype)
    dq = 3e4 * rng.standard_normal(n)
    got = metrics.summarize(
        ac=ac, stick=stick, dq=dq, dt_s=5e-5, distance_m=10.0, static_load_n=5e4, hf_cutoff_hz=33.0
    )
    ref = _numpy_reference(ac, stick, dq, 5e4)
    for key, value in ref.items():
        assert got[key] == pytest.approx(value, rel=1e-12), key
    assert got["contact_loss"] == (ref["contact_loss_steps"] > 0)
    assert got["stick_distance_m"] == pytest.approx(10.0 * ref["stick_fraction"], rel=1e-15)


def test_hf_share_uses_the_variance_about_the_mean():
    """A sine well above the cut-off on an offset: nearly all the energy is above it (the
    offset is not energy), as the direct FFT of the mean-removed signal says."""
    dt = 5e-5
    t = np.arange(200_000) * dt
    ac = 3.0 + 0.2 * np.sin(2 * np.pi * 80.0 * t) + 0.05 * np.sin(2 * np.pi * 2.0 * t)
    got = metrics.summarize(
        ac=ac,
        stick=np.zeros(t.size),
        dq=np.zeros(t.size),
        dt_s=dt,
        distance_m=1.0,
        static_load_n=1.0,
        hf_cutoff_hz=33.0,
    )
    ref = metrics.energy_fraction_above(ac, dt, 33.0)
    assert got["hf_energy_fraction"] == pytest.approx(ref, abs=2e-3)
    assert got["hf_energy_fraction"] == pytest.approx(0.2**2 / (0.2**2 + 0.05**2), abs=5e-3)


def test_a_non_finite_section_gives_nan_not_a_number_that_looks_right():
    ac = np.ones(1000)
    ac[500] = np.nan
    got = metrics.summarize(
        ac=ac,
        stick=np.zeros(1000),
        dq=np.zeros(1000),
        dt_s=5e-5,
        distance_m=1.0,
        static_load_n=1.0,
        hf_cutoff_hz=33.0,
    )
    assert np.isnan(got["a_eff_ms2"]) and np.isnan(got["a_max_ms2"])


def test_sections_of_different_lengths_are_refused():
    with pytest.raises(ValueError, match="one length"):
        metrics.summarize(
            ac=np.ones(10),
            stick=np.ones(9),
            dq=np.ones(10),
            dt_s=5e-5,
            distance_m=1.0,
            static_load_n=1.0,
            hf_cutoff_hz=33.0,
        )


# --- the stick counts on sections whose flags sit at the edges --------------------------------


def _stick_reference(stick, distance_m):
    """Stick fraction, stick -> slip transitions and stick distance, restated with numpy."""
    st = np.asarray(stick) > 0.5
    fraction = np.count_nonzero(st) / st.size
    return {
        "stick_fraction": fraction,
        "slip_events": int(np.count_nonzero(st[:-1] & ~st[1:])),
        "stick_distance_m": fraction * distance_m,
    }


def _flags(n, stuck):
    """n flags, 1 at the indices ``stuck``."""
    flags = np.zeros(n)
    flags[list(stuck)] = 1.0
    return flags


EDGE_FLAGS = {
    # name: (flags, stick steps, slip events) with the counts written out by hand
    "first_sample_only": (_flags(9, [0]), 1, 1),
    "first_two_samples": (_flags(9, [0, 1]), 2, 1),
    "last_sample_only": (_flags(9, [8]), 1, 0),
    "first_and_last": (_flags(9, [0, 8]), 2, 1),
    "all_stick": (np.ones(9), 9, 0),
    "all_slip": (np.zeros(9), 0, 0),
    "alternating_from_stick": (_flags(9, [0, 2, 4, 6, 8]), 5, 4),
    "alternating_from_slip": (_flags(9, [1, 3, 5, 7]), 4, 4),
    "one_sample_stuck": (np.ones(1), 1, 0),
    "one_sample_slipping": (np.zeros(1), 0, 0),
}


@pytest.mark.parametrize("stick_dtype", [np.uint8, np.float64, np.bool_])
@pytest.mark.parametrize("case", sorted(EDGE_FLAGS))
def test_stick_counts_at_the_section_edges(case, stick_dtype):
    flags, stick_steps, slip_events = EDGE_FLAGS[case]
    stick = flags.astype(stick_dtype)
    n = stick.size
    ac = np.linspace(-1.0, 2.0, n)
    dq = np.zeros(n)
    distance = 12.5
    _, _, steps, events, *_ = metrics._section_stats(ac, stick, dq, 1.0)
    assert (steps, events) == (stick_steps, slip_events)
    got = metrics.summarize(
        ac=ac,
        stick=stick,
        dq=dq,
        dt_s=5e-5,
        distance_m=distance,
        static_load_n=1.0,
        hf_cutoff_hz=33.0,
    )
    ref = _stick_reference(stick, distance)
    assert ref["slip_events"] == slip_events and ref["stick_fraction"] == stick_steps / n
    assert got["slip_events"] == ref["slip_events"]
    assert got["stick_fraction"] == pytest.approx(ref["stick_fraction"], rel=1e-15, abs=0)
    assert got["stick_distance_m"] == pytest.approx(ref["stick_distance_m"], rel=1e-15, abs=0)


def test_a_long_section_stuck_at_its_first_sample_only():
    """One stuck sample in 100 003 (SIMD loops have remainders: the first sample is in the
    vector body, not in a scalar remainder)."""
    n = 100_003
    for stuck in ([0], [0, n - 1], list(range(0, n, 7))):
        stick = _flags(n, stuck).astype(np.uint8)
        got = metrics.summarize(
            ac=np.full(n, 0.1),
            stick=stick,
            dq=np.zeros(n),
            dt_s=5e-5,
            distance_m=500.0,
            static_load_n=1.0,
            hf_cutoff_hz=33.0,
        )
        ref = _stick_reference(stick, 500.0)
        assert got["stick_fraction"] == ref["stick_fraction"] == len(stuck) / n
        assert got["slip_events"] == ref["slip_events"]
        assert got["stick_distance_m"] == pytest.approx(ref["stick_distance_m"], rel=1e-15)
