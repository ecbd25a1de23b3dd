"""The lanes kernel's own contract: a lane's numbers do not depend on the lanes beside it, on
its place in a chunk or on the threads running chunks at once, and the padded, vectorised tail sums exactly what the
direct sum of the same weights sums."""

import numpy as np
import pytest

from frictionride import comfort, convolution, kernel, resolve, simulation


@pytest.fixture(scope="module")
def case():
    params = resolve(
        "paper", {"run.speed_kmh": 120.0, "run.distance_m": 20.0, "run.lead_in_m": 0.0}
    )
    grid = simulation.time_grid(params)
    green = simulation.green_for(params)
    r, v0 = simulation.profile_samples(params, grid, simulation.profile_for(params))
    conv = simulation.convolution_for(params, green, grid.n_steps)
    # friction values from locked to free, and a lane without friction
    lanes = [params.replace({"static_friction_kn": f}) for f in np.linspace(0.2, 12.0, 10)]
    lanes.append(params.replace({"vehicle.friction": False}))
    vehicle = np.array([simulation.lane_vehicle(p) for p in lanes])
    return params, r, v0, conv, vehicle


def _run(case_, vehicle, conv=None, n_lead=0):
    """Every output of the kernel: the series of the section, the switch correction, the
    loss of contact, the filtered acceleration and the section's sums."""
    params, r, v0, conv0, _ = case_
    conv = conv0 if conv is None else conv
    n = r.size - n_lead
    m = len(vehicle)
    fir, down = comfort.streamed_filter(1.0 / params["run.dt_s"])
    assert down > 1  # the filter is under test too
    out = [
        np.empty((m, n)),
        np.empty((m, n), dtype=np.uint8),
        np.empty((m, n)),
        np.empty(m),
        np.empty((m, 3)),
    ]
    filtered = [
        np.empty((m, -(-r.size // down))),
        np.empty((m, kernel.N_STATS)),
        np.empty((m, kernel.N_COUNTS)),
    ]
    kernel.run_lanes(
        conv.head,
        conv.c0,
        conv.poles,
        conv.residues,
        r,
        v0,
        0.0,
        np.ascontiguousarray(vehicle),
        params["run.dt_s"],
        n_lead,
        *out,
        np.empty((kernel.N_SERIES, 0)),
        fir,
        down,
        *filtered,
    )
    return out + filtered


def test_a_lane_does_not_depend_on_its_neighbours_or_place(case):
    vehicle = case[4]
    together = _run(case, vehicle)  # 11 lanes: a full chunk and a padded one
    assert len(vehicle) > kernel.LANE_WIDTH and len(vehicle) % kernel.LANE_GRAIN
    # switches happen, or the vectorised prediction alone would be under test
    assert 0 < together[1].mean() < 1
    reordered = list(range(len(vehicle)))[::-1]
    backwards = _run(case, vehicle[reordered])
    for j, lane in enumerate(reordered):
        alone = _run(case, vehicle[lane : lane + 1])
        for a, b, c in zip(together, backwards, alone):
            np.testing.assert_array_equal(a[lane], c[0])
            np.testing.assert_array_equal(b[j], c[0])


def test_chunks_run_at_once_on_threads_do_not_change_a_bit(case):
    """The kernel releases the GIL and a sweep runs its chunks on a pool of threads: chunks
    run at the same time give the bits they give one after the other."""
    from concurrent.futures import ThreadPoolExecutor

    vehicle = case[4]
    chunks = [vehicle[i : i + kernel.LANE_WIDTH] for i in range(0, len(vehicle), kernel.LANE_WIDTH)]
    chunks = chunks * 3  # more work items than threads, so that they overlap
    serial = [_run(case, c) for c in chunks]
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = list(pool.map(lambda c: _run(case, c), chunks))
    for one, two in zip(serial, threaded):
        for a, b in zip(one, two):
            np.testing.assert_array_equal(a, b)


def test_evaluated_section_is_the_tail_of_the_whole_run(case):
    vehicle = case[4][:3]
    whole = _run(case, vehicle)
    lead = 1000
    section = _run(case, vehicle, n_lead=lead)
    for a, b in zip(whole[:3], section[:3]):  # the series; [3] is the section's own sum
        np.testing.assert_array_equal(a[:, lead:], b)
    np.testing.assert_array_equal(whole[5], section[5])  # the filter runs over the whole run


@pytest.mark.parametrize("n_terms", [3, kernel.TERM_PAD, 21])
def test_exponential_tail_equals_the_direct_sum_of_its_weights(case, n_terms):
    """Synthetic stable terms (fewer than, exactly and more than the padding): the recursive
    kernel and the direct kernel given the weights c_m = Re(Sum_k a_k z_k^(m-H-1)) agree to
    rounding on a locked (linear) lane."""
    conv = case[3]
    rng = np.random.default_rng(n_terms)
    radius = rng.uniform(0.990, 0.9995, n_terms)
    angle = rng.uniform(0.0, 0.05, n_terms)
    poles = radius * np.exp(1j * angle)
    residues = (
        1e-3 * conv.head.max() * (rng.standard_normal(n_terms) + 1j * rng.standard_normal(n_terms))
    )
    length = 20000  # every term below 1e-4 of its start by then
    m = np.arange(length)
    tail = (residues[None, :] * poles[None, :] ** m[:, None]).sum(axis=1).real
    weights = np.concatenate([conv.head[::-1], tail])  # c_1..c_L
    empty = np.zeros(0, dtype=np.complex128)
    direct = convolution.Convolution(
        "direct", conv.c0, np.ascontiguousarray(weights[::-1]), empty, empty, weights.size
    )
    recursive = convolution.Convolution(
        "recursive", conv.c0, conv.head, poles, residues, weights.size
    )
    locked = case[4][-2:-1].copy()
    locked[0, 4] = locked[0, 5] = 1e12  # a static friction no force reaches
    a = _run(case, locked, recursive)
    b = _run(case, locked, direct)
    assert np.all(a[1] == 1)
    for x, y in ((a[0], b[0]), (a[2], b[2])):
        assert np.max(np.abs(x - y)) <= 1e-9 * np.max(np.abs(y))


def test_the_fit_never_asks_for_more_terms_than_the_kernel_takes():
    assert convolution.MAX_TERMS <= kernel.TERMS_CAP


def test_more_terms_than_the_kernel_holds_are_refused(case):
    conv = case[3]
    poles = np.full(kernel.TERMS_CAP + 1, 0.5 + 0j)
    too_many = convolution.Convolution("recursive", conv.c0, conv.head, poles, poles, 10**4)
    with pytest.raises(ValueError, match="TERMS_CAP"):
        _run(case, case[4][:1], too_many)
