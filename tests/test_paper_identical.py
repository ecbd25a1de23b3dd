"""The paper's vehicle (layout eighth) keeps its numbers: five runs against
``tests/data/paper_reference.json`` (every number of the summary as a hex float, and a
SHA-256 of every series column), which records the machine, the library versions and the
BLAS thread count it was made with.

Three promises, each its own test:

1. **Bits that depend on the inputs only, on one machine.** The runs are made twice in this
   test run, in fresh processes with empty caches, one with one OpenBLAS thread and one with
   two: every bit of every summary value and series column must agree.
2. **The stored reference, within the cross-machine promise.** Against the stored file, every
   summary value is within :data:`test_cross_machine.CROSS_MACHINE_TOLERANCE` (the README's
   table), whatever CPU or library versions made it.
3. **The stored reference, bit for bit, where the arithmetic is the same.** When the stored
   file was made with this machine's arithmetic (the fingerprint of
   :func:`frictionride.simulation.arithmetic_record`, less the frictionride version), every
   bit must agree: a change to the eighth's kernel, its inputs or its metrics that moves a bit
   fails here, on the machine that made the file.

Re-baseline (only where the arithmetic changed on purpose, saying so in the change):
``python tests/test_paper_identical.py --rebaseline``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REFERENCE_FILE = HERE / "data" / "paper_reference.json"
REFERENCE = json.loads(REFERENCE_FILE.read_text())
#: the reference this file held before, made on another CPU (an AVX-512 Xeon) with the
#: libraries of its day: the cross-machine promise is checked against it too
OTHER_MACHINE = json.loads((HERE / "data" / "paper_reference_avx512.json").read_text())

#: the runs: the paper's friction at 60 km/h (locked), slipping at 80 km/h, the Lenoir law
#: with a Hertz contact on a high irregularity, the Stribeck law, and no friction with the
#: automatic step
CASES = [
    {"run.distance_m": 150.0},
    {"run.distance_m": 150.0, "static_friction_kn": 1.5, "run.speed_kmh": 80.0},
    {
        "run.distance_m": 120.0,
        "static_friction_kn": 2.0,
        "run.speed_kmh": 120.0,
        "vehicle.friction_law": "lenoir",
        "contact.law": "hertz",
        "irregularity.level": "high",
    },
    {
        "run.distance_m": 100.0,
        "static_friction_kn": 1.0,
        "vehicle.friction_law": "stribeck",
        "vehicle.stribeck_velocity_ms": 0.05,
        "run.speed_kmh": 100.0,
    },
    {"run.distance_m": 100.0, "vehicle.friction": False, "run.dt_s": "auto"},
]

_RUN = r"""
import hashlib, json, os, sys
import numpy as np
from frictionride.simulation import arithmetic_record, simulate

out = []
for overrides in json.loads(sys.argv[1]):
    run = simulate("paper", overrides, series=True)
    summary = {k: float(v).hex() for k, v in run.summary.items()
               if isinstance(v, (int, float)) and not isinstance(v, bool) and k != "elapsed_s"}
    series = {c: hashlib.sha256(np.ascontiguousarray(run.series[c].to_numpy(dtype=float))
                                .tobytes()).hexdigest() for c in run.series.columns}
    out.append({"overrides": overrides, "summary": summary, "series_sha256": series})
made_with = {**arithmetic_record(), "blas_threads": os.environ["OPENBLAS_NUM_THREADS"]}
print(json.dumps({"made_with": made_with, "cases": out}))
"""


def _spawn(cache: Path, threads: int) -> subprocess.Popen:
    env = {**os.environ, "FRICTIONRIDE_CACHE_DIR": str(cache), "OPENBLAS_NUM_THREADS": str(threads)}
    return subprocess.Popen(
        [sys.executable, "-c", _RUN, json.dumps(CASES)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _result(proc: subprocess.Popen) -> dict:
    out, err = proc.communicate(timeout=1800)
    assert proc.returncode == 0, err[-4000:]
    return json.loads(out.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict:
    """The cases, made twice side by side: one and two OpenBLAS threads, each in a fresh
    process with its own empty cache."""
    procs = {n: _spawn(tmp_path_factory.mktemp(f"fresh_cache_{n}"), n) for n in (1, 2)}
    return {n: _result(p) for n, p in procs.items()}


def _floats(summary: dict) -> dict:
    return {k: float.fromhex(v) for k, v in summary.items()}


def _bit_differences(before: dict, after: dict) -> list[str]:
    moved = [
        f"{k}: {float.fromhex(v)!r} -> {float.fromhex(after['summary'][k])!r}"
        for k, v in before["summary"].items()
        if after["summary"].get(k) != v
    ]
    moved += [
        f"series column {c}"
        for c, digest in before["series_sha256"].items()
        if after["series_sha256"].get(c) != digest
    ]
    return moved


def test_the_reference_file_records_how_it_was_made():
    made_with = REFERENCE["made_with"]
    for field in ("cpu", "blas", "numpy", "scipy", "numba", "fastmath", "blas_threads"):
        assert made_with.get(field), field
    assert [c["overrides"] for c in REFERENCE["cases"]] == CASES


@pytest.mark.parametrize("index", range(len(CASES)), ids=lambda i: json.dumps(CASES[i]))
def test_one_machine_gives_the_same_bits_whatever_the_blas_threads(made, index):
    one, two = made[1]["cases"][index], made[2]["cases"][index]
    moved = _bit_differences(one, two)
    assert not moved, f"1 and 2 OpenBLAS threads, empty caches, differ: {moved}"


@pytest.mark.parametrize("stored", [REFERENCE, OTHER_MACHINE], ids=["reference", "avx512"])
@pytest.mark.parametrize("index", range(len(CASES)), ids=lambda i: json.dumps(CASES[i]))
def test_within_the_cross_machine_promise_of_the_stored_references(made, index, stored):
    from test_cross_machine import outside_the_promise

    assert stored["cases"][index]["overrides"] == CASES[index]
    outside = outside_the_promise(
        _floats(stored["cases"][index]["summary"]), _floats(made[1]["cases"][index]["summary"])
    )
    assert not outside, (
        f"outside the cross-machine promise against the reference made on "
        f"{stored['made_with']['cpu']}: {outside}"
    )


def _same_arithmetic(recorded: dict, current: dict) -> list[str]:
    from frictionride import arithmetic

    ignore = ("frictionride", "blas_threads", "commit")  # the version moves with each release
    # the eighth on the paper's (Kelvin) track computes through neither the layered track's
    # Green's function nor the vehicle kernel: their versions do not make its bits
    ignore += ("layered_algorithm", "vehicle_sums")
    return arithmetic.differences(recorded, current, ignore)


@pytest.mark.parametrize("index", range(len(CASES)), ids=lambda i: json.dumps(CASES[i]))
def test_bit_identical_to_the_stored_reference_where_the_arithmetic_is_the_same(made, index):
    changed = _same_arithmetic(REFERENCE["made_with"], made[1]["made_with"])
    if changed:
        pytest.skip(f"the reference was made with other arithmetic: {'; '.join(changed)}")
    moved = _bit_differences(REFERENCE["cases"][index], made[1]["cases"][index])
    assert not moved, f"moved from the reference made with this machine's arithmetic: {moved}"


def rebaseline() -> None:
    """Write the reference file afresh from this checkout, on this machine (one BLAS thread,
    an empty cache)."""
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        result = _result(_spawn(Path(cache), 1))
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=HERE
    ).stdout.strip()
    result["made_with"]["commit"] = commit or "unknown"
    REFERENCE_FILE.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {REFERENCE_FILE} on {result['made_with']['cpu']}")


if __name__ == "__main__":
    if sys.argv[1:] != ["--rebaseline"]:
        sys.exit("usage: python tests/test_paper_identical.py --rebaseline")
    rebaseline()
