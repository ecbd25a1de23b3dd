"""The section metrics against plain numpy restatements."""

import numpy as np
import pytest

from frictionride import metrics


def _numpy_reference(ac, stick, dq, static_load_n):
    st = np.asarray(stick) > 0.5
    return {
        "a_eff_ms2": np.sqrt(np.mean(ac * ac)),
        "a_max_ms2": np.max(np.abs(ac)),
        "stick_fraction": st.mean(),
        "slip_events": int(np.count_nonzero(st[:-1] & ~st[1:])),
        "dq_min_n": dq.min(),
        "dq_max_n": dq.max(),
        "contact_loss_steps": int(np.count_nonzero(static_load_n + dq < 0)),
    }


@pytest.mark.parametrize("stick_dtype", [np.uint8, np.float64])
@pytest.mark.parametrize("n", [1, 7, 100_003])
def test_plain_statistics_match_numpy(stick_dtype, n):
    rng = np.random.default_rng(n)
    ac = 0.4 * rng.standard_normal(n) + 0.01
    stick = (rng.random(n) < 0.6).astype(stick_dtype)
    dq = 3e4 * rng.standard_normal(n)
    got = metrics.summarize(ac=ac, stick=stick, dq=dq, dt_s=5e-5, distance_m=10.0,
                            static_load_n=5e4, hf_cutoff_hz=33.0)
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
    got = metrics.summarize(ac=ac, stick=np.zeros(t.size), dq=np.zeros(t.size), dt_s=dt,
                            distance_m=1.0, static_load_n=1.0, hf_cutoff_hz=33.0)
    ref = metrics.energy_fraction_above(ac, dt, 33.0)
    assert got["hf_energy_fraction"] == pytest.approx(ref, abs=2e-3)
    assert got["hf_energy_fraction"] == pytest.approx(0.2**2 / (0.2**2 + 0.05**2), abs=5e-3)


def test_a_non_finite_section_gives_nan_not_a_number_that_looks_right():
    ac = np.ones(1000)
    ac[500] = np.nan
    got = metrics.summarize(ac=ac, stick=np.zeros(1000), dq=np.zeros(1000), dt_s=5e-5,
                            distance_m=1.0, static_load_n=1.0, hf_cutoff_hz=33.0)
    assert np.isnan(got["a_eff_ms2"]) and np.isnan(got["a_max_ms2"])


def test_sections_of_different_lengths_are_refused():
    with pytest.raises(ValueError, match="one length"):
        metrics.summarize(ac=np.ones(10), stick=np.ones(9), dq=np.ones(10), dt_s=5e-5,
                          distance_m=1.0, static_load_n=1.0, hf_cutoff_hz=33.0)
