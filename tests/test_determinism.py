"""A run's numbers do not depend on the CPU's vector width (issue 10 item 7), on the number of
BLAS threads, or on what the disk cache held before (issue 22 item 1).

Each check runs in fresh subprocesses, since numba reads its target CPU once, at import:
the same small stick-slip sweep group is compiled for Haswell (AVX2, 256-bit vectors) and
for this host with its widest vectors (512-bit where it has AVX-512), each into its own
empty numba cache, and run once more with the host's code loaded back from that cache;
every number that reaches a result must agree bit for bit: the Green's function samples,
the exponential fit, one lane's series, its section sums and the group's table of metrics.
The processes use the same numpy (OpenBLAS) kernels, so the fit agrees by construction;
what OpenBLAS adds across machines is said in the README ("Results across machines").

The same group is also run in fresh processes with one and with two OpenBLAS threads, each
first with an empty cache and then with the cache the other filled: the fit's SVD of a
Hankel matrix of ~4800 x 601 is split over OpenBLAS's threads, whose partial sums round
differently, unless frictionride.arithmetic runs it on one thread (without that, the fit,
the series and the table differ).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve()


def _host_features() -> dict:
    import llvmlite.binding as llb

    return dict(llb.get_host_cpu_features())


def _targets():
    """(name, numba environment) of the two compilation targets, or a reason to skip."""
    import llvmlite.binding as llb

    features = _host_features()
    if not (features.get("avx2") and features.get("fma")):
        return None, "the host has no AVX2 and FMA: nothing to compare the Haswell build with"
    # A CPU name alone keeps the host's features (AVX-512 included); a features string
    # starts from the named CPU's own features instead.
    haswell = {"NUMBA_CPU_NAME": "haswell", "NUMBA_CPU_FEATURES": "+avx2"}
    host = {"NUMBA_CPU_NAME": llb.get_host_cpu_name()}
    flat = llb.get_host_cpu_features().flatten()
    if features.get("avx512f"):
        # LLVM tunes Skylake-X and its successors for 256-bit vectors: lift that, so that
        # the loops really run 8 lanes a vector here against 4 on Haswell
        host["NUMBA_CPU_FEATURES"] = flat + ",-prefer-256-bit"
    else:
        host["NUMBA_CPU_FEATURES"] = flat
    return [("haswell", haswell), ("host", host)], None


def _child_env(tmp: Path, name: str, extra: dict, numba_cache: str | None = None) -> dict:
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("NUMBA_CPU_", "NUMBA_CACHE_DIR", "FRICTIONRIDE_CACHE_DIR"))
    }
    env.update(extra)
    env["NUMBA_CACHE_DIR"] = str(tmp / (numba_cache or name) / "numba")
    env["FRICTIONRIDE_CACHE_DIR"] = str(tmp / name / "frictionride")  # nothing from elsewhere
    env["OPENBLAS_NUM_THREADS"] = "1"  # the fit's linear algebra, the same in both
    return env


def test_blas_threads_and_cache_history_change_no_bit(tmp_path):
    def env(threads: int, cache: str) -> dict:
        e = {k: v for k, v in os.environ.items() if not k.startswith("FRICTIONRIDE_CACHE_DIR")}
        # numba's compiled code is shared with the test session (it changes no bit: above)
        e["FRICTIONRIDE_CACHE_DIR"] = str(tmp_path / cache)
        e["OPENBLAS_NUM_THREADS"] = str(threads)
        return e

    fresh = [(t, _spawn(["group"], env(t, f"cache{t}"))) for t in (1, 2)]
    fresh = {t: _finish(p, f"{t} BLAS threads, empty cache") for t, p in fresh}
    # each thread count again, reading the fits and Green's functions the other one cached
    warm = [(t, _spawn(["group"], env(t, f"cache{3 - t}"))) for t in (1, 2)]
    warm = {t: _finish(p, f"{t} BLAS threads, the other's cache") for t, p in warm}
    assert not any(r["cache_hits_frictionride"] for r in fresh.values())
    assert all(r["cache_hits_frictionride"] for r in warm.values())
    reference = fresh[1]
    assert reference["slip_events"] > 0
    for name, other in [
        ("2 threads", fresh[2]),
        *[(f"{t} threads, warm", warm[t]) for t in (1, 2)],
    ]:
        differing = [k for k in reference["sha256"] if reference["sha256"][k] != other["sha256"][k]]
        assert not differing, (
            f"1 thread and {name} differ in {differing}: a_eff {reference['a_eff_ms2']} "
            f"against {other['a_eff_ms2']}"
        )


def _spawn(args, env):
    return subprocess.Popen(
        [sys.executable, str(HERE), *args],
        env=env,
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )


def _finish(proc, what):
    out, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, f"{what} failed:\n{err[-4000:]}"
    return json.loads(out.splitlines()[-1])


def test_results_are_bit_identical_for_avx2_and_avx512_builds(tmp_path):
    targets, reason = _targets()
    if targets is None:
        pytest.skip(reason)
    procs = [(name, _spawn(["group"], _child_env(tmp_path, name, env))) for name, env in targets]
    (name_a, a), (name_b, b) = [(name, _finish(p, name)) for name, p in procs]
    # the host's build again, loaded from its cache (the Green's function and fit computed
    # afresh with that code)
    host_env = dict(targets)["host"]
    cached = _finish(
        _spawn(["group"], _child_env(tmp_path, "host-cached", host_env, "host")), "host, cached"
    )
    assert cached["cache_hits"] > 0 and not b["cache_hits"]

    # the two builds really differ: no 512-bit registers for Haswell, the host's build uses them
    assert not a["uses_zmm"], "the Haswell build used AVX-512 registers"
    if _host_features().get("avx512f"):
        assert b["uses_zmm"], "the host build did not use 512-bit vectors"
    # stick and slip both happen, and switch inside steps: the amplifying case
    assert 0.0 < a["stick_fraction_min"] < a["stick_fraction_max"] < 1.0
    assert a["slip_events"] > 0
    for name, other in ((name_b, b), ("cached host", cached)):
        differing = [key for key in a["sha256"] if a["sha256"][key] != other["sha256"][key]]
        assert not differing, (
            f"{name_a} and {name} builds differ in {differing}; a_eff "
            f"{a['a_eff_ms2']} against {other['a_eff_ms2']}"
        )


def test_switching_the_fastmath_contract_does_not_reuse_cached_code(tmp_path):
    """numba's cache index leaves the compilation flags out; _jit puts them in."""
    env = {k: v for k, v in os.environ.items() if k != "FRICTIONRIDE_FASTMATH"}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba")

    def run(mode):
        e = dict(env) if mode is None else {**env, "FRICTIONRIDE_FASTMATH": mode}
        return _finish(_spawn(["cache"], e), f"FRICTIONRIDE_FASTMATH={mode}")

    first = run(None)
    assert (first["hits"], first["misses"]) == (0, 1)
    other = run("reassoc")
    assert other["mode"] == "reassoc"
    assert (other["hits"], other["misses"]) == (0, 1), "reassoc loaded deterministic code"
    again = run(None)
    assert again["mode"] == "deterministic"
    assert (again["hits"], again["misses"]) == (1, 0)


# ------------------------------------------------------------------------------------------
# the subprocesses


def _digest(*arrays) -> str:
    import numpy as np

    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _group_child() -> dict:
    """One sweep group (six friction lanes of the paper's vehicle on the beam track at
    120 km/h, recursive convolution, 2400 steps) and one of its lanes alone with every
    series; sha256 of everything that reaches a result."""
    import numba
    import numpy as np

    from frictionride import kernel, metrics, simulation, spec, sweep, track

    # the fits another process left in the disk cache, read back below (same inputs)
    fits_cached_before = any(track.cache_dir().rglob("*fit_tail*/*/output.pkl"))
    s = spec.SweepSpec(
        "determinism",
        "paper",
        {
            "run.speed_kmh": 120.0,
            "run.distance_m": 3.0,
            "run.lead_in_m": 1.0,
            "run.convolution": "recursive",
        },  # on the paper's beam track
        {"static_friction_kn": [0.5, 1.0, 1.5, 2.5, 4.0, 8.0]},
    )
    (task,) = sweep.plan(s)
    table = sweep.compute_group(task)

    params = task.lane_parameters()[2]
    grid = simulation.time_grid(params)
    green = simulation.green_for(params)
    r, v0 = simulation.profile_samples(params, grid, simulation.profile_for(params))
    conv = simulation.convolution_for(params, green, grid.n_steps)
    series = simulation.run_kernel(params, green, r, v0)
    section = slice(grid.n_lead, None)
    stats = metrics._section_stats(
        np.ascontiguousarray(series[kernel.AC, section]),
        np.ascontiguousarray(series[kernel.STICK, section]),
        np.ascontiguousarray(series[kernel.DQ, section]),
        98.1e3,
    )  # the paper's static wheel load (N)

    numeric = table.select_dtypes(include=[np.number, bool])
    asm = "".join(kernel._run_chunk.inspect_asm().values())
    # the vehicle kernel too: a bogie group of six lanes (four in explicit vectors, two
    # alone), stick-slip on the beam track
    (bogie,) = sweep.plan(
        spec.SweepSpec(
            "determinism-bogie",
            "bogie",
            {"run.speed_kmh": 120.0, "run.distance_m": 3.0, "run.lead_in_m": 1.0},
            {"static_friction_kn": [0.5, 1.0, 1.5, 2.5, 4.0, 8.0]},
        )
    )
    bogie_table = sweep.compute_group(bogie).select_dtypes(include=[np.number, bool])
    return {
        "cache_hits": sum(kernel.run_lanes.stats.cache_hits.values()),
        "cache_hits_frictionride": bool(green.cache_hit and fits_cached_before),
        "uses_zmm": "zmm" in asm,
        "cpu": numba.config.CPU_NAME,
        "stick_fraction_min": float(table["stick_fraction"].min()),
        "stick_fraction_max": float(table["stick_fraction"].max()),
        "slip_events": int(table["slip_events"].sum()),
        "a_eff_ms2": [float(v) for v in table["a_eff_ms2"]],
        "sha256": {
            "green_function": _digest(green.g_m_per_ns),
            "exponential_fit": _digest(conv.head, conv.poles, conv.residues),
            "lane_series": _digest(series),
            "section_stats": _digest(np.array(stats, dtype=np.float64)),
            "group_table": _digest(
                *[numeric[c].to_numpy(dtype=np.float64) for c in numeric.columns]
            ),
            "group_columns": hashlib.sha256(" ".join(numeric.columns).encode()).hexdigest(),
            "bogie_group_table": _digest(
                *[bogie_table[c].to_numpy(dtype=np.float64) for c in bogie_table.columns]
            ),
        },
    }


def _cache_child() -> dict:
    import numpy as np

    from frictionride import _jit, metrics

    ac = np.linspace(-1.0, 1.0, 101)
    metrics._section_stats(ac, np.zeros(101, dtype=np.uint8), ac, 1.0)
    stats = metrics._section_stats.stats
    return {
        "mode": _jit.FASTMATH_MODE,
        "hits": sum(stats.cache_hits.values()),
        "misses": sum(stats.cache_misses.values()),
    }


if __name__ == "__main__":
    result = {"group": _group_child, "cache": _cache_child}[sys.argv[1]]()
    print(json.dumps(result))
